"""Grid helpers shared by the planners: batched BFS, sensor-window sums, path extraction.

Moves follow the environment's rule (`uavcover.env.core`): 8-connected unit moves, and a
diagonal move needs both orthogonal neighbours it passes free (no corner cutting). So a BFS
here gives exactly the number of steps an agent needs. All maps are (B, H, W) batches of
bool grids. BFS is a compiled queue BFS (numba, O(cells) per item); the pure-numpy one
(one dilation per distance level over the whole batch) is the fallback and the reference
the tests compare it with.
"""

from __future__ import annotations

import numpy as np

from uavcover.env.isolation import box_sum as box_sum  # the planners use it from here
from uavcover.env.kernels import BFS_UNREACHED, bfs_plane, risk_plane

#: Distance of a cell BFS did not reach.
UNREACHED = np.int32(BFS_UNREACHED)

_ORTHO = [(-1, 0), (1, 0), (0, -1), (0, 1)]
_DIAG = [(-1, -1), (-1, 1), (1, -1), (1, 1)]


def bfs_distance(
    free: np.ndarray,
    sources: np.ndarray,
    stop_at: np.ndarray | None = None,
    until: np.ndarray | None = None,
) -> np.ndarray:
    """Steps from the nearest source to every cell, (B, H, W) int32 (UNREACHED if none).

    free:    (B, H, W) bool, cells an agent may stand on (sources outside it still start).
    sources: (B, H, W) bool, distance-0 cells.
    stop_at, until: hints that the caller needs only part of the field (see `_bfs_numpy`);
             the compiled BFS is cheap enough to ignore them and always fill the whole field.
    """
    free = np.ascontiguousarray(free, dtype=bool)
    sources = np.ascontiguousarray(sources, dtype=bool)
    if _bfs_kernel is None:
        return _bfs_numpy(free, sources, stop_at, until)
    dist = np.empty(free.shape, dtype=np.int32)
    _bfs_kernel(free, sources, dist)
    return dist


def _bfs_numpy(
    free: np.ndarray,
    sources: np.ndarray,
    stop_at: np.ndarray | None = None,
    until: np.ndarray | None = None,
) -> np.ndarray:
    """The array BFS: one dilation per distance level over the whole batch, no cell loop.

    free:    (B, H, W) bool, cells an agent may stand on (sources outside it still start).
    sources: (B, H, W) bool, distance-0 cells.
    stop_at: optional (B, 2) int (row, col): stop one level after every one of these cells
             is reached, so that its 8 neighbours hold their true distance (or UNREACHED
             when farther); for steering, which needs only the neighbourhood of the agent.
    until:   optional (B, H, W) bool: stop at the first level at which every batch item has
             reached one of its `until` cells (or can reach nothing more); for "nearest of".
    """
    free = np.asarray(free, dtype=bool)
    b, h, w = free.shape
    fp = np.zeros((b, h + 2, w + 2), dtype=bool)
    fp[:, 1:-1, 1:-1] = free
    # diagonal move (dr, dc) into (r, c) needs (r - dr, c) and (r, c - dc) free
    diag_ok = [
        free & fp[:, 1 - dr : h + 1 - dr, 1:-1] & fp[:, 1:-1, 1 - dc : w + 1 - dc]
        for dr, dc in _DIAG
    ]
    reached = np.zeros((b, h + 2, w + 2), dtype=bool)
    reached[:, 1:-1, 1:-1] = sources
    dist = np.where(sources, 0, UNREACHED).astype(np.int32)
    stop_rows = stop_cols = None
    if stop_at is not None:
        stop_rows, stop_cols = np.asarray(stop_at)[:, 0], np.asarray(stop_at)[:, 1]
    level, extra = 0, -1
    while True:
        level += 1

        def shifted(dr: int, dc: int) -> np.ndarray:
            return reached[:, 1 - dr : h + 1 - dr, 1 - dc : w + 1 - dc]

        new = shifted(*_ORTHO[0]) | shifted(*_ORTHO[1]) | shifted(*_ORTHO[2]) | shifted(*_ORTHO[3])
        new &= free
        for (dr, dc), ok in zip(_DIAG, diag_ok, strict=True):
            new |= shifted(dr, dc) & ok
        inner = reached[:, 1:-1, 1:-1]
        new &= ~inner
        if not new.any():
            break
        dist[new] = level
        inner |= new
        if until is not None and (inner & until).any(axis=(1, 2)).all():
            break
        if stop_rows is not None:
            if extra < 0 and inner[np.arange(b), stop_rows, stop_cols].all():
                extra = level + 1
            if level == extra:
                break
    return dist


def window(shape: tuple[int, int], row: int, col: int, k: int) -> tuple[slice, slice]:
    """Slices of the k x k window centred on (row, col), clipped to a grid of `shape`."""
    r = k // 2
    return (
        slice(max(row - r, 0), min(row + r + 1, shape[0])),
        slice(max(col - r, 0), min(col + r + 1, shape[1])),
    )


def neighbour_cells(row: int, col: int, free: np.ndarray) -> list[tuple[int, int]]:
    """The cells one legal move away from (row, col) on the (H, W) map `free` (no stay)."""
    h, w = free.shape
    out = []
    for dr, dc in _ORTHO + _DIAG:
        r, c = row + dr, col + dc
        if not (0 <= r < h and 0 <= c < w) or not free[r, c]:
            continue
        if dr and dc and not (free[row + dr, col] and free[row, col + dc]):
            continue
        out.append((r, c))
    return out


def path_to(dist: np.ndarray, free: np.ndarray, goal: tuple[int, int]) -> list[tuple[int, int]]:
    """Cells from just after the source to `goal`, following a BFS field `dist` (H, W) down.

    dist must come from `bfs_distance` with a single source; goal must be reached.
    Prefers orthogonal steps on ties, so paths stay on lanes where they can.
    """
    path = [goal]
    r, c = goal
    while dist[r, c] > 1:
        d = dist[r, c]
        r, c = next(q for q in neighbour_cells(r, c, free) if dist[q] == d - 1)
        path.append((r, c))
    return path[::-1]


def _bfs_compiled(free, sources, dist):  # pragma: no cover - compiled by numba
    """The env's one-grid BFS (`env.kernels.bfs_plane`) over every item of the batch."""
    b_n, h, w = free.shape
    queue = np.empty(h * w, dtype=np.int64)
    for b in range(b_n):
        bfs_plane(free[b], sources[b], dist[b], queue)


try:
    from numba import njit
except ImportError:  # pragma: no cover - numba is a dependency; the numpy BFS still works
    _bfs_kernel = None
else:
    _bfs_kernel = njit(cache=True, nogil=True)(_bfs_compiled)


def risk_distance(free: np.ndarray, sources: np.ndarray, wind: float, weight: float) -> np.ndarray:
    """Cost-to-go to the nearest source under wind, (B, H, W) float64 (inf if none).

    A move from u in direction a costs 1 + weight * P(a gust turns it into an illegal
    move), the gust taking either neighbouring direction with probability wind / 2
    (`uavcover.env.actions.WIND_NEIGHBOURS`); illegal is off the map, into a cell that is
    not free, or cutting a corner. With wind 0 this is `bfs_distance`. Each item runs the
    env's one wind-priced search, `env.kernels.risk_plane`.
    """
    from uavcover.env.actions import DELTAS, WIND_NEIGHBOURS

    free = np.ascontiguousarray(free, dtype=bool)
    sources = np.ascontiguousarray(sources, dtype=bool)
    dist = np.full(free.shape, np.inf)
    _risk_batch(free, sources, dist, DELTAS, WIND_NEIGHBOURS, 0.5 * wind, weight)
    return dist


def _risk_compiled(free, sources, dist, deltas, gusts, p_half, weight):  # pragma: no cover
    b_n, h, w = free.shape
    queue = np.empty(h * w + 1, dtype=np.int64)
    inq = np.zeros(h * w, dtype=np.bool_)
    for b in range(b_n):
        risk_plane(free[b], sources[b], dist[b], queue, inq, deltas, gusts, p_half, weight)


if _bfs_kernel is not None:
    _risk_batch = njit(cache=True, nogil=True)(_risk_compiled)
else:  # pragma: no cover
    _risk_batch = _risk_compiled
