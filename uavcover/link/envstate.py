"""A coverage environment set to what the flight has actually done, for the planners.

Both the reactive decision step and the re-plan after a loss need the planners' view of
the flight: the vehicles still flying, on the cells their reported positions map to, and
the cells the team has actually covered (from telemetry) marked seen. The env is built
for the mission's site (its area and no-fly cells) with one agent per remaining vehicle,
reset on those start cells, and then the covered cells are marked seen; observations
are recomputed so that any planner -- classical or learned -- acts on this state.

The marking writes the env's cell codes (`code`, `remaining`) and re-runs its
observation step: the env has no public "set coverage" call yet.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from uavcover.env import CoverageEnv, MapSpec, TaskConfig
from uavcover.mission.site import Site


def free_cells(site: Site) -> np.ndarray:
    """(H, W) bool cells a vehicle may be on."""
    return site.area & ~site.obstacles


def start_cells(site: Site, wanted: list[tuple[int, int]]) -> np.ndarray:
    """(n, 2) distinct free cells, each the nearest free one not yet taken to `wanted[i]`."""
    free = np.argwhere(free_cells(site))
    taken = np.zeros(len(free), dtype=bool)
    out = []
    for r, c in wanted:
        d = (
            np.abs(free[:, 0] - r)
            + np.abs(free[:, 1] - c)
            + 0.001 * np.hypot(free[:, 0] - r, free[:, 1] - c)
        )
        d[taken] = np.inf
        i = int(np.argmin(d))
        taken[i] = True
        out.append(free[i])
    return np.asarray(out, dtype=np.int64)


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
