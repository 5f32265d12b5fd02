"""`lawnmower`: the parallel-strip survey of QGroundControl's Survey / Mission Planner's grid.

It knows only the area outline (the mission polygon), never the obstacles in advance:

1. *Strips.* The area is cut along the long axis of its bounding box into n contiguous
   strips, one per agent. Strip sizes are proportional to the agents' sensor sides k_i
   (lane throughput), and strips go to agents in the order of their start positions along
   that axis, so that nobody crosses the others to reach its strip.
2. *Lanes.* Each strip is flown boustrophedon with lanes along the strip's own long axis,
   spaced k_i apart, the first and last lanes r_i = (k_i - 1) / 2 cells inside the strip's
   edges, so that the sensor footprints tile the strip. On a lane, each step along it stands
   on the area cell nearest the lane line within the footprint's band (non-rectangular
   areas). The lane order and the first direction are the ones that start nearest the
   agent's launch cell.
3. *Detours.* Obstacles appear in the sensor as the survey flies. A waypoint sensed to be
   an obstacle (or unreachable around sensed obstacles) is skipped; legs between waypoints
   are BFS paths over the area minus the obstacles sensed so far. Nothing is re-planned
   beyond that: cells in an obstacle's shadow may stay unseen, as in a real survey.
"""

from __future__ import annotations

import numpy as np

from uavcover.env.core import CoverageEnv
from uavcover.planners.grid import UNREACHED
from uavcover.planners.steer import PathFollower, Steerer


def plan_strips(
    area: np.ndarray, starts: np.ndarray, sensors: np.ndarray
) -> tuple[list[np.ndarray], np.ndarray]:
    """Waypoints per agent ((L_i, 2) int) and the strip of each area cell ((H, W) int, -1 off).

    area: (H, W) bool; starts: (n, 2) int; sensors: (n,) odd k per agent.
    """
    rows, cols = np.nonzero(area)
    n = len(starts)
    strips = np.full(area.shape, -1, dtype=np.int64)
    if len(rows) == 0:
        return [np.zeros((0, 2), dtype=np.int64) for _ in range(n)], strips
    # work in a frame whose columns run along the long axis
    along_cols = (cols.max() - cols.min()) >= (rows.max() - rows.min())
    a = area if along_cols else area.T
    s = starts if along_cols else starts[:, ::-1]
    order = np.argsort(s[:, 1], kind="stable")  # agents by start position along the axis
    share = np.asarray(sensors, dtype=np.float64)[order]
    bounds = np.concatenate([[0.0], np.cumsum(share) / share.sum()])
    counts = a.sum(axis=0)
    mid = (np.cumsum(counts) - counts / 2.0) / counts.sum()  # (W,) centre of each column
    piece = np.clip(np.searchsorted(bounds, mid, side="right") - 1, 0, n - 1)
    local = np.where(a, piece[None, :], -1)
    plans = [np.zeros((0, 2), dtype=np.int64) for _ in range(n)]
    for j, agent in enumerate(order):
        cells = _strip_waypoints(a, local == j, int(sensors[agent]), s[agent])
        plans[agent] = cells if along_cols else cells[:, ::-1]
        strips[(local == j) if along_cols else (local == j).T] = agent
    return [np.ascontiguousarray(p) for p in plans], strips


def _strip_waypoints(area: np.ndarray, strip: np.ndarray, k: int, start: np.ndarray) -> np.ndarray:
    rows, cols = np.nonzero(strip)
    if len(rows) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    r = k // 2
    vertical = (rows.max() - rows.min()) >= (cols.max() - cols.min())  # lanes are columns
    a = area.T if vertical else area
    st = strip.T if vertical else strip
    rr, cc = np.nonzero(st)  # lanes run along axis 1 of (a, st)
    lo, hi = int(rr.min()), int(rr.max())
    if hi - lo + 1 <= k:
        lanes = [(lo + hi) // 2]
    else:
        lanes = list(range(lo + r, hi - r + 1, k))
        if lanes[-1] + r < hi:
            lanes.append(hi - r)
    legs = []
    for lane in lanes:
        band = slice(max(lane - r, 0), lane + r + 1)
        leg = []
        for c in range(int(cc.min()), int(cc.max()) + 1):
            if not st[band, c].any():
                continue
            inside = np.nonzero(a[band, c])[0] + band.start
            leg.append((int(inside[np.argmin(np.abs(inside - lane))]), c))
        if leg:
            legs.append(np.array(leg, dtype=np.int64))
    start_l = start[::-1] if vertical else start
    best = None
    for lane_order in (legs, legs[::-1]):
        for first_forward in (True, False):
            seq = [
                leg if (i % 2 == 0) == first_forward else leg[::-1]
                for i, leg in enumerate(lane_order)
            ]
            d = np.abs(seq[0][0] - start_l).max()
            if best is None or d < best[0]:
                best = (d, seq)
    assert best is not None
    out = np.concatenate(best[1])
    return out[:, ::-1] if vertical else out


class LawnmowerPlanner:
    """Parallel strips planned on the area outline; detours around sensed obstacles."""

    name = "lawnmower"
    learned = False

    def __init__(self, seed: int = 0) -> None:
        self.seed = seed

    def reset(self, env: CoverageEnv) -> None:
        inst = env.instances
        assert inst is not None, "reset the env before the planner"
        self.plans = [
            plan_strips(inst.area[e], inst.starts[e], env.sensor_k) for e in range(env.num_envs)
        ]
        self.follower = PathFollower([p[0] for p in self.plans])
        self.steer = Steerer(env, self.seed)

    def __call__(self, env: CoverageEnv) -> np.ndarray:
        area = env.instances.area
        known = env.knowledge_map() | ~area[:, None]
        believed = area[:, None] & ~(env.blocked_map()[:, None] & known)  # (E, n, H, W)
        e_idx = np.arange(env.num_envs)[:, None]
        a_idx = np.arange(env.n)[None, :]

        def blocked(cur: np.ndarray) -> np.ndarray:
            return ~believed[e_idx, a_idx, cur[..., 0].clip(0), cur[..., 1].clip(0)]

        self.follower.skip_parked(env)
        for _ in range(4):  # a few skips per step; the rest wait for the next step
            self.follower.advance(env.pos, skip=blocked)
            targets = np.where(
                self.follower.finished()[..., None], env.pos, self.follower.current()
            )
            cost, field = self.steer.costs(env, targets, believed)
            lost = (cost[..., 0] >= UNREACHED) & ~self.follower.finished()
            if not lost.any():
                break
            self.follower.index += lost  # unreachable around what it has sensed: skip it
        return self.steer.act(env, cost, field, self.follower.finished())
