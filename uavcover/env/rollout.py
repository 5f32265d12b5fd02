"""Run a policy on a batched environment to the end of every episode, and read the results.

A policy is any callable `policy(env) -> actions (E, n)`; planners and learned actors are
wrapped into one by the planners layer. `Episodes` holds what evaluation, plotting and the
mission layer need: per-episode metrics and each agent's cell path.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from uavcover.env.core import CoverageEnv

Policy = Callable[[CoverageEnv], np.ndarray]


@dataclass(frozen=True)
class Episodes:
    """Results of E finished episodes (all arrays have the batch axis first).

    completion_time: (E,) steps to full coverage; max_steps when not completed.
    completed:       (E,) bool, the area was fully covered.
    coverage:        (E,) fraction of needed cells seen at the end.
    coverage_curve:  (E, T+1) coverage after each step (T = steps actually run).
    path_length:     (E, n) cells flown per agent (diagonal moves count sqrt 2).
    redundant:       (E,) cell observations of cells already seen (all agents).
    collisions:      (E,) collisions (all agents).
    dropouts:        (E,) agents that dropped out.
    trail:           (E, T+1, n, 2) int (row, col) of every agent after each step.
    trail_active:    (E, T+1, n) bool, the agent was active after that step.
    end_step:        (E,) the step at which the episode ended.
    """

    completion_time: np.ndarray
    completed: np.ndarray
    coverage: np.ndarray
    coverage_curve: np.ndarray
    path_length: np.ndarray
    redundant: np.ndarray
    collisions: np.ndarray
    dropouts: np.ndarray
    trail: np.ndarray
    trail_active: np.ndarray
    end_step: np.ndarray

    def paths(self, env_index: int) -> list[np.ndarray]:
        """Per agent, its cell path (T_i+1, 2) up to the end of its episode, repeats merged."""
        out = []
        t_end = int(self.end_step[env_index])
        for i in range(self.trail.shape[2]):
            cells = self.trail[env_index, : t_end + 1, i].astype(np.int64)
            keep = np.ones(len(cells), dtype=bool)
            keep[1:] = np.any(cells[1:] != cells[:-1], axis=1)
            out.append(cells[keep])
        return out


def run_episodes(
    env: CoverageEnv, policy: Policy, seeds: np.ndarray | int | None = None
) -> Episodes:
    """Reset env with seeds, step `policy` until every episode is over, return the results."""
    env.reset(seeds)
    end_step = np.where(env.done, 0, -1)
    while not env.done.all():
        env.step(policy(env))
        end_step = np.where((end_step < 0) & env.done, env.t, end_step)
    return collect(env, end_step)


def collect(env: CoverageEnv, end_step: np.ndarray) -> Episodes:
    """Snapshot the metrics of env's finished episodes (end_step (E,) per environment)."""
    t = env.t
    return Episodes(
        completion_time=env.completion_step.copy(),
        completed=env.remaining == 0,
        coverage=env.coverage().astype(np.float64),
        coverage_curve=env.coverage_curve[:, : t + 1].copy(),
        path_length=env.path_length.copy(),
        redundant=env.redundant.sum(axis=1),
        collisions=env.collisions.sum(axis=1),
        dropouts=env.dropped.sum(axis=1),
        trail=env.trail[:, : t + 1].copy(),
        trail_active=env.trail_active[:, : t + 1].copy(),
        end_step=np.asarray(end_step, dtype=np.int64).copy(),
    )
