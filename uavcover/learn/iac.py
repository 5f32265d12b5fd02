"""IAC: independent actor-critic (Foerster et al. 2018's baseline), the paper's RL baseline.

Every agent has its own actor and its own critic on its own observation; nothing is
shared and there is no centralized critic. Training follows EMAC's paper loop so that the
comparison is about the architecture: E parallel episodes played to the end, Monte-Carlo
returns, advantage R_t - V_i(o_t), one pass of mini-batch updates per batch.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F

from uavcover.learn.common import (
    Curve,
    Rollout,
    RunSettings,
    TrainResult,
    discounted_returns,
    greedy_evaluation,
    start_run,
)
from uavcover.learn.networks import NEG_INF, PerAgentActorCritic, choose_actions


@dataclass(frozen=True)
class IacConfig(RunSettings):
    """Every setting of an IAC run."""

    lr: float = 5e-4
    """Adam learning rate"""
    gamma: float = 0.98
    """discount factor"""
    entropy_coef: float = 0.01
    """weight of the entropy bonus"""
    value_coef: float = 0.5
    """weight of the critic loss"""
    max_grad_norm: float = 0.5
    """gradient clipping (global norm)"""
    minibatches: int = 4
    """mini-batches per batch"""
    hidden: int = 64
    """hidden width of every actor and critic"""


def agent_slots(groups: list[tuple[int, np.ndarray]], n: int) -> list[tuple[int, int]]:
    """(k, slot) of every agent i: where its observation sits in the grouped arrays."""
    out: list[tuple[int, int]] = [(0, 0)] * n
    for k, agents in groups:
        for slot, i in enumerate(agents):
            out[int(i)] = (k, slot)
    return out


def make_act(nets: PerAgentActorCritic, slots: list[tuple[int, int]], gen: torch.Generator):
    """Act function of independent actors: agent i reads only its own observation."""

    def act(obs: dict[int, torch.Tensor], mask: torch.Tensor, greedy: bool):
        logits = torch.stack(
            [nets.actors[i](obs[k][:, s]) for i, (k, s) in enumerate(slots)], dim=1
        )
        logits = torch.where(mask, logits, torch.full_like(logits, NEG_INF))
        a, logp = choose_actions(logits, greedy, gen)
        return a, logp, logits

    return act


def train(
    config: IacConfig, progress: Callable[[dict[str, float]], None] | None = None
) -> TrainResult:
    """Train IAC under `config`."""
    gen = start_run(config)
    task = config.task()
    rollout = Rollout(task, config.envs, with_state=False)
    slots = agent_slots(rollout.groups, task.agents)
    dims = {g.k: g.obs_dim for g in rollout.env.groups}
    nets = PerAgentActorCritic([dims[k] for k, _ in slots], config.hidden)
    optim = torch.optim.Adam(nets.parameters(), lr=config.lr, eps=1e-5)
    act = make_act(nets, slots, gen)
    curve = Curve()
    episodes = agent_steps = next_eval = iteration = 0
    start = time.perf_counter()
    while episodes < config.episodes:
        if config.time_limit_s is not None and time.perf_counter() - start > config.time_limit_s:
            break
        if episodes >= next_eval:
            comp, cov = greedy_evaluation(act, task, config.eval_episodes, seed=10_000_000)
            curve.add(episodes=episodes, eval_completion=comp, eval_coverage=cov)
            next_eval += config.eval_every
        # collect rollout
        batch = rollout.collect(act, seed=config.seed * 1_000_003 + iteration * config.envs)
        iteration += 1
        episodes += config.envs
        agent_steps += batch.agent_steps
        # compute returns
        returns = discounted_returns(batch.rewards, config.gamma)
        # update: each agent on its own valid steps, one pass of mini-batches
        losses = []
        for part in range(config.minibatches):
            loss = torch.zeros(())
            for i, (k, s) in enumerate(slots):
                t, e = np.nonzero(batch.valid[:, :, i])
                keep = (np.arange(len(t)) % config.minibatches) == part
                t, e = t[keep], e[keep]
                if len(t) == 0:
                    continue
                x = torch.from_numpy(batch.obs[k][t, e, s])
                logits = nets.actors[i](x)
                mask = torch.from_numpy(batch.mask[t, e, i])
                logits = torch.where(mask, logits, torch.full_like(logits, NEG_INF))
                logp_all = F.log_softmax(logits, -1)
                a = torch.from_numpy(batch.actions[t, e, i])
                logp = logp_all.gather(-1, a[:, None]).squeeze(-1)
                value = nets.critics[i](x).squeeze(-1)
                ret = torch.from_numpy(returns[t, e, i])
                adv = (ret - value).detach()
                entropy = -(logp_all.exp() * logp_all).sum(-1).mean()
                loss = loss + (
                    -(logp * adv).mean()
                    + config.value_coef * F.mse_loss(value, ret)
                    - config.entropy_coef * entropy
                )
            optim.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(nets.parameters(), config.max_grad_norm)
            optim.step()
            losses.append(float(loss.detach()))
        # log
        if progress is not None:
            progress(
                {
                    "episodes": episodes,
                    "agent_steps": agent_steps,
                    "loss/total": float(np.mean(losses)),
                    "completion": float(batch.completion.mean()),
                    "coverage": float(batch.coverage.mean()),
                    "wall_s": time.perf_counter() - start,
                }
            )
    comp, cov = greedy_evaluation(act, task, config.eval_episodes, seed=10_000_000)
    curve.add(episodes=episodes, eval_completion=comp, eval_coverage=cov)
    return TrainResult(
        {"nets": nets}, ("nets",), curve, episodes, agent_steps, time.perf_counter() - start, config
    )
