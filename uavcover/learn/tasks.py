"""Randomized training tasks for a generalist policy (`EmacConfig.task_mix = "general"`).

Each training batch draws one task: a grid of 12 to 64 cells a side (squares and
rectangles), an area that is the whole rectangle, an L, a U (a wall with a gap at one
end), or a rectangle with holes; a team of 1 to 8 with sensors k in 3..11 mixed within
the team; obstacle density 0 to 0.25; and, on a share of the batches, wind, a
communication delay or dropout. The batch size shrinks with the task so that every batch
holds about the same number of agent-steps. Everything is drawn from one
`numpy.random.Generator`, so a run's sequence of tasks follows from its seed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uavcover.env.config import RewardWeights, TaskConfig
from uavcover.env.instances import MapSpec
from uavcover.planners.families import timeout_for

#: Sensor sides a generalist is trained with (and has an embedding for).
GENERAL_SENSORS: tuple[int, ...] = (3, 5, 7, 9, 11)


@dataclass(frozen=True)
class DrawnTask:
    """One batch's task: its config, its area (shared by the batch) and batch size."""

    task: TaskConfig
    spec: MapSpec
    envs: int


def area_mask(kind: str, height: int, width: int, rng: np.random.Generator) -> np.ndarray | None:
    """(H, W) bool area of a given shape: "full" (None), "L", "U" or "holes"."""
    if kind == "full":
        return None
    area = np.ones((height, width), dtype=bool)
    if kind == "L":
        r = int(rng.integers(height // 3, 2 * height // 3 + 1))
        c = int(rng.integers(width // 3, 2 * width // 3 + 1))
        area[:r, c:] = False
    elif kind == "U":  # a wall across the area from one side, a gap at the other end
        thick = max(1, height // 10)
        r = int(rng.integers(height // 3, 2 * height // 3 + 1))
        gap = max(3, width // 5)
        if rng.random() < 0.5:
            area[r : r + thick, gap:] = False
        else:
            area[r : r + thick, : width - gap] = False
    elif kind == "holes":
        for _ in range(int(rng.integers(1, 4))):
            hh = int(rng.integers(2, max(3, height // 4)))
            ww = int(rng.integers(2, max(3, width // 4)))
            r = int(rng.integers(1, max(2, height - hh - 1)))
            c = int(rng.integers(1, max(2, width - ww - 1)))
            area[r : r + hh, c : c + ww] = False
    return area


def draw_task(
    rng: np.random.Generator,
    rewards: RewardWeights,
    agent_steps: int = 80_000,
    collision: str = "stop",
) -> DrawnTask:
    """One randomized training task (see the module docstring) under the given rewards;
    the batch holds about `agent_steps` agent-steps at the timeout."""
    side = int(rng.integers(12, 65))
    if rng.random() < 0.5:
        height = width = side
    else:
        height, width = side, int(np.clip(side * rng.uniform(0.5, 1.5), 12, 64))
    agents = int(rng.integers(1, 9))
    if rng.random() < 0.5:
        sensors = (int(rng.choice(GENERAL_SENSORS)),) * agents
    else:
        sensors = tuple(int(k) for k in rng.choice(GENERAL_SENSORS, size=agents))
    factor = rng.random()
    wind = float(rng.uniform(0.05, 0.25)) if factor < 0.2 else 0.0
    delay = int(rng.integers(1, 4)) if 0.2 <= factor < 0.35 else 0
    dropout = 0.01 if 0.35 <= factor < 0.45 and agents > 1 else 0.0
    kind = str(rng.choice(["full", "full", "L", "U", "holes"]))
    max_steps = timeout_for(height, width, sensors)
    task = TaskConfig(
        size=(height, width),
        agents=agents,
        sensors=sensors,
        obstacle_density=float(rng.uniform(0.0, 0.25)),
        max_steps=max_steps,
        comm_delay=delay,
        wind=wind,
        dropout_prob=dropout,
        collision=collision,  # type: ignore[arg-type]
        rewards=rewards,
    )
    # the episodes of a batch end when most are covered, far before the timeout
    envs = int(np.clip(agent_steps // (agents * max_steps // 3), 4, 256))
    return DrawnTask(task, MapSpec(area=area_mask(kind, height, width, rng)), envs)
