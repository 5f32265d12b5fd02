"""Dispatch rollouts of a plan search: one vehicle sent to the far end of the area first.

A coverage policy, like frontier, covers what is near first, so on an area with a dead
end (a no-fly wall with one gap, a long arm) the far end is left for last and the vehicle
that covers it flies the whole way back at the end of the mission. A human planner sends
one vehicle to the far end first: it covers on its way back, and the others keep the near
part. A dispatch row of the plan search (`mission.plan.search_rollout`) plays that move:
for one vehicle, every move towards the cell farthest from its launch (by the fewest
moves over the free cells the mission knows) gets a logit bonus, every move away from it
a penalty, until the vehicle is within its sensor's reach of that cell (or has had as
many steps as the way there takes); then the policy alone decides, as in every other row.
"""

from __future__ import annotations

from collections.abc import Hashable

import numpy as np

from uavcover.env.core import CoverageEnv
from uavcover.planners.grid import UNREACHED, bfs_distance
from uavcover.planners.steer import values_after_moves

#: Logit bonus per move towards the far cell (and penalty per move away): strong enough
#: that the policy's own preference rarely overrides it, so the vehicle goes there.
PULL = 6.0


def dispatch_classes(kinds: list[Hashable]) -> list[int]:
    """The first vehicle of each class of interchangeable vehicles, in team order:
    dispatching a second one of a class is the same move. kinds: per vehicle, what makes
    it what it is for the plan (its launch point and sensor side)."""
    first: dict[Hashable, int] = {}
    for i, kind in enumerate(kinds):
        first.setdefault(kind, i)
    return list(first.values())


class Dispatch:
    """The logit bias of a search batch whose row r sends vehicle `agent[r]` (-1: none)
    to the far end first; a `LearnedPlanner.searching(bias=...)` hook.

    free:   (H, W) bool, the cells the mission knows to be flyable (area, no no-fly zone).
    starts: (n, 2) int launch cells.
    agent:  (E,) int, per row the vehicle dispatched, -1 for none.
    reach:  (n,) int, cells from the far cell at which a vehicle is released (k // 2).
    """

    def __init__(
        self, free: np.ndarray, starts: np.ndarray, agent: np.ndarray, reach: np.ndarray
    ) -> None:
        self.agent = np.asarray(agent, dtype=np.int64)
        self.reach = np.asarray(reach, dtype=np.int64)
        starts = np.asarray(starts, dtype=np.int64)
        n = len(starts)
        src = np.zeros((n, *free.shape), dtype=bool)
        src[np.arange(n), starts[:, 0], starts[:, 1]] = True
        flyable = np.ascontiguousarray(np.broadcast_to(free, src.shape))
        home = bfs_distance(flyable, src)
        home = np.where(home >= UNREACHED, -1, home).reshape(n, -1)
        far = np.unravel_index(home.argmax(axis=1), free.shape)
        self.steps = home.max(axis=1)  # (n,) moves from launch to the far cell
        goal = np.zeros_like(src)
        goal[np.arange(n), far[0], far[1]] = True
        #: (n, H, W) moves to vehicle i's far cell
        self.to_far = bfs_distance(flyable, goal).astype(np.float32)
        self._on = self.agent >= 0

    def __call__(self, env: CoverageEnv) -> np.ndarray:
        """(E, n, 9) float32: +PULL for a move that brings the dispatched vehicle one
        step nearer its far cell, -PULL for one that takes it one step away, 0 else."""
        bias = np.zeros((env.num_envs, env.n, 9), dtype=np.float32)
        if env.t == 0:
            self._on = self.agent >= 0
        rows = np.flatnonzero(self._on)
        if len(rows) == 0:
            return bias
        j = self.agent[rows]
        there = values_after_moves(self.to_far, j, env.pos[rows, j])  # (R, 9)
        here = there[:, :1]
        still = (here[:, 0] > self.reach[j]) & (env.t < self.steps[j]) & env.active[rows, j]
        self._on[rows] = still
        # a move off the grid (inf) gets no pull; the env masks it, as it masks a move
        # into an unreachable cell (its UNREACHED keeps the difference finite)
        step = np.where(np.isfinite(there), np.clip(there - here, -1, 1), 0)
        bias[rows, j] = np.where(still[:, None], -PULL * step, 0).astype(np.float32)
        return bias
