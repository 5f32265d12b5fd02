"""Agent observations as batched gathers into padded flat maps.

An observation of an agent with sensor k is the concatenation, all in [0, 1], float32:

  terrain  k x k   1 where the cell cannot be entered (obstacle, outside the area, off-map)
  near     j x j   1 where the cell needs nothing more (seen by the team as this agent
                   knows it, or needing no coverage), centred on the agent
  far      m x m   fraction of such cells in each bin of a 2H x 2W window centred on the
                   agent (off-map counts as needing nothing); bins as PyTorch's adaptive
                   average pooling: bin i spans [floor(i L / m), ceil((i+1) L / m))
  action   9       one-hot of the agent's last action

so its length, k^2 + j^2 + m^2 + 9, depends only on k, never on the grid or the team.
Windows are gathers with precomputed offsets into maps padded wide enough that no index
needs clipping; the far field reads a summed-area table at clipped bin corners.
"""

from __future__ import annotations

import numpy as np

from uavcover.env.actions import NUM_ACTIONS


def obs_dim(k: int, near_field: int = 11, far_field: int = 8) -> int:
    """Length of the observation vector of an agent with a k x k sensor."""
    return k * k + near_field * near_field + far_field * far_field + NUM_ACTIONS


def window_offsets(side: int, row_stride: int) -> np.ndarray:
    """Flat offsets (side * side,) of a side x side window centred on a cell of a padded map."""
    r = side // 2
    d = np.arange(-r, r + 1)
    return (d[:, None] * row_stride + d[None, :]).ravel().astype(np.int64)


class FarField:
    """Pooled far-field visit history from a summed-area table, for maps of shape (B, H, W).

    The table is two small matrix products with triangular ones-matrices (exact in float32
    below 2^24 cells), several times faster than numpy's cumsum on short rows.
    """

    def __init__(self, height: int, width: int, m: int, batch: int) -> None:
        self.h, self.w, self.m = height, width, m
        dtype = np.float32 if height * width < 2**24 else np.float64
        # Bins of PyTorch's adaptive pooling over the window rows r-H .. r+H-1: bin a spans
        # [floor(a L / m), ceil((a+1) L / m)) with L = 2H, so no bin is empty even when m > L.
        rows_lo, rows_hi = _adaptive_bins(2 * height, m)
        cols_lo, cols_hi = _adaptive_bins(2 * width, m)
        self.row_edges, self._ri_lo, self._ri_hi = _corner_index(rows_lo - height, rows_hi - height)
        self.col_edges, self._ci_lo, self._ci_hi = _corner_index(cols_lo - width, cols_hi - width)
        self._contiguous = bool(
            np.all(rows_lo[1:] == rows_hi[:-1]) and np.all(cols_lo[1:] == cols_hi[:-1])
        )
        area = (rows_hi - rows_lo)[:, None] * (cols_hi - cols_lo)[None, :]
        self.area = area.astype(np.float32)
        self.inv_area = (1.0 / area).astype(np.float32).reshape(-1)  # (m*m,)
        # Per agent row r (and column c): clipped corner rows and in-map cells per bin.
        ry = np.clip(np.arange(height)[:, None] + self.row_edges[None, :], 0, height)
        cx = np.clip(np.arange(width)[:, None] + self.col_edges[None, :], 0, width)
        self.cx = cx.astype(np.int64)
        self.row_off = (ry * (width + 1)).astype(np.int64)
        self.row_in = (ry[:, self._ri_hi] - ry[:, self._ri_lo]).astype(np.float32)  # (H, m)
        self.col_in = (cx[:, self._ci_hi] - cx[:, self._ci_lo]).astype(np.float32)  # (W, m)
        self.sat = np.zeros((batch, height + 1, width + 1), dtype=dtype)
        self._upper = np.triu(np.ones((width, width), dtype=dtype))
        self._lower = np.tril(np.ones((height, height), dtype=dtype))
        self._base = (np.arange(batch) * (height + 1) * (width + 1)).astype(np.int64)

    def update(self, done: np.ndarray) -> None:
        """Rebuild the table from done maps (B, H, W) (nonzero = done)."""
        b, h, w = done.shape
        x = done.astype(self.sat.dtype).reshape(b * h, w) @ self._upper
        np.matmul(self._lower, x.reshape(b, h, w), out=self.sat[:, 1:, 1:])

    def pooled(
        self, which: np.ndarray, rows: np.ndarray, cols: np.ndarray, out: np.ndarray
    ) -> None:
        """Write the (N, m*m) pooled fractions into out for agents at (rows, cols) (N,).

        which: (N,) index of the map (0..B-1) each agent reads.
        """
        m = self.m
        flat = self._base[which][:, None] + self.cx[cols]  # (N, m+1) column corners
        flat = flat[:, None, :] + self.row_off[rows][:, :, None]  # (N, m+1, m+1)
        s = self.sat.reshape(-1)[flat]  # (N, corners, corners)
        if self._contiguous:  # bins tile the window: neighbouring corners differ
            inside = np.diff(np.diff(s, axis=1), axis=2)  # (N, m, m) done cells inside the map
        else:
            hi_r, lo_r = s[:, self._ri_hi], s[:, self._ri_lo]
            inside = (hi_r[:, :, self._ci_hi] - lo_r[:, :, self._ci_hi]) - (
                hi_r[:, :, self._ci_lo] - lo_r[:, :, self._ci_lo]
            )
        in_map = self.row_in[rows][:, :, None] * self.col_in[cols][:, None, :]
        # Off-map cells count as done: (inside + area - in_map) / area.
        inside -= in_map
        inside += self.area
        np.multiply(inside.reshape(len(rows), m * m), self.inv_area, out=out)


def _adaptive_bins(length: int, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Start and end (exclusive) of m adaptive-pooling bins over `length` cells."""
    a = np.arange(m)
    return (a * length) // m, -((-(a + 1) * length) // m)


def _corner_index(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distinct corner offsets and, per bin, the index of its low and high corner."""
    edges, inverse = np.unique(np.concatenate([lo, hi]), return_inverse=True)
    return edges, inverse[: len(lo)], inverse[len(lo) :]
