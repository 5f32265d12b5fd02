"""A way home around the no-fly zones: the shortest cell path over free cells.

Used when the straight return from a vehicle's last waypoint to its launch point would
cross a no-fly zone: the mission then flies back over free cells to its launch cell
(8-connected moves, never cutting a blocked corner, as in the env) before
NAV_RETURN_TO_LAUNCH.
"""

from __future__ import annotations

from collections import deque

import numpy as np

_MOVES = ((-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1))


def free_path(free: np.ndarray, start: tuple[int, int], goal: tuple[int, int]) -> np.ndarray | None:
    """(T, 2) cells from start to goal over free (H, W) cells, fewest moves; None if cut off."""
    h, w = free.shape
    prev = np.full((h, w, 2), -1, dtype=np.int64)
    seen = np.zeros((h, w), dtype=bool)
    seen[start] = True
    queue = deque([start])
    while queue:
        r, c = queue.popleft()
        if (r, c) == goal:
            break
        for dr, dc in _MOVES:
            nr, nc = r + dr, c + dc
            if not (0 <= nr < h and 0 <= nc < w) or seen[nr, nc] or not free[nr, nc]:
                continue
            if dr and dc and not (free[r + dr, c] and free[r, c + dc]):
                continue
            seen[nr, nc] = True
            prev[nr, nc] = (r, c)
            queue.append((nr, nc))
    if not seen[goal]:
        return None
    out = [goal]
    while out[-1] != start:
        out.append(tuple(int(v) for v in prev[out[-1]]))
    return np.asarray(out[::-1], dtype=np.int64)
