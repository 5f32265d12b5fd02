"""The coverage task's settings, with the project's defaults in one place.

The paper ("Unknown Environment Coverage Task", "Environmental Factors") leaves several
numbers open; the project fixes them here (the README's "The coverage task" lists them),
and `TaskConfig` is that table in code.
Every evaluation report prints `TaskConfig.describe()`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from typing import Any, Literal

import numpy as np

from uavcover.errors import ConfigError

#: The paper's small sensor, 7 x 7 cells: every agent's default (its large one is 9 x 9).
SMALL_SENSOR = 7

CollisionMode = Literal["deactivate", "stop"]


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the five reward terms (paper, "Agent Information"). Each is per agent per step.

    terminal:  team reward given to every agent at the step the area becomes fully covered.
    progress:  team reward times the fraction of the still-unseen cells uncovered this step
               (newly covered / unseen before the step), the paper's wording; each cell
               pays once, and the last cells of an area pay as much as the first.
    discovery: individual reward when the agent's own sensor saw at least one unseen cell.
    revisit:   individual penalty (subtracted) when the agent saw no unseen cell this step.
    collision: individual penalty (subtracted) when the agent's move was a collision.
    individual_progress: not one of the paper's five terms (0 by default): individual reward
               times (cells this agent newly saw) / (cells that need coverage), a per-agent
               share of the progress signal for variants that want sharper credit.
    step_cost: not one of the paper's five terms (0 by default): team penalty (subtracted)
               every step the area is not yet covered, so that the return counts the steps
               to completion directly.
    """

    terminal: float = 1.0
    progress: float = 1.0
    discovery: float = 0.05
    revisit: float = 0.05
    collision: float = 0.5
    individual_progress: float = 0.0
    step_cost: float = 0.0


@dataclass(frozen=True)
class TaskConfig:
    """One coverage task. Defaults are the project's task table; units are cells and steps.

    size:             grid rows x columns (an int means square M x M).
    agents:           team size n.
    sensors:          odd sensor side k per agent (heterogeneous teams); None = all 7 x 7.
    obstacle_density: fraction of in-area cells that are random obstacles (ignored when a
                      map with obstacles is given).
    max_steps:        timeout; an unfinished episode counts as max_steps.
    near_field:       side j of the near-field visit-history window (odd).
    far_field:        side m of the pooled far-field visit history (over a 2H x 2W window).
    collision:        "deactivate" (the paper's task: a colliding agent becomes inactive) or
                      "stop" (training: the move becomes no-move plus the collision penalty).
    comm_delay:       steps d after which a teammate's position (and footprint) reaches me.
    wind:             probability p that a move is replaced by one of its two neighbouring
                      directions (each with p / 2).
    dropout_prob:     per-step probability that an active agent drops, while more than
                      min_agents are active.
    min_agents:       dropout never leaves fewer active agents than this.
    drop_agents:      drop exactly this many agents, at uniformly random steps in
                      1..drop_window (the paper's robustness table).
    drop_window:      last step at which a scheduled drop may happen; None = (H + W) // 4.
    rewards:          reward weights.
    """

    size: int | tuple[int, int] = 16
    agents: int = 3
    sensors: tuple[int, ...] | None = None
    obstacle_density: float = 0.10
    max_steps: int = 100
    near_field: int = 11
    far_field: int = 8
    collision: CollisionMode = "deactivate"
    comm_delay: int = 0
    wind: float = 0.0
    dropout_prob: float = 0.0
    min_agents: int = 1
    drop_agents: int = 0
    drop_window: int | None = None
    rewards: RewardWeights = field(default_factory=RewardWeights)

    def __post_init__(self) -> None:
        size = self.size
        if isinstance(size, (int, np.integer)):
            size = (int(size), int(size))
        else:
            size = tuple(int(s) for s in size)
        object.__setattr__(self, "size", size)
        sensors = self.sensors
        if sensors is None:
            sensors = (SMALL_SENSOR,) * int(self.agents)
        object.__setattr__(self, "sensors", tuple(int(k) for k in sensors))
        self._validate()

    # -- derived ---------------------------------------------------------------------------
    @property
    def height(self) -> int:
        """Grid rows H."""
        return self.size[0]  # type: ignore[index]

    @property
    def width(self) -> int:
        """Grid columns W."""
        return self.size[1]  # type: ignore[index]

    @property
    def sensor_types(self) -> tuple[int, ...]:
        """The distinct sensor sides in the team, ascending."""
        return tuple(sorted(set(self.sensors)))  # type: ignore[arg-type]

    @property
    def effective_drop_window(self) -> int:
        """Last step at which a scheduled drop (drop_agents) may happen."""
        if self.drop_window is not None:
            return self.drop_window
        return max(1, (self.height + self.width) // 4)

    def with_(self, **changes: Any) -> TaskConfig:
        """A copy with some settings changed (re-validated)."""
        return replace(self, **changes)

    def describe(self) -> dict[str, Any]:
        """All settings as a plain dict, for reports and JSON."""
        out = asdict(self)
        out["size"] = list(self.size)  # type: ignore[arg-type]
        out["sensors"] = list(self.sensors)  # type: ignore[arg-type]
        return out

    # -- validation ------------------------------------------------------------------------
    def _validate(self) -> None:
        h, w = self.size  # type: ignore[misc]
        if h < 2 or w < 2:
            raise ConfigError("size", f"grid {h} x {w} is too small", "use at least 2 x 2 cells")
        if h > 4096 or w > 4096:
            raise ConfigError(
                "size", f"grid {h} x {w} is too large", "use at most 4096 cells a side"
            )
        if self.agents < 1:
            raise ConfigError("agents", f"must be at least 1, got {self.agents}")
        if len(self.sensors) != self.agents:  # type: ignore[arg-type]
            raise ConfigError(
                "sensors",
                f"{len(self.sensors)} sensor sizes for {self.agents} agents",  # type: ignore[arg-type]
                "give one k per agent, e.g. --sensors 7,7,9",
            )
        k_max = 2 * max(h, w) - 1
        for i, k in enumerate(self.sensors):  # type: ignore[arg-type]
            if k < 1 or k % 2 == 0:
                raise ConfigError(f"sensors[{i}]", f"k = {k} must be a positive odd number")
            if k > k_max:
                raise ConfigError(
                    f"sensors[{i}]",
                    f"k = {k} is larger than allowed for a {h} x {w} grid",
                    f"use at most {k_max}",
                )
        if not 0.0 <= self.obstacle_density < 0.9:
            raise ConfigError(
                "obstacle_density", f"{self.obstacle_density} is outside [0, 0.9)", "use e.g. 0.1"
            )
        if self.max_steps < 1:
            raise ConfigError("max_steps", f"must be at least 1, got {self.max_steps}")
        if self.near_field < 1 or self.near_field % 2 == 0:
            raise ConfigError("near_field", f"j = {self.near_field} must be a positive odd number")
        if not 1 <= self.far_field <= 64:
            raise ConfigError("far_field", f"m = {self.far_field} must be between 1 and 64")
        if self.collision not in ("deactivate", "stop"):
            raise ConfigError("collision", f"{self.collision!r} is not 'deactivate' or 'stop'")
        if self.comm_delay < 0:
            raise ConfigError("comm_delay", f"must be >= 0, got {self.comm_delay}")
        for name in ("wind", "dropout_prob"):
            p = getattr(self, name)
            if not 0.0 <= p <= 1.0:
                raise ConfigError(name, f"probability {p} is outside [0, 1]")
        if not 1 <= self.min_agents <= self.agents:
            raise ConfigError("min_agents", f"must be between 1 and {self.agents}")
        if not 0 <= self.drop_agents < self.agents:
            raise ConfigError(
                "drop_agents", f"must be between 0 and {self.agents - 1} (one agent must remain)"
            )
        if self.drop_window is not None and self.drop_window < 1:
            raise ConfigError("drop_window", f"must be >= 1, got {self.drop_window}")
        if h * w - round(self.obstacle_density * h * w) < self.agents:
            raise ConfigError(
                "agents", f"{self.agents} agents do not fit on the free cells of a {h} x {w} grid"
            )
