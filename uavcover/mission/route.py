"""A way home around the no-fly zones: the shortest cell path over free cells.

Used when the straight return from a vehicle's last waypoint to its launch point would
cross a no-fly zone: the mission then flies back over free cells to its launch cell
(8-connected moves, never cutting a blocked corner, as in the env) before
NAV_RETURN_TO_LAUNCH.
"""

from __future__ import annotations

import numpy as np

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
