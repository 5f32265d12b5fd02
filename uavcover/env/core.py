"""The batched coverage environment: E environments stepped at once, state as arrays.

Rules (the README's "The coverage task" summarises them):

- A step moves every active agent by its action (9 actions, `actions.DELTAS`). Wind
  first replaces a move by a neighbouring direction with probability p.
- A move is a collision when its target cell is blocked (obstacle, outside the area,
  off-map), when it is diagonal past a blocked orthogonal neighbour (no corner cutting, so
  that a leg between cell centres never grazes a blocked cell), when the target is held by
  another active agent, when two agents target one cell, or when two moves cross (swap, or
  diagonals through one corner). Mode "stop": the agent stays and is penalised; mode
  "deactivate" (the paper's task): it stays and becomes inactive.
- Dropout happens at the start of a step; a dropped agent no longer acts or senses.
- After moving, each active agent senses the k x k window centred on it. An episode ends
  when every needed cell has been seen, when no agent is active, or at max_steps; an
  environment that has ended stays frozen until the next reset.
- With communication delay d, agent i's visit history is its own sensing plus the team's
  coverage as it was d steps ago (teammates' footprints arrive d steps late).

One uint8 code map per environment holds both the coverage state and the blocked bit, padded
by P cells (P >= every window radius) so that windows never need clipping. The padding is
blocked and needs no coverage. Moves and collisions are array operations over the whole
batch; sensing and observations are compiled loops over agents (`kernels.py`).

Over 400 lines on purpose: the step's rules act on one set of state arrays, and the
class is the env's whole public API (the PettingZoo wrapper and the features read it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uavcover.env import kernels, rng
from uavcover.env.actions import DELTAS, NUM_ACTIONS, STEP_LENGTH, WIND_NEIGHBOURS
from uavcover.env.codes import BLOCKED, COVERAGE_BITS, FREE_OF_NEED, SEEN, UNSEEN
from uavcover.env.config import TaskConfig
from uavcover.env.instances import Instances, MapSpec, generate
from uavcover.env.moves import action_mask, collisions, set_cells
from uavcover.env.observe import far_field_bins, obs_dim
from uavcover.errors import ConfigError


@dataclass(frozen=True)
class SensorGroup:
    """The agents sharing one sensor size k; their observations form one array."""

    k: int
    agents: np.ndarray  # (n_k,) agent indices, ascending
    obs_dim: int


@dataclass
class StepResult:
    """What reset and step return. Arrays are the env's buffers: copy what you keep.

    obs:     k -> (E, n_k, obs_dim(k)) float32 in [0, 1], agents of `env.groups[g]` order.
    rewards: (E, n) float32.
    done:    (E,) bool, the episode of that environment is over.
    active:  (E, n) bool, the agent still acts.
    """

    obs: dict[int, np.ndarray]
    rewards: np.ndarray
    done: np.ndarray
    active: np.ndarray


class CoverageEnv:
    """A batch of `num_envs` coverage environments under one TaskConfig (and MapSpec)."""

    def __init__(
        self, config: TaskConfig, num_envs: int = 1, map_spec: MapSpec | None = None
    ) -> None:
        if num_envs < 1:
            raise ConfigError("envs", f"must be at least 1, got {num_envs}")
        self.config = config
        self.map_spec = map_spec or MapSpec()
        self.num_envs = e = num_envs
        self.n = n = config.agents
        self.h, self.w = h, w = config.height, config.width
        j, m = config.near_field, config.far_field
        self.pad = p = max(max(config.sensors) // 2, j // 2, 1)  # type: ignore[arg-type]
        self.hp, self.wp = hp, wp = h + 2 * p, w + 2 * p
        self.cells = hp * wp
        self.groups: tuple[SensorGroup, ...] = tuple(
            SensorGroup(
                k,
                np.array([i for i, s in enumerate(config.sensors) if s == k], dtype=np.int64),  # type: ignore[arg-type]
                obs_dim(k, j, m),
            )
            for k in config.sensor_types
        )
        self.sensor_k = np.array(config.sensors, dtype=np.int64)

        self._move_off = DELTAS[:, 0] * wp + DELTAS[:, 1]  # (9,) flat offset of each move
        self._interior = (slice(None), slice(p, p + h), slice(p, p + w))

        # state (allocated once; reset fills it)
        self.code = np.full((e, self.cells), FREE_OF_NEED | BLOCKED, dtype=np.uint8)
        self.occ = np.zeros((e, self.cells), dtype=bool)
        self.pos = np.zeros((e, n, 2), dtype=np.int64)
        self.flat = np.zeros((e, n), dtype=np.int64)  # padded flat index of each agent's cell
        self.active = np.zeros((e, n), dtype=bool)
        self.done = np.zeros(e, dtype=bool)
        self.last_action = np.zeros((e, n), dtype=np.int64)
        self.t = 0
        self.seeds = np.zeros(e, dtype=np.uint64)
        self.drop_step = np.zeros((e, n), dtype=np.int64)
        self.needed_total = np.zeros(e, dtype=np.int64)
        self.remaining = np.zeros(e, dtype=np.int64)
        self.instances: Instances | None = None

        # metrics
        self.completion_step = np.zeros(e, dtype=np.int64)
        self.path_length = np.zeros((e, n), dtype=np.float64)
        self.redundant = np.zeros((e, n), dtype=np.int64)
        self.collisions = np.zeros((e, n), dtype=np.int64)
        self.dropped = np.zeros((e, n), dtype=bool)
        self.coverage_curve = np.zeros((e, config.max_steps + 1), dtype=np.float32)
        self.trail = np.zeros((e, config.max_steps + 1, n, 2), dtype=np.int16)
        self.trail_active = np.zeros((e, config.max_steps + 1, n), dtype=bool)

        # communication delay: own sensing per agent and a ring of past team maps
        d = config.comm_delay
        if d > 0:
            self.own = np.zeros((e * n, self.cells), dtype=bool)
            self.history = np.zeros((d + 1, e, self.cells), dtype=np.uint8)
            self.know = np.zeros((e * n, self.cells), dtype=bool)
        self._bins, self._bin_area = far_field_bins(h, w, m)
        self._inv_area = (1.0 / self._bin_area).astype(np.float32)
        self._sat = np.zeros((e * n if d > 0 else e, h + 1, w + 1), dtype=np.float32)
        self._n_new = np.zeros((e, n), dtype=np.int64)
        self._n_again = np.zeros((e, n), dtype=np.int64)

        self.obs = {
            g.k: np.zeros((e, len(g.agents), g.obs_dim), dtype=np.float32) for g in self.groups
        }
        self.rewards = np.zeros((e, n), dtype=np.float32)

    # -- public API --------------------------------------------------------------------------
    def reset(self, seeds: int | np.ndarray | list[int] | None = None) -> StepResult:
        """Start new episodes. seeds: one int per env (array (E,)), or a base seed s -> s..s+E-1."""
        e, p = self.num_envs, self.pad
        if seeds is None:
            seeds = 0
        seeds = np.asarray(seeds)
        if seeds.ndim == 0:
            seeds = int(seeds) + np.arange(e)
        if seeds.shape != (e,):
            raise ConfigError("seeds", f"{seeds.shape[0]} seeds for {e} environments")
        self.seeds = seeds.astype(np.uint64)
        inst = generate(self.config, self.seeds, self.map_spec)
        self.instances = inst

        code = self.code.reshape(e, self.hp, self.wp)
        code[:] = FREE_OF_NEED | BLOCKED
        code[self._interior] = np.where(inst.needed, UNSEEN, FREE_OF_NEED) | np.where(
            ~inst.area | inst.obstacles, BLOCKED, 0
        )
        self.needed_total[:] = inst.needed.reshape(e, -1).sum(axis=1)
        self.remaining[:] = self.needed_total

        self.pos[:] = inst.starts
        self.flat[:] = (inst.starts[..., 0] + p) * self.wp + inst.starts[..., 1] + p
        self.active[:] = True
        self.done[:] = False
        self.occ[:] = False
        self._occupy(self.active, True)
        self.last_action[:] = 0
        self.t = 0
        self._schedule_drops()

        self.completion_step[:] = self.config.max_steps
        self.path_length[:] = 0
        self.redundant[:] = 0
        self.collisions[:] = 0
        self.dropped[:] = False
        self.trail[:] = 0
        self.trail_active[:] = False
        if self.config.comm_delay > 0:
            self.own[:] = False
            self.history_start = self.code & COVERAGE_BITS  # before anyone sensed

        self.rewards[:] = 0
        self._sense(self.active)
        self._record()
        self.done[:] = self.remaining == 0
        self.completion_step[self.done] = 0
        self._observe()
        return StepResult(self.obs, self.rewards, self.done, self.active)

    def step(self, actions: np.ndarray) -> StepResult:
        """Advance every environment by one step. actions: (E, n) ints in 0..8."""
        cfg = self.config
        a = np.asarray(actions)
        if a.shape != (self.num_envs, self.n):
            raise ConfigError("actions", f"shape {a.shape} should be {(self.num_envs, self.n)}")
        if a.size and (a.min() < 0 or a.max() >= NUM_ACTIONS):
            raise ConfigError("actions", "action indices must be in 0..8")
        if self.done.all():  # every episode is over: nothing moves until the next reset
            self.rewards[:] = 0
            return StepResult(self.obs, self.rewards, self.done, self.active)
        self.t += 1
        t = self.t
        live_env = ~self.done
        self._dropout(live_env)
        acting = self.active & live_env[:, None]
        a = np.where(acting, a, 0).astype(np.int64)
        if cfg.wind > 0:
            gust = rng.uniform(self.seeds, t, self.n, rng.STREAM_WIND) < cfg.wind
            side = (rng.uniform(self.seeds, t, self.n, rng.STREAM_WIND_SIDE) < 0.5).astype(np.int64)
            a = np.where(gust & (a != 0), WIND_NEIGHBOURS[a, side], a)

        collided = self._collisions(a)
        moving = (a != 0) & ~collided
        self.rewards[:] = 0
        if cfg.collision == "deactivate":
            gone = collided
            self.active &= ~gone
            self._occupy(gone, False)
        self.rewards -= cfg.rewards.collision * collided
        self.collisions += collided

        if moving.any():
            self._occupy(moving, False)
            self.flat = np.where(moving, self.flat + self._move_off[a], self.flat)
            self._occupy(moving, True)
            self.pos += DELTAS[a] * moving[..., None]
            self.path_length += STEP_LENGTH[a] * moving
        self.last_action[:] = np.where(acting, a, self.last_action)

        before = self.remaining.copy()
        self._sense(self.active & live_env[:, None], reward=True)
        # The paper's "fraction of unseen cells uncovered during a time step": relative to
        # what was still unseen, so the last cells of an area are worth as much as the first.
        team_gain = (before - self.remaining) / np.maximum(before, 1)
        finished = live_env & (self.remaining == 0)
        self.rewards += (cfg.rewards.progress * team_gain)[:, None] * acting
        self.rewards += cfg.rewards.terminal * finished[:, None] * acting
        if cfg.rewards.step_cost:
            self.rewards -= cfg.rewards.step_cost * (acting & ~finished[:, None])
        self.completion_step[finished] = t
        self._record()
        self.done |= finished | ~self.active.any(axis=1) | (t >= cfg.max_steps)
        # an episode over before this step keeps its observation: nothing it is made of
        # changed (no move, no sensing), unless a delay's past view is still catching up
        self._observe(None if cfg.comm_delay else np.flatnonzero(live_env))
        return StepResult(self.obs, self.rewards, self.done, self.active)

    def mark_seen(self, seen: np.ndarray, last_action: np.ndarray | None = None) -> None:
        """Set state observed elsewhere (e.g. a real flight) and refresh the observations.

        seen: (E, H, W) bool cells already covered (added to the team's coverage; the
        episode of an environment left with nothing to see ends). last_action: (E, n)
        moves the agents are making (0..8), part of the observation.
        """
        grid = self._grid()  # a view into self.code
        newly = ((grid & COVERAGE_BITS) == UNSEEN) & np.asarray(seen, dtype=bool)
        if newly.any():
            grid[newly] = (grid[newly] & ~np.uint8(COVERAGE_BITS)) | np.uint8(SEEN)
            self.remaining -= newly.reshape(self.num_envs, -1).sum(axis=1)
            self.done |= self.remaining <= 0
        if last_action is not None:
            self.last_action[:] = np.asarray(last_action, dtype=np.int64)
        if newly.any() or last_action is not None:
            self._observe()

    def action_mask(self) -> np.ndarray:
        """(E, n, 9) bool: moves that are not certain collisions; stay is always allowed.

        Masks blocked targets, corner cutting and cells held by other agents; it cannot mask
        two agents choosing one free cell, which the step resolves as a collision.
        """
        playing = self.active & ~self.done[:, None]
        return action_mask(self.code, self.occ, self.flat, playing, self.wp)

    def state(self) -> np.ndarray:
        """Global state for a centralized critic, (E, 3*H*W + 1) float32.

        Concatenates the team's visit map (1 = needs nothing more), the blocked map, the
        count of active agents per cell, and the elapsed fraction of max_steps.
        """
        e, hw = self.num_envs, self.h * self.w
        code = self._grid()
        out = np.empty((e, 3 * hw + 1), dtype=np.float32)
        out[:, :hw] = ((code & COVERAGE_BITS) != UNSEEN).reshape(e, -1)
        out[:, hw : 2 * hw] = (code >> 2).reshape(e, -1)
        out[:, 2 * hw : 3 * hw] = self.occ.reshape(e, self.hp, self.wp)[self._interior].reshape(
            e, -1
        )
        out[:, -1] = self.t / self.config.max_steps
        return out

    @property
    def state_dim(self) -> int:
        """Length of `state()`'s vectors."""
        return 3 * self.h * self.w + 1

    def seen_map(self) -> np.ndarray:
        """(E, H, W) bool: cells the team has seen (true coverage, no delay)."""
        return (self._grid() & COVERAGE_BITS) == SEEN

    def needed_map(self) -> np.ndarray:
        """(E, H, W) bool: cells that must be seen."""
        return (self._grid() & COVERAGE_BITS) != FREE_OF_NEED

    def blocked_map(self) -> np.ndarray:
        """(E, H, W) bool: cells that cannot be entered (obstacles and cells outside the area)."""
        return (self._grid() & BLOCKED).astype(bool)

    def knowledge_map(self, shared: bool = False) -> np.ndarray:
        """(E, n, H, W) bool: what each agent knows needs nothing more (its visit history).

        Without communication delay every agent knows the team's coverage; with delay d it
        knows its own sensing plus the team's coverage of d steps ago. shared: without
        delay, the one map every agent shares, (E, 1, H, W), instead of n copies of it.
        """
        e, n = self.num_envs, self.n
        if self.config.comm_delay > 0:
            know = self.know.reshape(e * n, self.hp, self.wp)[self._interior]
            return know.reshape(e, n, self.h, self.w).copy()
        done = (self._grid() & COVERAGE_BITS) != UNSEEN
        if shared:
            return done[:, None]
        return np.broadcast_to(done[:, None], (e, n, self.h, self.w)).copy()

    def coverage(self) -> np.ndarray:
        """(E,) fraction of needed cells seen so far."""
        return 1.0 - self.remaining / np.maximum(self.needed_total, 1)

    # -- internals ---------------------------------------------------------------------------
    def _grid(self) -> np.ndarray:
        """The interior (E, H, W) of the code map (a view)."""
        return self.code.reshape(self.num_envs, self.hp, self.wp)[self._interior]

    def _occupy(self, which: np.ndarray, value: bool) -> None:
        """Mark the cells of the agents `which` (E, n) occupied or free."""
        set_cells(self.occ, self.flat, which, value)

    def _schedule_drops(self) -> None:
        cfg = self.config
        self.drop_step[:] = 0
        if cfg.drop_agents == 0:
            return
        # Which agents drop and when are both drawn from the counter-based stream of step 0.
        u_who = rng.uniform(self.seeds, 0, self.n, rng.STREAM_DROPOUT)
        u_when = rng.uniform(self.seeds, 0, self.n, rng.STREAM_DROP_TIME)
        order = np.argsort(u_who, axis=1, kind="stable")
        chosen = order[:, : cfg.drop_agents]
        when = 1 + np.floor(u_when * cfg.effective_drop_window).astype(np.int64)
        np.put_along_axis(self.drop_step, chosen, np.take_along_axis(when, chosen, axis=1), axis=1)

    def _dropout(self, live_env: np.ndarray) -> None:
        cfg = self.config
        drop = np.zeros((self.num_envs, self.n), dtype=bool)
        if cfg.drop_agents:
            drop |= self.drop_step == self.t
        if cfg.dropout_prob > 0:
            u = rng.uniform(self.seeds, self.t, self.n, rng.STREAM_DROPOUT)
            cand = self.active & (u < cfg.dropout_prob)
            allowed = self.active.sum(axis=1) - cfg.min_agents
            rank = np.argsort(np.argsort(np.where(cand, u, 2.0), axis=1, kind="stable"), axis=1)
            drop |= cand & (rank < allowed[:, None])
        drop &= self.active & live_env[:, None]
        if drop.any():
            self.active &= ~drop
            self.dropped |= drop
            self._occupy(drop, False)

    def _collisions(self, a: np.ndarray) -> np.ndarray:
        """(E, n) bool: which of the chosen moves a collide (see the module docstring)."""
        return collisions(self.code, self.occ, self.flat, self.pos, a, self.wp)

    def _sense(self, sensing: np.ndarray, reward: bool = False) -> None:
        """Mark the footprints of sensing agents (E, n) seen; individual rewards and metrics."""
        cfg = self.config
        code = self.code.reshape(-1)
        team_new = np.zeros(self.num_envs, dtype=np.int64)
        for g in self.groups:
            kernels.sense(
                code,
                self.cells,
                self.wp,
                self.pad,
                self.pos,
                g.agents,
                g.k,
                sensing,
                self._n_new,
                self._n_again,
                team_new,
            )
        for g in self.groups:
            kernels.finish_sensing(
                code, self.cells, self.wp, self.pad, self.pos, g.agents, g.k, sensing
            )
            if cfg.comm_delay > 0:
                kernels.stamp_own(
                    self.own.reshape(-1),
                    self.cells,
                    self.wp,
                    self.pad,
                    self.pos,
                    g.agents,
                    g.k,
                    sensing,
                )
        self.redundant += self._n_again
        if reward:
            w = cfg.rewards
            self.rewards += np.where(self._n_new > 0, w.discovery, -w.revisit) * sensing
            if w.individual_progress:
                share = self._n_new / np.maximum(self.needed_total, 1)[:, None]
                self.rewards += (w.individual_progress * share * sensing).astype(np.float32)
        self.remaining -= team_new

    def _record(self) -> None:
        t = self.t
        self.trail[:, t] = self.pos
        self.trail_active[:, t] = self.active
        self.coverage_curve[:, t] = self.coverage()

    def _observe(self, envs: np.ndarray | None = None) -> None:
        """Refresh `obs` of the environments `envs` (indices; None: all of them)."""
        e, n = self.num_envs, self.n
        envs = np.arange(e) if envs is None else envs
        cfg = self.config
        delay = cfg.comm_delay
        if delay > 0:
            self.history[self.t % (delay + 1)] = self.code & COVERAGE_BITS
            if self.t >= delay:
                past = self.history[(self.t - delay) % (delay + 1)]
            else:
                past = self.history_start
            know = self.know.reshape(e, n, self.cells)
            np.not_equal(past[:, None, :], UNSEEN, out=know)
            know |= self.own.reshape(e, n, self.cells)
            done = self.know.reshape(-1).view(np.uint8)
            maps = (envs[:, None] * n + np.arange(n)).reshape(-1)
        else:
            done = self.code.reshape(-1)
            maps = envs
        kernels.summed_area(
            done,
            maps,
            self.cells,
            self.wp,
            self.pad,
            self.h,
            self.w,
            self._sat,
            kernels.DONE_OF_CODE,
        )
        for g in self.groups:
            kernels.observe(
                self.code.reshape(-1),
                done,
                delay > 0,
                self.cells,
                self.wp,
                self.pad,
                self.h,
                self.w,
                self.pos,
                envs,
                g.agents,
                g.k,
                cfg.near_field,
                self._sat,
                self._bins,
                self._bin_area,
                self._inv_area,
                self.last_action,
                self.obs[g.k],
                kernels.TERRAIN_OF_CODE,
                kernels.DONE_OF_CODE,
            )
