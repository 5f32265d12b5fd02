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
The loops that read them are compiled (`kernels.py`): windows read maps padded wide enough
that no index needs clipping; the far field reads a summed-area table at clipped bin corners.
"""

from __future__ import annotations

import numpy as np

from uavcover.env.actions import NUM_ACTIONS


def obs_dim(k: int, near_field: int = 11, far_field: int = 8) -> int:
    """Length of the observation vector of an agent with a k x k sensor."""
    return k * k + near_field * near_field + far_field * far_field + NUM_ACTIONS


def far_field_bins(height: int, width: int, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Far-field bins over the 2H x 2W window whose corner is (r - H, c - W).

    Returns bins (4, m) int64 (row start, row end, column start, column end; ends
    exclusive), as PyTorch's adaptive average pooling splits a length L into m bins:
    [floor(i L / m), ceil((i+1) L / m)), never empty even when m > L; and area (m*m,)
    float32, each bin's cell count, row-major.
    """
    rows_lo, rows_hi = adaptive_bins(2 * height, m)
    cols_lo, cols_hi = adaptive_bins(2 * width, m)
    area = (rows_hi - rows_lo)[:, None] * (cols_hi - cols_lo)[None, :]
    bins = np.stack([rows_lo, rows_hi, cols_lo, cols_hi]).astype(np.int64)
    return bins, area.astype(np.float32).reshape(-1)


def adaptive_bins(length: int, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Start and end (exclusive) of m adaptive-pooling bins over `length` cells."""
    a = np.arange(m)
    return (a * length) // m, -((-(a + 1) * length) // m)
