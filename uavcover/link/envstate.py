"""A coverage environment set to what the flight has actually done, for the planners.

Both the reactive decision step and the re-plan after a loss need the planners' view of
the flight: the vehicles still flying, on the cells their reported positions map to, and
the cells the team has actually covered (from telemetry) marked seen. The env is built
for the mission's site (its area and no-fly cells) with one agent per remaining vehicle,
reset on those start cells, and then the covered cells are marked seen; observations
are recomputed so that any planner -- classical or learned -- acts on this state
(`CoverageEnv.mark_seen`).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from uavcover.env import CoverageEnv, MapSpec, TaskConfig
from uavcover.mission.site import Site, nearest_free_cells


def start_cells(site: Site, wanted: list[tuple[int, int]]) -> np.ndarray:
    """(n, 2) distinct free cells, each the nearest free one not yet taken to `wanted[i]`
    (`site.nearest_free_cells`, the rule launch cells follow)."""
    points = np.asarray(wanted, dtype=float).reshape(-1, 2) + 0.5  # the cells' centres
    return nearest_free_cells(site.free, points)


def flight_env(
    base: TaskConfig,
    site: Site,
    sensors: list[int],
    cells: list[tuple[int, int]],
    covered: np.ndarray,
    max_steps: int,
    last_actions: list[int] | None = None,
) -> CoverageEnv:
    """An env (E = 1) with agents on `cells` (made distinct and free) and `covered` seen.

    last_actions: (n,) the move each agent is making (0..8; it is part of the learned
    policies' observation), default no-move.
    """
    config = replace(
        base, agents=len(sensors), sensors=tuple(sensors), max_steps=max_steps, dropout_prob=0.0
    )
    starts = start_cells(site, cells)
    env = CoverageEnv(config, num_envs=1, map_spec=MapSpec(site.area, site.obstacles, starts))
    env.reset(0)
    env.mark_seen(covered[None], None if last_actions is None else np.asarray(last_actions)[None])
    return env
