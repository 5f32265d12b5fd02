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

from uavcover.env.actions import DELTAS, IS_DIAGONAL, WIND_NEIGHBOURS, WIND_RISK_WEIGHT
from uavcover.env.core import CoverageEnv
from uavcover.planners.grid import UNREACHED, bfs_distance, risk_distance

#: Cost of staying put, on top of the current distance: a detour of equal length beats
#: waiting, a longer one does not.
STAY_PENALTY = 0.5


def target_costs(
    env: CoverageEnv,
    targets: np.ndarray,
    traversable: np.ndarray,
    fields: list | None = None,
    wind_weight: float | None = None,
) -> np.ndarray:
    """Steps to each agent's target after each action, (E, n, 9) float (inf: off the map).

    targets:     (E, n, 2) int target cell per agent.
    traversable: (E, H, W) or (E, n, H, W) bool, where the planner believes it may move.
    fields:      if a list, the BFS fields (E, n, H, W) float (steps to agent i's target)
                 are appended to it, for `make_way`.
    wind_weight: under wind, price each move by the chance a gust makes it illegal
                 (`grid.risk_distance`) instead of plain steps.
    """
    e, n, h, w = env.num_envs, env.n, env.h, env.w
    free = np.broadcast_to(
        traversable if traversable.ndim == 4 else traversable[:, None], (e, n, h, w)
    ).reshape(e * n, h, w)
    src = np.zeros((e * n, h, w), dtype=bool)
    t = targets.reshape(e * n, 2)
    src[np.arange(e * n), t[:, 0], t[:, 1]] = True
    pos = env.pos.reshape(e * n, 2)
    if wind_weight is not None and env.config.wind > 0:
        dist = risk_distance(free, src, env.config.wind, wind_weight)
    else:
        dist = bfs_distance(free, src, stop_at=pos).astype(np.float64)
        dist[dist >= UNREACHED] = np.inf
    if fields is not None:
        fields.append(dist.reshape(e, n, h, w))
    cost = values_after_moves(dist, np.arange(e * n), pos)
    here = cost[:, 0]
    cost[:, 0] = np.where(np.isfinite(here), here, float(UNREACHED)) + STAY_PENALTY
    return cost.reshape(e, n, 9)


def values_after_moves(fields: np.ndarray, which: np.ndarray, pos: np.ndarray) -> np.ndarray:
    """(B, 9) float: field `which[b]` at the cell each of the 9 actions takes `pos[b]` to
    (action 0: the cell itself); inf where the move leaves the grid.

    fields: (F, H, W) per-cell values; which: (B,) int field index per row; pos: (B, 2) int.
    """
    h, w = fields.shape[1:]
    rows = pos[:, 0, None] + DELTAS[None, :, 0]  # (B, 9)
    cols = pos[:, 1, None] + DELTAS[None, :, 1]
    inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
    at = fields[which[:, None], rows.clip(0, h - 1), cols.clip(0, w - 1)]
    return np.where(inside, at, np.inf)


def choose_actions(
    env: CoverageEnv,
    cost: np.ndarray,
    rng: np.random.Generator | None = None,
    order: np.ndarray | None = None,
) -> np.ndarray:
    """The cheapest action per agent that no teammate's chosen move collides with, (E, n).

    cost: (E, n, 9) float per action (inf = unwanted). Agents choose one after another, in
    `order` ((E, n) agent indices, first chooses first) or else in an order that rotates
    with the step so that none always yields; each avoids the env's certain collisions
    (`action_mask`) and the targets and crossing points of the moves chosen before it.
    Stay is always possible, so every agent gets an action. `rng` adds a tiny tie-breaking
    jitter that keeps two agents from mirroring each other forever.
    """
    e, n, h, w = env.num_envs, env.n, env.h, env.w
    cost = np.where(env.action_mask(), cost, np.inf)
    if rng is not None:
        cost = cost + rng.uniform(0.0, 1e-3, size=cost.shape)
    if order is None:
        order = np.broadcast_to((np.arange(n) + env.t) % n, (e, n))
    claimed = np.zeros((e, h, w), dtype=bool)
    crossing = np.zeros((e, 2 * h + 1, 2 * w + 1), dtype=bool)  # midpoints of diagonal moves
    actions = np.zeros((e, n), dtype=np.int64)
    env_idx = np.arange(e)
    for rank in range(n):
        i = order[:, rank]  # (E,) the agent choosing now, per environment
        pos = env.pos[env_idx, i]  # (E, 2)
        rows = pos[:, 0, None] + DELTAS[None, :, 0]  # (E, 9)
        cols = pos[:, 1, None] + DELTAS[None, :, 1]
        rc, cc = rows.clip(0, h - 1), cols.clip(0, w - 1)
        mid_r = 2 * pos[:, 0, None] + DELTAS[None, :, 0]
        mid_c = 2 * pos[:, 1, None] + DELTAS[None, :, 1]
        bad = claimed[env_idx[:, None], rc, cc]
        bad |= IS_DIAGONAL[None, :] & crossing[env_idx[:, None], mid_r.clip(0), mid_c.clip(0)]
        bad[:, 0] = False
        c_i = np.where(bad, np.inf, cost[env_idx, i])
        c_i[:, 0] = np.where(np.isfinite(c_i[:, 0]), c_i[:, 0], 0.0)
        a = np.argmin(c_i, axis=1)
        actions[env_idx, i] = a
        moving = a != 0
        claimed[env_idx[moving], rows[moving, a[moving]], cols[moving, a[moving]]] = True
        diag = moving & IS_DIAGONAL[a]
        crossing[env_idx[diag], mid_r[diag, a[diag]], mid_c[diag, a[diag]]] = True
    return actions


class Steerer:
    """Per-planner steering state: target costs -> make way -> (wind risk) -> actions.

    An agent that has just stepped aside for a teammate chooses last for `HOLD` steps, so
    that it does not step straight back into the teammate's way.
    """

    HOLD = 2

    def __init__(self, env: CoverageEnv, seed: int = 0, wind_aware: bool = False) -> None:
        self.rng = np.random.default_rng([seed, int(env.seeds[0])])
        self.hold = np.zeros((env.num_envs, env.n), dtype=np.int64)
        self.wind_aware = wind_aware

    def costs(
        self, env: CoverageEnv, targets: np.ndarray, traversable: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(cost (E, n, 9), BFS fields (E, n, H, W)) of `target_costs`."""
        fields: list = []
        weight = WIND_RISK_WEIGHT if self.wind_aware else None
        cost = target_costs(env, targets, traversable, fields, weight)
        return cost, fields[0]

    def act(
        self, env: CoverageEnv, cost: np.ndarray, field: np.ndarray, idle: np.ndarray
    ) -> np.ndarray:
        """Actions (E, n) from costs; idle (E, n): agents with nothing left to do."""
        yielded = make_way(env, cost, idle, field)
        if self.wind_aware:
            add_wind_risk(env, cost, WIND_RISK_WEIGHT)
        self.hold = np.maximum(self.hold - 1, 0)
        self.hold[yielded] = self.HOLD
        n = env.n
        rank = (np.arange(n)[None, :] - env.t) % n  # the rotating order
        order = np.argsort(self.hold * n + rank, axis=1, kind="stable")
        return choose_actions(env, cost, self.rng, order)

    def step(
        self, env: CoverageEnv, targets: np.ndarray, traversable: np.ndarray, idle: np.ndarray
    ) -> np.ndarray:
        """Actions (E, n) that head for targets (E, n, 2) over the believed map."""
        cost, field = self.costs(env, targets, traversable)
        return self.act(env, cost, field, idle)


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

    def skip_parked(self, env: CoverageEnv, patience: int = 3) -> None:
        """Skip a waypoint a finished teammate has parked on while this agent waited.

        A teammate that has finished its own plan in a dead end (say) cannot always step
        aside; after `patience` steps without moving the waiting agent gives that waypoint
        up (the parked teammate has seen its footprint's middle anyway).
        """
        moved = (env.pos != self._last_pos).any(axis=-1) if hasattr(self, "_last_pos") else True
        self._last_pos = env.pos.copy()
        self._waited = np.where(moved, 0, getattr(self, "_waited", 0) + 1)
        cur = self.current()
        done = self.finished()
        parked = (cur[:, :, None, :] == env.pos[:, None, :, :]).all(axis=-1)  # (E, i, j)
        parked &= (done & env.active)[:, None, :] & ~np.eye(env.n, dtype=bool)[None]
        give_up = ~done & parked.any(axis=2) & (self._waited >= patience)
        self.index += give_up
        self._waited = np.where(give_up, 0, self._waited)


def make_way(
    env: CoverageEnv, cost: np.ndarray, idle: np.ndarray, field: np.ndarray | None = None
) -> np.ndarray:
    """Send agents out of the cell a teammate's cheapest move leads into (edits cost).

    cost: (E, n, 9) from `target_costs`; idle: (E, n) bool, agents with nothing left to do;
    field: (E, n, H, W) the BFS fields `target_costs` can hand back (better side steps).
    Without this an agent that has finished its work on a corridor cell would block a
    teammate whose way runs through it for the rest of the episode, and two agents meeting
    head-on would wait for each other forever. The idle agent, or of two meeting head-on
    the one that can step off the other's way (else the higher index), moves aside:
    preferably to a neighbour that is no closer to the teammate's target than the teammate
    is (off its way), else to one no teammate heads for; staying is the last resort.
    Returns (E, n) bool: the agents sent aside.
    """
    e, n, h, w = env.num_envs, env.n, env.h, env.w
    live = env.active & ~env.done[:, None]
    best = np.argmin(cost, axis=2)  # what each agent would do if nobody stood in its way
    want = env.pos + DELTAS[best]  # (E, n, 2)
    moving = live & ~idle & (best != 0)
    blocked = (env.pos[:, :, None, :] == want[:, None, :, :]).all(axis=-1)  # (E, i, j)
    blocked &= moving[:, None, :] & ~np.eye(n, dtype=bool)[None]
    head_on = blocked & blocked.transpose(0, 2, 1)
    if not ((idle & live)[:, :, None] & blocked).any() and not head_on.any():
        return np.zeros((e, n), dtype=bool)
    landing = env.pos[:, :, None, :] + DELTAS[None, None]  # (E, n, 9, 2)
    mask = env.action_mask()
    if field is not None:
        lr, lc = landing[..., 0].clip(0, h - 1), landing[..., 1].clip(0, w - 1)
        ei = np.arange(e)[:, None, None, None]
        oi = np.arange(n)[None, None, None, :]
        there = field[ei, oi, lr[..., None], lc[..., None]]  # (E, y, 9, o) other's steps
        now = field[np.arange(e)[:, None], np.arange(n)[None, :], env.pos[..., 0], env.pos[..., 1]]
        off_way = there >= now[:, None, None, :]  # (E, y, 9, o)
    else:
        off_way = np.zeros((e, n, 9, n), dtype=bool)
    # partners[e, y, o]: o is held up by y
    partners = blocked
    side = (off_way | ~partners[:, :, None, :]).all(axis=-1) & mask
    side[..., 0] = False
    has_side = side.any(axis=-1)  # (E, n)
    higher = np.arange(n)[:, None] > np.arange(n)[None, :]
    prefer = has_side[:, :, None] & ~has_side[:, None, :]
    tie = (has_side[:, :, None] == has_side[:, None, :]) & higher[None]
    yields = live & (head_on & (prefer | tie)).any(axis=2)
    blocking = (idle & live & blocked.any(axis=2)) | yields
    if not blocking.any():
        return blocking
    wanted = (landing[:, :, :, None, :] == want[:, None, None, :, :]).all(axis=-1)
    wanted = (wanted & moving[:, None, None, :]).any(axis=-1)
    away = np.where(side, 1.0, 6.0) + 5.0 * wanted
    away[..., 0] = 20.0
    cost[blocking] = away[blocking]
    return blocking


def add_wind_risk(env: CoverageEnv, cost: np.ndarray, weight: float = WIND_RISK_WEIGHT) -> None:
    """Make moves a gust could turn into a collision dearer (edits cost (E, n, 9)).

    With wind p a move becomes one of its two neighbouring directions with p / 2 each;
    if that direction is a certain collision (`action_mask`: obstacles, corners and
    teammates' cells) the agent would be lost. Adds weight times that probability.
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
    cost += weight * risk
