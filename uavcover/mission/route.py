"""A way home around the no-fly zones: the shortest cell path over free cells.

Used when the straight return from a vehicle's last waypoint to its launch point would
cross a no-fly zone: the mission then flies back over free cells to its launch cell
(8-connected moves, never cutting a blocked corner, as in the env) before
NAV_RETURN_TO_LAUNCH.
"""

from __future__ import annotations

import numpy as np
import shapely

from uavcover.mission.site import Site
from uavcover.planners.grid import UNREACHED, bfs_distance, path_to


def free_path(free: np.ndarray, start: tuple[int, int], goal: tuple[int, int]) -> np.ndarray | None:
    """(T, 2) cells from start to goal over free (H, W) cells, fewest moves; None if cut off.

    The planners' BFS (`planners.grid`), so a way home obeys the same move rule as a plan.
    """
    if start == goal:
        return np.asarray([start], dtype=np.int64)
    sources = np.zeros(free.shape, dtype=bool)
    sources[start] = True
    dist = bfs_distance(free[None], sources[None])[0]
    if dist[goal] >= UNREACHED:
        return None
    return np.asarray([start, *path_to(dist, free, goal)], dtype=np.int64)


def route_home(
    path: np.ndarray,
    site: Site,
    launch_cell: tuple[int, int],
    launch: tuple[float, float],
) -> np.ndarray:
    """The (T, 2) cell path with a way home over free cells appended where needed.

    Where the straight return from the path's last cell to `launch` (lat, lon) would
    cross a zone of `site` (a no-fly zone, or a sensed obstacle's surface in a flight's
    known site) or a blocked cell, the path goes on over free cells to `launch_cell`
    (from where the return is the short hop the first plan ends with). Every plan and
    every re-plan ends this way, whatever its start: after a loss the path starts where
    a vehicle is, not at its launch cell. Unchanged if no free way exists (the safety
    check then refuses the plan and says why).
    """
    path = np.asarray(path, dtype=np.int64)
    if len(path) == 0:
        return path
    end = tuple(int(c) for c in path[-1])
    if end == tuple(launch_cell) or not _return_blocked(site, end, launch):
        return path
    way = free_path(site.free, end, tuple(int(c) for c in launch_cell))
    if way is None:
        return path
    return np.concatenate([path, way[1:]])


def _return_blocked(site: Site, end: tuple[int, int], launch: tuple[float, float]) -> bool:
    """Whether the straight leg from cell `end`'s centre to `launch` crosses a zone or a
    blocked cell of `site` (touching a zone's boundary does not count)."""
    a = site.grid.cell_centre_local(np.array(end))
    e, n = site.frame.to_local(*launch)
    leg = shapely.LineString([tuple(a), (float(e), float(n))])
    if any(z.intersects(leg) and not z.touches(leg) for z in site.no_fly_local):
        return True
    # blocked cells the leg passes through, sampled every tenth of a cell
    steps = max(2, int(leg.length / site.grid.cell_m * 10) + 1)
    t = np.linspace(0.0, 1.0, steps)
    row, col = site.grid.local_to_grid(a[0] + t * (float(e) - a[0]), a[1] + t * (float(n) - a[1]))
    r, c = np.floor(row).astype(np.int64), np.floor(col).astype(np.int64)
    ok = (r >= 0) & (r < site.grid.rows) & (c >= 0) & (c < site.grid.cols)
    blocked = site.obstacles & site.area
    return bool(blocked[r[ok], c[ok]].any())
