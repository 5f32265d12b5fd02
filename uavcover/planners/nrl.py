"""`nrl`: the paper's non-RL baseline (section "Non-RL Approach"), planned once on the full map.

The paper gives the idea in five sentences; this is our reading of each:

1. *Voronoi decomposition among the agents' start positions.* Every needed cell goes to the
   nearest seed in the plane (scipy `cKDTree`; ties to the lower agent index) whose agent
   can see it at all (a 1 x 1 sensor never sees an obstacle cell).
2. *Locations near the Voronoi cell's edges in a graph, visited in the order of a greedy
   heuristic on the number of unvisited surrounding cells.* Nodes are free cells of the
   region at chessboard depth r + 1 from its edge (r = (k - 1) / 2): standing there, the
   k x k sensor just reaches the edge. From where it is, an agent goes to the nearest node
   that still sees unvisited cells of its region, ties broken by the most such cells.
3. *A spiral pattern covers the nodes and the centre.* After the edge ring, the next rings
   at depths r + 1 + k, r + 1 + 2k, ... and finally the deepest cell (the centre): an
   inward spiral with lane spacing k. A last pass visits whatever its region still misses
   (cells in obstacle shadows), so a plan always covers its region.
4. *BFS around obstacles.* Every leg between nodes is a BFS shortest path on the free cells.
5. *Static.* The plan is fixed at reset. An agent follows its cells in order; pushed off
   by wind it steers back by BFS to its next planned cell; a dropped teammate's region
   stays unplanned for. Only teammates' moves this step are avoided (`steer`), so that
   crossing plans do not collide.

Co-located starts (vehicles launched from one spot) make a start-seeded partition
degenerate (thin wedges around the launch point; DARP fails outright, rl.md section 2).
When all starts lie within `launch_radius` cells (chessboard) of each other, the seeds are
k-means centres of the free cells instead (k-means++ with a fixed seed, Lloyd steps), each
given to an agent by a minimum-distance matching, and the agent transits there first.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy import ndimage
from scipy.optimize import linear_sum_assignment
from scipy.spatial import cKDTree

from uavcover.env.core import CoverageEnv
from uavcover.errors import ConfigError
from uavcover.planners.grid import (
    UNREACHED,
    bfs_distance,
    box_sum,
    neighbour_cells,
    path_to,
    window,
)
from uavcover.planners.steer import PathFollower, Steerer

Seeding = Literal["auto", "starts", "kmeans"]


@dataclass(frozen=True)
class TeamPlan:
    """NRL's plan for one instance.

    paths:   per agent, its cells (L_i, 2) int after the start, each one move from the last.
    regions: (H, W) int, the agent owning each needed cell, -1 for cells that need nothing.
    seeds:   (n, 2) float (row, col) Voronoi seed per agent.
    kmeans:  True when the co-located fallback chose the seeds.
    """

    paths: list[np.ndarray]
    regions: np.ndarray
    seeds: np.ndarray
    kmeans: bool


def voronoi_regions(
    needed: np.ndarray, seeds: np.ndarray, visible: np.ndarray | None = None
) -> np.ndarray:
    """Owner of each needed cell: index of the nearest seed, (H, W) int (-1 where not needed).

    needed: (H, W) bool; seeds: (n, 2) float (row, col). visible: optional (n, H, W) bool,
    the cells agent i can ever see; a cell goes to the nearest seed whose agent can see it
    (an obstacle next to a 1 x 1 sensor's region is no use to that agent).
    """
    cells = np.argwhere(needed)
    labels = np.full(needed.shape, -1, dtype=np.int64)
    if len(cells) == 0:
        return labels
    seeds = np.asarray(seeds, dtype=np.float64)
    if visible is None:
        _, owner = cKDTree(seeds).query(cells.astype(np.float64))
    else:
        d2 = ((cells[:, None, :] - seeds[None, :, :]) ** 2).sum(axis=-1)  # (cells, n)
        seen = visible[:, cells[:, 0], cells[:, 1]].T
        owner = np.where(seen, d2, np.inf).argmin(axis=1)
    labels[cells[:, 0], cells[:, 1]] = owner
    return labels


def co_located(starts: np.ndarray, launch_radius: int) -> bool:
    """True when every pair of starts (n, 2) is within launch_radius cells (chessboard)."""
    if len(starts) < 2:
        return False
    gap = np.abs(starts[:, None, :] - starts[None, :, :]).max(axis=-1)
    return bool(gap.max() <= launch_radius)


def kmeans_seeds(
    free: np.ndarray, starts: np.ndarray, iters: int = 30, seed: int = 0
) -> np.ndarray:
    """k-means centres (n, 2) of the free cells, matched to the starts (n, 2) agent by agent."""
    pts = np.argwhere(free).astype(np.float64)
    n = len(starts)
    rng = np.random.default_rng(seed)
    centres = [pts[rng.integers(len(pts))]]
    for _ in range(1, n):  # k-means++ initialisation
        d2 = ((pts[:, None, :] - np.array(centres)[None]) ** 2).sum(-1).min(axis=1)
        centres.append(pts[rng.choice(len(pts), p=d2 / d2.sum())] if d2.sum() > 0 else pts[0])
    c = np.array(centres)
    for _ in range(iters):
        owner = ((pts[:, None, :] - c[None]) ** 2).sum(-1).argmin(axis=1)
        new = np.array(
            [pts[owner == j].mean(axis=0) if (owner == j).any() else c[j] for j in range(n)]
        )
        if np.allclose(new, c):
            break
        c = new
    cost = np.sqrt(((starts[:, None, :].astype(np.float64) - c[None]) ** 2).sum(-1))
    rows, cols = linear_sum_assignment(cost)
    out = np.empty_like(c)
    out[rows] = c[cols]
    return out


def plan_team(
    area: np.ndarray,
    obstacles: np.ndarray,
    needed: np.ndarray,
    starts: np.ndarray,
    sensors: np.ndarray,
    seeding: Seeding = "auto",
    launch_radius: int = 2,
    seed: int = 0,
) -> TeamPlan:
    """NRL's static plan for one instance (maps (H, W) bool, starts (n, 2), sensors (n,))."""
    free = area & ~obstacles
    use_kmeans = seeding == "kmeans" or (seeding == "auto" and co_located(starts, launch_radius))
    seeds = kmeans_seeds(free, starts, seed=seed) if use_kmeans else starts.astype(np.float64)
    visible = np.stack(
        [
            _visible(free, tuple(int(v) for v in st), int(k))
            for st, k in zip(starts, sensors, strict=True)
        ]
    )
    regions = voronoi_regions(needed, seeds, visible)
    paths = [
        plan_agent(free, regions == i, tuple(int(v) for v in starts[i]), int(sensors[i]))
        for i in range(len(starts))
    ]
    return TeamPlan(paths, regions, seeds, use_kmeans)


def plan_agent(free: np.ndarray, region: np.ndarray, start: tuple[int, int], k: int) -> np.ndarray:
    """Cells (L, 2) one agent flies after `start` to see all of `region` (H, W) bool."""
    r = k // 2
    unvisited = region.copy()
    unvisited[window(free.shape, *start, k)] = False
    depth = ndimage.distance_transform_cdt(np.pad(region, 1), metric="chessboard")[1:-1, 1:-1]
    reach = bfs_distance(free[None], _one_hot(free.shape, start))[0] < UNREACHED
    standable = free & reach
    rings = []
    offset = depth - (r + 1)
    ring_cells = region & standable & (offset >= 0) & (offset % k == 0)
    for level in np.unique(offset[ring_cells]):
        rings.append(ring_cells & (offset == level))
    inner = region & standable
    if inner.any():
        centre = np.zeros_like(region)
        flat = np.argmax(np.where(inner, depth, -1))
        centre.flat[flat] = True
        rings.append(centre)
    rings.append(standable)  # the mop-up pass: anything that still sees something
    path: list[tuple[int, int]] = []
    pos = start
    for nodes in rings:
        while unvisited.any():
            step = _next_leg(free, nodes, unvisited, pos, k)
            if not step:
                break
            for cell in step:
                unvisited[window(free.shape, *cell, k)] = False
            path += step
            pos = step[-1]
    return np.array(path, dtype=np.int64).reshape(-1, 2)


def _next_leg(
    free: np.ndarray, nodes: np.ndarray, unvisited: np.ndarray, pos: tuple[int, int], k: int
) -> list[tuple[int, int]]:
    """Cells to the nearest node that still sees unvisited cells (most of them on ties)."""
    shape = free.shape
    best, best_gain = None, 0
    for q in neighbour_cells(*pos, free):
        if nodes[q]:
            g = int(unvisited[window(shape, *q, k)].sum())
            if g > best_gain:
                best, best_gain = q, g
    if best is not None:
        return [best]
    gain = box_sum(unvisited, k)
    goal = nodes & (gain > 0)
    goal[pos] = False
    if not goal.any():
        return []
    dist = bfs_distance(free[None], _one_hot(shape, pos), until=goal[None])[0]
    near = goal & (dist < UNREACHED)
    if not near.any():
        return []
    d_min = dist[near].min()
    ties = near & (dist == d_min)
    flat = np.argmax(np.where(ties, gain, -1))
    return path_to(dist, free, divmod(int(flat), shape[1]))


def _visible(free: np.ndarray, start: tuple[int, int], k: int) -> np.ndarray:
    """(H, W) bool: cells a k x k sensor sees from some free cell reachable from start."""
    reach = bfs_distance(free[None], _one_hot(free.shape, start))[0] < UNREACHED
    return ndimage.maximum_filter(reach, size=k, mode="constant", cval=False)


def _one_hot(shape: tuple[int, int], cell: tuple[int, int]) -> np.ndarray:
    out = np.zeros((1, *shape), dtype=bool)
    out[0, cell[0], cell[1]] = True
    return out


class NRLPlanner:
    """The paper's static Voronoi baseline; plans every environment at reset."""

    name = "nrl"
    learned = False

    def __init__(self, seeding: Seeding = "auto", launch_radius: int = 2, seed: int = 0) -> None:
        if seeding not in ("auto", "starts", "kmeans"):
            raise ConfigError("seeding", f"{seeding!r} is not auto, starts or kmeans")
        self.seeding = seeding
        self.launch_radius = launch_radius
        self.seed = seed
        self.plans: list[TeamPlan] = []

    def reset(self, env: CoverageEnv) -> None:
        inst = env.instances
        assert inst is not None, "reset the env before the planner"
        self.plans = [
            plan_team(
                inst.area[e],
                inst.obstacles[e],
                inst.needed[e],
                inst.starts[e],
                env.sensor_k,
                self.seeding,
                self.launch_radius,
                self.seed,
            )
            for e in range(env.num_envs)
        ]
        self.follower = PathFollower([p.paths for p in self.plans])
        self.free = inst.area & ~inst.obstacles
        self.steer = Steerer(env, self.seed)

    def __call__(self, env: CoverageEnv) -> np.ndarray:
        self.follower.advance(env.pos)
        self.follower.skip_parked(env)
        idle = self.follower.finished()
        targets = np.where(idle[..., None], env.pos, self.follower.current())
        return self.steer.step(env, targets, self.free, idle)

    @property
    def regions(self) -> np.ndarray:
        """(E, H, W) int owner of each needed cell (-1: none), from the last reset."""
        return np.stack([p.regions for p in self.plans])
