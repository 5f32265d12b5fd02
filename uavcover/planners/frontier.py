"""`frontier`: coordinated multi-robot frontier exploration (Burgard et al. 2005, IEEE T-RO 21(3)).

Each step, for every environment of the batch at once:

1. *Map.* What the agent knows (`env.knowledge_map()`: the team's coverage, or under
   communication delay its own sensing plus the team's as of d steps ago). Obstacles count
   only where sensed; unknown cells are assumed free (optimistic planning: an agent's
   neighbours are always inside its own sensor, so it never steps into the unknown blind).
   The area outline is known (it is the mission), and so is which cells need coverage.
2. *Cost.* V_i(t) = BFS steps from agent i to cell t on that map (one batched BFS for all
   agents of all environments).
3. *Utility.* A frontier cell is a known free cell whose k_i x k_i footprint holds unseen
   needed cells; that count is its expected information gain G. Burgard's utility is
   G - beta * V_i(t); we score G / (V_i(t) + 1), gain per step of getting there, which
   did better on every task we tried (see `FrontierPlanner`); beta= restores Burgard's.
4. *Coordination.* Greedily pick the best (agent, frontier) pair over the whole team, then
   discount: the cells in the chosen footprint, grown by `claim_margin` cells, no longer
   count as gain for anyone (the grid form of Burgard's U_t' -= P(t' visible from t)), and
   the chosen cell itself is taken. Repeat until every active agent has a target. A
   frontier whose gain teammates have all claimed ranks below every unclaimed one, but
   still beats standing idle.
5. *Re-plan every step*, so the team reacts to dropout, wind and stale knowledge. Under
   wind it prices every move by the chance that a gust turns it into a collision, both
   on the way (`grid.risk_distance`) and for the next step, teammates included
   (`steer.add_wind_risk`): it knows the turbulence p, as a mission does.

Under communication delay d each agent runs the assignment on its own view: its own
knowledge map, itself where it is, and its teammates where they were d steps ago (from the
env's trail), and keeps the target it gives itself.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from uavcover.env.belief import believed_positions
from uavcover.env.core import CoverageEnv
from uavcover.env.isolation import ISOLATION_BONUS, bonus_applies, gain_weights
from uavcover.planners.grid import UNREACHED, bfs_distance, box_sum
from uavcover.planners.steer import Steerer

#: Utility offset of frontiers whose whole gain is claimed by teammates' targets.
_CLAIMED = -1e6


class FrontierPlanner:
    """Greedy coordinated frontier assignment, re-planned every step.

    beta: None (default) scores a frontier by gain / (V + 1), information gain per step;
          a number uses Burgard's gain - beta * V instead (beta = 3 was the best of 1..8).
          On held-out seeds 5000.. the ratio was better on the default task (13.89 vs 14.22
          steps), co-located starts on 24 x 24 (38.25 vs 39.27) and a 7,9,9 team on 20 x 20
          (18.78 vs 19.83), and even with 8 agents on 22 x 22 (10.30 vs 10.20).
    claim_margin: a target claims its footprint grown by this many cells for the
          discount (1: the agent's next footprints overlap it too); 1 beat 0 and 2 on all
          four task families on the held-out seeds (default task 13.39 vs 13.89).
    predict_teammates: under communication delay, assign teammates to where they are
          believed to be now (`env.belief`: dead-reckoned along their last heard move)
          instead of where they were heard. Off by default, so that `frontier` stays the
          plain greedy baseline; the learned policy's features use it.
    isolation_bonus: count an isolated unseen cell this many extra times in a target's
          gain (`env.isolation`), so that the team picks up what greed leaves behind,
          where that pays (not under wind nor for a crowded team: `bonus_applies`). 0
          (plain frontier) by default, for the same reason; `frontier-plus` is frontier
          with both.
    """

    name = "frontier"
    learned = False

    def __init__(
        self,
        beta: float | None = None,
        claim_margin: int = 1,
        seed: int = 0,
        predict_teammates: bool = False,
        isolation_bonus: int = 0,
    ) -> None:
        self.beta = None if beta is None else float(beta)
        self.predict_teammates = bool(predict_teammates)
        self.isolation_bonus = int(isolation_bonus)
        self.claim_margin = int(claim_margin)
        self.seed = seed
        self.targets: np.ndarray | None = None

    def reset(self, env: CoverageEnv) -> None:
        self.steer = Steerer(env, self.seed, wind_aware=True)
        self.targets = None
        # the bonus per environment, where it pays (`env.isolation.bonus_applies`): the
        # areas, the team and the wind are fixed for the episode
        self._bonus = self.isolation_bonus * bonus_applies(
            env.sensor_k, env.instances.area.sum(axis=(1, 2)), env.config.wind
        )

    def __call__(self, env: CoverageEnv) -> np.ndarray:
        area = env.instances.area[:, None]
        if env.config.comm_delay > 0:
            known = env.knowledge_map()  # (E, n, H, W): each agent's own view
        else:
            known = (env.seen_map() | ~env.needed_map())[:, None]  # shared by the team
        unseen = ~known & env.needed_map()[:, None]
        # obstacles are known where sensed, and next to every agent (its action mask tells;
        # this matters only for 1 x 1 sensors); unknown cells are assumed free
        near = _around_agents(env)
        traversable = ~(env.blocked_map()[:, None] & (known | ~area | near[:, None]))
        if env.config.comm_delay > 0:
            self.targets = self._delayed_targets(env, unseen, known, traversable)
        else:
            self.targets = assign_targets(
                env,
                unseen,
                known,
                traversable,
                self.beta,
                claim_margin=self.claim_margin,
                isolation_bonus=self._bonus,
            )
        idle = (self.targets == env.pos).all(axis=-1)
        return self.steer.step(env, self.targets, traversable, idle)

    def _delayed_targets(
        self, env: CoverageEnv, unseen: np.ndarray, known: np.ndarray, traversable: np.ndarray
    ) -> np.ndarray:
        """Under delay d each agent runs the team assignment on its own view and keeps its
        own target: its map, itself where it is, teammates where they were d steps ago
        (or, with predict_teammates, dead-reckoned to now: `env.belief`)."""
        believed, believed_live = believed_positions(env, traversable, self.predict_teammates)
        believed_live &= ~env.done[:, None, None]
        targets = env.pos.copy()
        for i in range(env.n):
            pos = believed[:, i]
            alive = believed_live[:, i]
            view = slice(i, i + 1)
            mine = assign_targets(
                env,
                unseen[:, view],
                known[:, view],
                traversable[:, view],
                self.beta,
                pos,
                alive,
                self.claim_margin,
                self._bonus,
            )
            targets[:, i] = mine[:, i]
        return targets


def frontier_plus(**options: Any) -> FrontierPlanner:
    """`frontier-plus`: frontier with the two heuristics the learned policy's features
    carry (`isolation_bonus=ISOLATION_BONUS`, `predict_teammates=True`), so that a table
    can tell what the heuristics give from what the learning gives."""
    return FrontierPlanner(
        **{"isolation_bonus": ISOLATION_BONUS, "predict_teammates": True, **options}
    )


def assign_targets(
    env: CoverageEnv,
    unseen: np.ndarray,
    known: np.ndarray,
    traversable: np.ndarray,
    beta: float | None,
    pos: np.ndarray | None = None,
    live: np.ndarray | None = None,
    claim_margin: int = 1,
    isolation_bonus: int | np.ndarray = 0,
) -> np.ndarray:
    """Greedy coordinated targets (E, n, 2); an agent with nothing to do gets its own cell.

    beta: None scores gain / (V + 1); a number scores gain - beta * V.
    pos, live: the team's positions (E, n, 2) and active agents (E, n) as the planner
    knows them (default: the true ones).
    claim_margin: a chosen target claims its footprint grown by this many cells.
    isolation_bonus: extra count of an isolated unseen cell in a gain (`env.isolation`):
    one int, or (E,) per environment.

    unseen, known, traversable: (E, n, H, W) bool, agent i's view of its environment, or
    (E, 1, H, W) when the whole team shares one view (no communication delay).
    """
    e, n, h, w = env.num_envs, env.n, env.h, env.w
    traversable = np.broadcast_to(traversable, (e, n, h, w))
    pos = env.pos if pos is None else pos
    src = np.zeros((e, n, h, w), dtype=bool)
    src[np.arange(e)[:, None], np.arange(n)[None, :], pos[..., 0], pos[..., 1]] = True
    dist = bfs_distance(traversable.reshape(e * n, h, w), src.reshape(e * n, h, w))
    dist = dist.reshape(e, n, h, w)
    reachable = dist < UNREACHED
    dist = dist.astype(np.float64)
    ks = env.sensor_k
    base_gain = _gains(unseen, ks, isolation_bonus)
    candidate = known & traversable & reachable & (base_gain > 0)
    # an agent whose known cells all see nothing new (k = 1, or a stale view) may head
    # into the unknown instead
    blind = ~candidate.any(axis=(2, 3))
    candidate |= blind[:, :, None, None] & traversable & reachable & (base_gain > 0)
    # a frontier whose gain teammates have all claimed ranks below every unclaimed one,
    # but still beats standing idle
    if beta is None:  # gain per step: the footprint is sensed on arrival, step V + 1
        per_gain = 1.0 / (dist + 1.0)
        fallback = (_CLAIMED + base_gain) - dist
    else:
        per_gain = 1.0
        fallback = (_CLAIMED + base_gain) - beta * dist
    fallback = np.where(candidate, fallback, -np.inf)
    if live is None:
        live = env.active & ~env.done[:, None]
    targets = pos.copy()
    claimed = np.zeros((e, h, w), dtype=bool)
    taken = np.zeros((e, h, w), dtype=bool)
    todo = live.copy()
    env_idx = np.arange(e)
    for _ in range(n):
        if not todo.any():
            break
        gain = _gains(unseen & ~claimed[:, None], ks, isolation_bonus)
        score = gain * per_gain if beta is None else gain - beta * dist
        util = np.where(candidate & (gain > 0), score, fallback)
        util[~todo] = -np.inf
        util[taken[:, None].repeat(n, axis=1)] = -np.inf
        util = util.reshape(e, -1)
        best = util.argmax(axis=1)
        has = np.isfinite(util[env_idx, best])
        if not has.any():
            break
        agent, cell = np.divmod(best, h * w)
        row, col = np.divmod(cell, w)
        envs, agent, row, col = env_idx[has], agent[has], row[has], col[has]
        targets[envs, agent] = np.stack([row, col], axis=-1)
        todo[envs, agent] = False
        taken[envs, row, col] = True
        for k in np.unique(ks[agent]):
            sel = ks[agent] == k
            reach = int(k) // 2 + claim_margin
            off = np.arange(-reach, reach + 1)
            rr = (row[sel, None, None] + off[None, :, None]).repeat(len(off), axis=2)
            cc = (col[sel, None, None] + off[None, None, :]).repeat(len(off), axis=1)
            ee = np.broadcast_to(envs[sel, None, None], rr.shape)
            inside = (rr >= 0) & (rr < h) & (cc >= 0) & (cc < w)
            claimed[ee[inside], rr[inside], cc[inside]] = True
    return targets


def _around_agents(env: CoverageEnv) -> np.ndarray:
    """(E, H, W) bool: the 3 x 3 neighbourhoods of the active agents."""
    e, h, w = env.num_envs, env.h, env.w
    near = np.zeros((e, h + 2, w + 2), dtype=bool)
    live = env.active
    env_idx = np.broadcast_to(np.arange(e)[:, None], live.shape)[live]
    r, c = env.pos[live, 0] + 1, env.pos[live, 1] + 1
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            near[env_idx, r + dr, c + dc] = True
    return near[:, 1:-1, 1:-1]


def _gains(
    unseen: np.ndarray, ks: np.ndarray, isolation_bonus: int | np.ndarray = 0
) -> np.ndarray:
    """Unseen cells in agent i's own k_i footprint around every cell, (E, n, H, W) int32;
    with isolation_bonus, isolated ones count 1 + bonus (`env.isolation.gain_weights`).

    unseen: (E, n, H, W), or (E, 1, H, W) shared by the team (one box sum per sensor size).
    """
    if np.any(isolation_bonus):
        unseen = gain_weights(unseen, isolation_bonus)
    e, _, h, w = unseen.shape
    out = np.zeros((e, len(ks), h, w), dtype=np.int32)
    for k in np.unique(ks):
        sel = ks == k
        if unseen.shape[1] == 1:
            out[:, sel] = box_sum(unseen[:, 0], int(k))[:, None]
        else:
            out[:, sel] = box_sum(unseen[:, sel], int(k))
    return out
