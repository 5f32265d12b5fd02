"""IAC: independent actor-critic (Foerster et al. 2018's baseline), the paper's RL baseline.

Every agent has its own actor and its own critic on its own observation; nothing is
shared and there is no centralized critic. Training follows EMAC's loop so that the
comparison is about the architecture: E parallel episodes played to the end, then
`variant="paper"`: Monte-Carlo returns, advantage R_t - V_i(o_t), one pass of mini-batch
updates; or `variant="ppo"` (`IacConfig.ppo()`, named `iac-ppo`, independent PPO): EMAC's
ppo preset's GAE, clipped surrogate, epochs, value and advantage normalization.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from uavcover.learn.common import (
    PPO_TRAINING,
    ActorCriticSettings,
    Batch,
    Curve,
    Rollout,
    RunningNorm,
    TrainResult,
    anneal,
    clip_each,
    discounted_returns,
    gae,
    start_run,
)
from uavcover.learn.networks import NEG_INF, PerAgentActorCritic, choose_actions


@dataclass(frozen=True)
class IacConfig(ActorCriticSettings):
    """Every setting of an IAC run (the optimisation settings are `ActorCriticSettings`')."""

    hidden: int = 64
    """hidden width of every actor and critic"""

    @staticmethod
    def ppo(**changes: Any) -> IacConfig:
        """The iac-ppo preset: EMAC's ppo preset's training, IAC's networks."""
        return IacConfig(**{**PPO_TRAINING, **changes})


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
    rollout = Rollout(task, config.envs, with_state=False, teammates=config.teammates)
    slots = agent_slots(rollout.groups, task.agents)
    dims = rollout.obs_dims
    nets = PerAgentActorCritic([dims[k] for k, _ in slots], config.hidden)
    optim = torch.optim.Adam(nets.parameters(), lr=config.lr, eps=1e-5)
    act = make_act(nets, slots, gen)
    norms = [RunningNorm() for _ in slots]
    curve = Curve()
    episodes = agent_steps = next_eval = iteration = 0
    start = time.perf_counter()
    while episodes < config.episodes:
        if config.time_limit_s is not None and time.perf_counter() - start > config.time_limit_s:
            break
        if episodes >= next_eval:
            curve.evaluate(act, task, config, episodes)
            next_eval += config.eval_every
        anneal(optim, config, episodes)
        # collect rollout
        batch = rollout.collect(act, seed=config.seed * 1_000_003 + iteration * config.envs)
        iteration += 1
        episodes += config.envs
        agent_steps += batch.agent_steps
        losses = _update(nets, optim, batch, slots, norms, gen, config)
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
    curve.evaluate(act, task, config, episodes)
    return TrainResult(
        {"nets": nets}, ("nets",), curve, episodes, agent_steps, time.perf_counter() - start, config
    )


def _update(
    nets: PerAgentActorCritic,
    optim: torch.optim.Optimizer,
    batch: Batch,
    slots: list[tuple[int, int]],
    norms: list[RunningNorm],
    gen: torch.Generator,
    config: IacConfig,
) -> list[float]:
    """Each agent's actor and critic on its own valid steps; returns the losses."""
    ppo = config.variant == "ppo"
    entries = []  # per agent: (t, e, obs, returns or targets, advantages)
    values_grid = np.zeros(batch.valid.shape, np.float32)
    for i, (k, s) in enumerate(slots):
        t, e = np.nonzero(batch.valid[:, :, i])
        x = torch.from_numpy(batch.obs[k][t, e, s])
        with torch.no_grad():
            v = nets.critics[i](x).squeeze(-1)
        if config.value_norm:
            v = v * norms[i].std + norms[i].mean
        values_grid[t, e, i] = v.numpy()
        entries.append((t, e, x, v))
    if ppo:
        adv_grid = gae(batch.rewards, batch.valid, values_grid, config.gamma, config.gae_lambda)
        ret_grid = adv_grid + values_grid
    else:
        ret_grid = discounted_returns(batch.rewards, config.gamma)
        adv_grid = ret_grid - values_grid
    per_agent = []
    for i, (t, e, x, _) in enumerate(entries):
        ret = torch.from_numpy(ret_grid[t, e, i])
        adv = torch.from_numpy(adv_grid[t, e, i])
        if config.value_norm:
            norms[i].update(ret)
            ret = (ret - norms[i].mean) / norms[i].std
        if config.normalize_advantages and len(adv) > 1:
            adv = (adv - adv.mean()) / (adv.std() + 1e-8)
        per_agent.append((t, e, x, ret, adv))
    losses = []
    for _ in range(config.epochs):
        orders = [torch.randperm(len(p[0]), generator=gen).numpy() for p in per_agent]
        for part in range(config.minibatches):
            loss = torch.zeros(())
            for i, (t, e, x, ret, adv) in enumerate(per_agent):
                sel = orders[i][part :: config.minibatches]
                if len(sel) == 0:
                    continue
                logits = nets.actors[i](x[sel])
                mask = torch.from_numpy(batch.mask[t[sel], e[sel], i])
                logits = torch.where(mask, logits, torch.full_like(logits, NEG_INF))
                logp_all = F.log_softmax(logits, -1)
                a = torch.from_numpy(batch.actions[t[sel], e[sel], i])
                logp = logp_all.gather(-1, a[:, None]).squeeze(-1)
                value = nets.critics[i](x[sel]).squeeze(-1)
                if ppo:
                    old = torch.from_numpy(batch.logp[t[sel], e[sel], i])
                    ratio = (logp - old).exp()
                    clipped = ratio.clamp(1 - config.clip, 1 + config.clip)
                    pg = -torch.min(ratio * adv[sel], clipped * adv[sel]).mean()
                else:
                    pg = -(logp * adv[sel]).mean()
                entropy = -(logp_all.exp() * logp_all).sum(-1).mean()
                loss = loss + (
                    pg
                    + config.value_coef * F.mse_loss(value, ret[sel])
                    - config.entropy_coef * entropy
                )
            optim.zero_grad()
            loss.backward()
            clip_each([*nets.actors, *nets.critics], config.max_grad_norm)
            optim.step()
            losses.append(float(loss.detach()))
    return losses
