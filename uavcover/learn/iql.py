"""IQL: independent Q-learning (Tampuu et al. 2017), the paper's other RL baseline.

Every agent has its own deep Q-network on its own observation, its own target network
(copied every `target_every` gradient steps) and its own replay of transitions. Batches
of E episodes are played epsilon-greedily (over valid actions); after each batch every
agent takes `updates_per_batch` gradient steps on y = r + gamma max_a' Q_target(o', a').
"""

from __future__ import annotations

import copy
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
    start_run,
)
from uavcover.learn.iac import agent_slots
from uavcover.learn.networks import NEG_INF, PerAgentQ


@dataclass(frozen=True)
class IqlConfig(RunSettings):
    """Every setting of an IQL run."""

    lr: float = 5e-4
    """Adam learning rate"""
    gamma: float = 0.98
    """discount factor"""
    buffer_size: int = 100_000
    """replay capacity per agent (transitions)"""
    batch_size: int = 256
    """transitions per gradient step"""
    updates_per_batch: int = 32
    """gradient steps per agent after each batch of episodes"""
    target_every: int = 200
    """gradient steps between target-network copies"""
    eps_start: float = 1.0
    """initial exploration rate"""
    eps_end: float = 0.05
    """final exploration rate"""
    eps_fraction: float = 0.5
    """fraction of the episodes over which epsilon decays linearly"""
    hidden: int = 64
    """hidden width of every Q-network"""


class Replay:
    """A ring buffer of one agent's transitions (o, a, r, o', mask', terminal)."""

    def __init__(self, capacity: int, obs_dim: int) -> None:
        self.o = np.zeros((capacity, obs_dim), np.float32)
        self.o2 = np.zeros((capacity, obs_dim), np.float32)
        self.a = np.zeros(capacity, np.int64)
        self.r = np.zeros(capacity, np.float32)
        self.m2 = np.zeros((capacity, 9), bool)
        self.term = np.zeros(capacity, np.float32)
        self.size = self.head = 0
        self.capacity = capacity

    def add(self, o, a, r, o2, m2, term) -> None:
        for lo in range(0, len(a), self.capacity):
            sl = slice(lo, lo + self.capacity)
            idx = (self.head + np.arange(len(a[sl]))) % self.capacity
            self.o[idx], self.a[idx], self.r[idx] = o[sl], a[sl], r[sl]
            self.o2[idx], self.m2[idx], self.term[idx] = o2[sl], m2[sl], term[sl]
            self.head = int((idx[-1] + 1) % self.capacity)
            self.size = min(self.capacity, self.size + len(idx))

    def sample(self, count: int, rng: np.random.Generator):
        idx = rng.integers(0, self.size, count)
        return (
            torch.from_numpy(self.o[idx]),
            torch.from_numpy(self.a[idx]),
            torch.from_numpy(self.r[idx]),
            torch.from_numpy(self.o2[idx]),
            torch.from_numpy(self.m2[idx]),
            torch.from_numpy(self.term[idx]),
        )


def make_act(nets: PerAgentQ, slots, gen: torch.Generator, epsilon: list[float]):
    """Epsilon-greedy (greedy=True: argmax) over the valid actions of each agent's Q-net."""

    def act(obs: dict[int, torch.Tensor], mask: torch.Tensor, greedy: bool):
        q = torch.stack([nets.q[i](obs[k][:, s]) for i, (k, s) in enumerate(slots)], dim=1)
        q = torch.where(mask, q, torch.full_like(q, NEG_INF))
        a = q.argmax(-1)
        if not greedy and epsilon[0] > 0:
            rand = torch.multinomial(mask.reshape(-1, 9).float(), 1, generator=gen).reshape(a.shape)
            explore = torch.rand(a.shape, generator=gen) < epsilon[0]
            a = torch.where(explore, rand, a)
        return a, torch.zeros(a.shape), q

    return act


def train(
    config: IqlConfig, progress: Callable[[dict[str, float]], None] | None = None
) -> TrainResult:
    """Train IQL under `config`."""
    gen = start_run(config)
    rng = np.random.default_rng(config.seed)
    task = config.task()
    rollout = Rollout(task, config.envs, with_state=False, teammates=config.teammates)
    slots = agent_slots(rollout.groups, task.agents)
    dims = rollout.obs_dims
    nets = PerAgentQ([dims[k] for k, _ in slots], config.hidden)
    target = copy.deepcopy(nets)
    optim = torch.optim.Adam(nets.parameters(), lr=config.lr)
    replays = [Replay(config.buffer_size, dims[k]) for k, _ in slots]
    epsilon = [config.eps_start]
    act = make_act(nets, slots, gen, epsilon)
    curve = Curve()
    episodes = agent_steps = next_eval = iteration = grad_steps = 0
    start = time.perf_counter()
    while episodes < config.episodes:
        if config.time_limit_s is not None and time.perf_counter() - start > config.time_limit_s:
            break
        if episodes >= next_eval:
            curve.evaluate(act, task, config, episodes)
            next_eval += config.eval_every
        frac = min(1.0, episodes / max(1.0, config.eps_fraction * config.episodes))
        epsilon[0] = config.eps_start + frac * (config.eps_end - config.eps_start)
        # collect rollout and store each agent's transitions
        batch = rollout.collect(act, seed=config.seed * 1_000_003 + iteration * config.envs)
        iteration += 1
        episodes += config.envs
        agent_steps += batch.agent_steps
        for i, (k, s) in enumerate(slots):
            t, e = np.nonzero(batch.valid[:, :, i])
            nxt = np.minimum(t + 1, len(batch.valid) - 1)
            term = ~(batch.valid[nxt, e, i] & (t + 1 < len(batch.valid)))
            replays[i].add(
                batch.obs[k][t, e, s],
                batch.actions[t, e, i],
                batch.rewards[t, e, i],
                batch.obs[k][nxt, e, s],
                batch.mask[nxt, e, i],
                term.astype(np.float32),
            )
        # update every agent's Q-network
        losses = []
        for _ in range(config.updates_per_batch):
            loss = torch.zeros(())
            for i in range(len(slots)):
                o, a, r, o2, m2, term = replays[i].sample(config.batch_size, rng)
                with torch.no_grad():
                    q2 = target.q[i](o2)
                    q2 = torch.where(m2, q2, torch.full_like(q2, NEG_INF)).max(-1).values
                    y = r + config.gamma * (1 - term) * q2
                q = nets.q[i](o).gather(-1, a[:, None]).squeeze(-1)
                loss = loss + F.smooth_l1_loss(q, y)
            optim.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(nets.parameters(), 10.0)
            optim.step()
            grad_steps += 1
            if grad_steps % config.target_every == 0:
                target.load_state_dict(nets.state_dict())
            losses.append(float(loss.detach()))
        if progress is not None:
            progress(
                {
                    "episodes": episodes,
                    "agent_steps": agent_steps,
                    "loss/q": float(np.mean(losses)),
                    "epsilon": epsilon[0],
                    "completion": float(batch.completion.mean()),
                    "coverage": float(batch.coverage.mean()),
                    "wall_s": time.perf_counter() - start,
                }
            )
    curve.evaluate(act, task, config, episodes)
    return TrainResult(
        {"nets": nets}, ("nets",), curve, episodes, agent_steps, time.perf_counter() - start, config
    )
