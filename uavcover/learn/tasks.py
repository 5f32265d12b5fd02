"""Randomized training tasks for a generalist policy (`EmacConfig.task_mix = "general"`).

Each training batch draws one task: a grid of 12 to 64 cells a side (squares and
rectangles), an area that is the whole rectangle, an L, a U (a wall with a gap at one
end), a rectangle with holes, or a tilted quadrilateral (as a surveyed polygon lies on
its grid); a team of 1 to 8 with sensors k in 3..11 mixed within the team, starting on
random free cells or, as a mission's team does, side by side at the area's edge;
obstacle density 0 to 0.25; and, on a share of the batches, wind, a communication delay
or dropout. The batch size shrinks with the task so that every batch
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
    """(H, W) bool area of a given shape: "full" (None), "L", "U", "holes" or "polygon"."""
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
    elif kind == "polygon":
        area = _tilted_quad(height, width, rng)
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
    kind = str(rng.choice(["full", "full", "L", "U", "holes", "polygon", "polygon"]))
    area = area_mask(kind, height, width, rng)
    starts = edge_starts(area, height, width, agents, rng) if rng.random() < 0.5 else None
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
    return DrawnTask(task, MapSpec(area=area, starts=starts), envs)


def _tilted_quad(height: int, width: int, rng: np.random.Generator) -> np.ndarray:
    """(H, W) bool: the cells whose centre lies in a random convex quadrilateral, a
    rectangle of 60 to 96 % of the grid's sides turned by any angle, its corners jittered."""
    theta = rng.uniform(0.0, np.pi)
    half = np.array([rng.uniform(0.3, 0.48) * height, rng.uniform(0.3, 0.48) * width])
    corners = np.array([(-1, -1), (-1, 1), (1, 1), (1, -1)], float) * half
    corners *= rng.uniform(0.8, 1.05, size=(4, 1))
    rot = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    corners = corners @ rot.T + np.array([height / 2, width / 2])
    rows, cols = np.mgrid[0:height, 0:width] + 0.5
    inside = np.ones((height, width), dtype=bool)
    # convex: a cell is inside when it lies on the inner side of every edge
    u, v = corners[1] - corners[0], corners[2] - corners[1]
    sign = np.sign(u[0] * v[1] - u[1] * v[0])  # the quadrilateral's orientation
    for a, b in zip(corners, np.roll(corners, -1, axis=0), strict=True):
        cross = (b[0] - a[0]) * (cols - a[1]) - (b[1] - a[1]) * (rows - a[0])
        inside &= sign * cross >= 0
    if inside.sum() < 16:  # a degenerate draw: keep the whole rectangle
        inside[:] = True
    return inside


def edge_starts(
    area: np.ndarray | None, height: int, width: int, agents: int, rng: np.random.Generator
) -> np.ndarray:
    """(agents, 2) int start cells side by side at the area's edge, as a team launched
    from one home: the area cell nearest a random point of the grid's border, and the
    cells nearest to it."""
    cells = np.argwhere(np.ones((height, width), bool) if area is None else area)
    t = rng.uniform()
    point = [(0.0, t * width), (height, t * width), (t * height, 0.0), (t * height, width)][
        int(rng.integers(4))
    ]
    first = cells[np.argmin(np.hypot(cells[:, 0] - point[0], cells[:, 1] - point[1]))]
    off = cells - first
    near = np.abs(off).max(axis=1) + 0.01 * np.hypot(off[:, 0], off[:, 1])
    return cells[np.argsort(near, kind="stable")[:agents]].astype(np.int64)
