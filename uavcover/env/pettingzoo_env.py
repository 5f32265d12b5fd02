"""The coverage task as a PettingZoo `ParallelEnv` (one environment of the batched core).

Agents are named ``uav_0 .. uav_{n-1}``. Each observes a `Box(0, 1, (obs_dim(k),))`
vector (terrain k x k, near-field visit history j x j, far-field m x m, last action; see
`uavcover.env.observe`), whose length depends only on its sensor k. Actions are
`Discrete(9)`: stay, N, NE, E, SE, S, SW, W, NW. An agent leaves `agents` when it becomes
inactive (collision in "deactivate" mode, or dropout): it is reported `terminated` at that
step. When the area is covered every agent terminates; at the timeout every agent is
`truncated`. `infos[agent]["action_mask"]` holds the valid moves; `state()` is the global
state for a centralized critic.

    env = uavcover.env.parallel_env(size=16, agents=3, sensors=[7, 7, 9])
    obs, infos = env.reset(seed=0)
"""

from __future__ import annotations

import functools
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from uavcover.env.actions import NUM_ACTIONS
from uavcover.env.config import TaskConfig
from uavcover.env.core import CoverageEnv
from uavcover.env.instances import MapSpec


class CoverageParallelEnv(ParallelEnv):
    """PettingZoo shell over a `CoverageEnv` with one environment."""

    metadata: ClassVar[dict[str, Any]] = {
        "name": "uavcover_coverage_v0",
        "render_modes": ["rgb_array"],
        "is_parallelizable": True,
    }

    def __init__(
        self, config: TaskConfig, map_spec: MapSpec | None = None, render_mode: str | None = None
    ) -> None:
        self.config = config
        self.core = CoverageEnv(config, 1, map_spec)
        self.possible_agents = [f"uav_{i}" for i in range(config.agents)]
        self.agents: list[str] = []
        self.render_mode = render_mode
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        self._group_of = {}
        for g in self.core.groups:
            for slot, i in enumerate(g.agents):
                self._group_of[int(i)] = (g.k, slot)
        self._next_seed: int | None = None
        self.state_space = spaces.Box(0.0, 1.0, (self.core.state_dim,), dtype=np.float32)

    @functools.cache  # noqa: B019 - PettingZoo requires the same object per call
    def observation_space(self, agent: str) -> spaces.Box:
        k = self.config.sensors[self._index[agent]]  # type: ignore[index]
        dim = next(g.obs_dim for g in self.core.groups if g.k == k)
        return spaces.Box(0.0, 1.0, (dim,), dtype=np.float32)

    @functools.cache  # noqa: B019
    def action_space(self, agent: str) -> spaces.Discrete:
        return spaces.Discrete(NUM_ACTIONS)

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None):
        if seed is None:
            # Unseeded resets still differ from each other but stay reproducible per process.
            seed = int(np.random.default_rng(self._next_seed).integers(0, 2**31 - 1))
        self._next_seed = seed + 1
        result = self.core.reset(np.array([seed]))
        self.agents = list(self.possible_agents)
        return self._obs(result.obs), self._infos()

    def step(self, actions: dict[str, int]):
        a = np.zeros((1, self.config.agents), dtype=np.int64)
        for agent, act in actions.items():
            if agent in self._index and agent in self.agents:
                a[0, self._index[agent]] = int(act)
        result = self.core.step(a)
        live = self.agents
        covered = bool(self.core.remaining[0] == 0)
        done = bool(result.done[0])
        obs = self._obs(result.obs, live)
        rewards = {ag: float(result.rewards[0, self._index[ag]]) for ag in live}
        terminations = {ag: covered or not result.active[0, self._index[ag]] for ag in live}
        # The episode can only end with agents still active by covering or by the timeout.
        truncations = {ag: done and not terminations[ag] for ag in live}
        infos = self._infos(live)
        self.agents = [ag for ag in live if not (terminations[ag] or truncations[ag])]
        return obs, rewards, terminations, truncations, infos

    def state(self) -> np.ndarray:
        """Global state for a centralized critic, (3*H*W + 1,) float32."""
        return self.core.state()[0]

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        from uavcover.env.render import render_rgb

        return render_rgb(self.core, 0)

    def close(self) -> None:
        pass

    # -- helpers ---------------------------------------------------------------------------
    def _obs(
        self, obs: dict[int, np.ndarray], agents: list[str] | None = None
    ) -> dict[str, np.ndarray]:
        out = {}
        for ag in self.agents if agents is None else agents:
            k, slot = self._group_of[self._index[ag]]
            out[ag] = obs[k][0, slot].copy()
        return out

    def _infos(self, agents: list[str] | None = None) -> dict[str, dict[str, Any]]:
        mask = self.core.action_mask()[0]
        return {
            ag: {"action_mask": mask[self._index[ag]].astype(np.int8)}
            for ag in (self.agents if agents is None else agents)
        }


def parallel_env(
    size: int | tuple[int, int] = 16,
    agents: int = 3,
    sensors: list[int] | tuple[int, ...] | None = None,
    obstacle_density: float = 0.1,
    max_steps: int = 100,
    comm_delay: int = 0,
    wind: float = 0.0,
    dropout_prob: float = 0.0,
    drop_agents: int = 0,
    min_agents: int = 1,
    collision: str = "deactivate",
    map_spec: MapSpec | None = None,
    render_mode: str | None = None,
    **task: Any,
) -> CoverageParallelEnv:
    """A PettingZoo ParallelEnv of the coverage task; keyword names match `uavcover eval`.

    Further `TaskConfig` settings (near_field, far_field, rewards, drop_window, ...) pass
    through `task`.
    """
    config = TaskConfig(
        size=size,
        agents=agents,
        sensors=tuple(sensors) if sensors is not None else None,
        obstacle_density=obstacle_density,
        max_steps=max_steps,
        comm_delay=comm_delay,
        wind=wind,
        dropout_prob=dropout_prob,
        drop_agents=drop_agents,
        min_agents=min_agents,
        collision=collision,  # type: ignore[arg-type]
        **task,
    )
    return CoverageParallelEnv(config, map_spec, render_mode)
