"""From target cells to actions: BFS steering and collision-free action choice.

Every classical planner decides *where* each agent should go (a target cell per agent) and
leaves *how* to this module: a batched BFS from the targets over the map the planner
believes in gives each of the 9 actions a cost (steps to the target after the move), and
`choose_actions` picks, agent by agent, the cheapest action that cannot collide with the
moves already chosen for teammates this step. In the evaluation task ("deactivate") a
collision ends the agent, so no planner should ever walk into one on purpose.
"""

from __future__ import annotations

import numpy as np

from uavcover.env.actions import DELTAS, IS_DIAGONAL, WIND_NEIGHBOURS
from uavcover.env.core import CoverageEnv
from uavcover.planners.grid import UNREACHED, bfs_distance

#: Cost of staying put, on top of the current distance: a detour of equal length beats
#: waiting, a longer one does not.
STAY_PENALTY = 0.5


def target_costs(env: CoverageEnv, targets: np.ndarray, traversable: np.ndarray) -> np.ndarray:
    """Steps to each agent's target after each action, (E, n, 9) float (inf: off the map).

    targets:     (E, n, 2) int target cell per agent.
    traversable: (E, H, W) or (E, n, H, W) bool, where the planner believes it may move.
    """
    e, n, h, w = env.num_envs, env.n, env.h, env.w
    free = np.broadcast_to(
        traversable if traversable.ndim == 4 else traversable[:, None], (e, n, h, w)
    ).reshape(e * n, h, w)
    src = np.zeros((e * n, h, w), dtype=bool)
    t = targets.reshape(e * n, 2)
    src[np.arange(e * n), t[:, 0], t[:, 1]] = True
    pos = env.pos.reshape(e * n, 2)
    dist = bfs_distance(free, src, stop_at=pos).astype(np.float64)
    dist[dist >= UNREACHED] = np.inf
    rows = pos[:, 0, None] + DELTAS[None, :, 0]  # (B, 9)
    cols = pos[:, 1, None] + DELTAS[None, :, 1]
    inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
    b = np.broadcast_to(np.arange(e * n)[:, None], rows.shape)
    cost = np.where(inside, dist[b, rows.clip(0, h - 1), cols.clip(0, w - 1)], np.inf)
    here = cost[:, 0]
    cost[:, 0] = np.where(np.isfinite(here), here, float(UNREACHED)) + STAY_PENALTY
    return cost.reshape(e, n, 9)


def choose_actions(
    env: CoverageEnv, cost: np.ndarray, rng: np.random.Generator | None = None
) -> np.ndarray:
    """The cheapest action per agent that no teammate's chosen move collides with, (E, n).

    cost: (E, n, 9) float per action (inf = unwanted). Agents choose in an order that
    rotates with the step so that none always yields; each avoids the env's certain
    collisions (`action_mask`) and the targets and crossing points of the moves chosen
    before it. Stay is always possible, so every agent gets an action. `rng` adds a tiny
    tie-breaking jitter that keeps two agents from mirroring each other forever.
    """
    e, n, h, w = env.num_envs, env.n, env.h, env.w
    cost = np.where(env.action_mask(), cost, np.inf)
    if rng is not None:
        cost = cost + rng.uniform(0.0, 1e-3, size=cost.shape)
    claimed = np.zeros((e, h, w), dtype=bool)
    crossing = np.zeros((e, 2 * h + 1, 2 * w + 1), dtype=bool)  # midpoints of diagonal moves
    actions = np.zeros((e, n), dtype=np.int64)
    env_idx = np.arange(e)
    for i in (np.arange(n) + env.t) % n:
        rows = env.pos[:, i, 0, None] + DELTAS[None, :, 0]  # (E, 9)
        cols = env.pos[:, i, 1, None] + DELTAS[None, :, 1]
        rc, cc = rows.clip(0, h - 1), cols.clip(0, w - 1)
        mid_r = 2 * env.pos[:, i, 0, None] + DELTAS[None, :, 0]
        mid_c = 2 * env.pos[:, i, 1, None] + DELTAS[None, :, 1]
        bad = claimed[env_idx[:, None], rc, cc]
        bad |= IS_DIAGONAL[None, :] & crossing[env_idx[:, None], mid_r.clip(0), mid_c.clip(0)]
        bad[:, 0] = False
        c_i = np.where(bad, np.inf, cost[:, i])
        c_i[:, 0] = np.where(np.isfinite(c_i[:, 0]), c_i[:, 0], 0.0)
        a = np.argmin(c_i, axis=1)
        actions[:, i] = a
        moving = a != 0
        claimed[env_idx[moving], rows[moving, a[moving]], cols[moving, a[moving]]] = True
        diag = moving & IS_DIAGONAL[a]
        crossing[env_idx[diag], mid_r[diag, a[diag]], mid_c[diag, a[diag]]] = True
    return actions


class PathFollower:
    """Executes per-agent waypoint lists, steering back by BFS when pushed off them.

    Waypoints need not be adjacent; the follower heads for the next unreached one. A
    waypoint counts as reached when the agent stands on it; `skip` (a callable giving a
    (E, n) bool per current waypoint) lets a planner drop waypoints it learns are blocked.
    """

    def __init__(self, plans: list[list[np.ndarray]]) -> None:
        # plans[e][i]: (L, 2) int waypoints of agent i in env e
        self.plans = plans
        e, n = len(plans), len(plans[0]) if plans else 0
        self.index = np.zeros((e, n), dtype=np.int64)
        longest = max((len(p) for ps in plans for p in ps), default=0)
        self.cells = np.full((e, n, max(longest, 1), 2), -1, dtype=np.int64)
        self.length = np.zeros((e, n), dtype=np.int64)
        for ei, ps in enumerate(plans):
            for i, p in enumerate(ps):
                if len(p):
                    self.cells[ei, i, : len(p)] = p
                self.length[ei, i] = len(p)

    def advance(self, pos: np.ndarray, skip: np.ndarray | None = None) -> None:
        """Move each agent's pointer past waypoints reached (pos (E, n, 2)) or skipped."""
        while True:
            cur = self.current()
            live = self.index < self.length
            hit = live & (cur == pos).all(axis=-1)
            if skip is not None:
                hit |= live & skip(cur)
            if not hit.any():
                return
            self.index += hit

    def current(self) -> np.ndarray:
        """(E, n, 2) the waypoint each agent heads for (its last one once finished)."""
        idx = np.minimum(self.index, np.maximum(self.length - 1, 0))
        return np.take_along_axis(self.cells, idx[..., None, None], axis=2)[:, :, 0]

    def finished(self) -> np.ndarray:
        """(E, n) bool, the agent has reached (or skipped) all its waypoints."""
        return self.index >= self.length


def make_way(env: CoverageEnv, cost: np.ndarray, targets: np.ndarray, idle: np.ndarray) -> None:
    """Send idle agents that stand on a teammate's target out of the way (edits cost).

    cost: (E, n, 9) from `target_costs`; targets: (E, n, 2); idle: (E, n) bool, agents with
    nothing left to do. Without this an agent that has finished its plan on a corridor cell
    would block a teammate whose plan runs through it for the rest of the episode.
    """
    n = env.n
    live = env.active & ~env.done[:, None]
    on_target = (env.pos[:, :, None, :] == targets[:, None, :, :]).all(axis=-1)  # (E, i, j)
    on_target &= ~np.eye(n, dtype=bool)[None] & live[:, None, :]
    blocking = idle & live & on_target.any(axis=2)
    if not blocking.any():
        return
    landing = env.pos[:, :, None, :] + DELTAS[None, None]  # (E, n, 9, 2)
    wanted = (landing[:, :, :, None, :] == targets[:, None, None, :, :]).all(axis=-1).any(axis=-1)
    away = 1.0 + 5.0 * wanted
    away[..., 0] = 20.0
    cost[blocking] = away[blocking]


#: Largest cost a gust risk adds to a move: a risky step towards the target still beats
#: waiting (STAY_PENALTY), but a safe step of equal length, or a one-step detour, wins.
WIND_RISK_CAP = 1.4


def add_wind_risk(env: CoverageEnv, cost: np.ndarray) -> None:
    """Make moves a gust could turn into a collision dearer (edits cost (E, n, 9)).

    With wind p a move becomes one of its two neighbouring directions with p / 2 each;
    if that direction is a certain collision (`action_mask`) the agent would be lost in the
    evaluation task. The added cost is 14 per unit of that probability, capped.
    """
    p = env.config.wind
    if p <= 0:
        return
    bad = ~env.action_mask()  # (E, n, 9)
    risk = (
        0.5
        * p
        * (bad[..., WIND_NEIGHBOURS[:, 0]].astype(np.float64) + bad[..., WIND_NEIGHBOURS[:, 1]])
    )
    risk[..., 0] = 0.0
    cost += np.minimum(14.0 * risk, WIND_RISK_CAP)
