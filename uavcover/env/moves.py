"""Which moves of a step collide, for a whole batch at once (the rules: core.py's docstring).

Collisions with the map are gathers from the code map; collisions between agents are
duplicate keys among the movers (one target cell, or one move midpoint: swaps and
diagonals crossing at a corner), found by one sort instead of comparing every pair.
"""

from __future__ import annotations

import numpy as np

from uavcover.env.actions import DELTAS, IS_DIAGONAL
from uavcover.env.codes import BLOCKED


def collisions(
    code: np.ndarray,
    occ: np.ndarray,
    flat: np.ndarray,
    pos: np.ndarray,
    actions: np.ndarray,
    wp: int,
    pad: int,
) -> np.ndarray:
    """(E, n) bool: which of the moves collide.

    code, occ: (E, cells) padded flat code map and occupancy; flat: (E, n) padded flat
    cell of each agent; pos: (E, n, 2) its (row, col); actions: (E, n) in 0..8; wp: padded
    row length; pad: padding width.
    """
    moving = actions != 0
    if not moving.any():
        return np.zeros_like(moving)
    e, cells = code.shape
    base = (np.arange(e, dtype=np.int64) * cells)[:, None]
    code1 = code.reshape(-1)
    d = DELTAS[actions]  # (E, n, 2)
    here = base + flat
    tgt = here + d[..., 0] * wp + d[..., 1]
    hit = (code1[tgt] & BLOCKED).astype(bool) | occ.reshape(-1)[tgt]
    diag = IS_DIAGONAL[actions]
    if diag.any():  # no corner cutting: both orthogonal neighbours must be enterable
        side = code1[here + d[..., 0] * wp] | code1[here + d[..., 1]]
        hit |= diag & (side & BLOCKED).astype(bool)
    if actions.shape[1] > 1:
        # Doubled coordinates make every move's midpoint a grid point of its own.
        mid = (2 * (pos[..., 0] + pad) + d[..., 0]) * (2 * wp) + 2 * (pos[..., 1] + pad) + d[..., 1]
        mid_keys = 4 * base + mid + e * cells  # numbered after every target key
        dup = duplicated(np.concatenate([tgt[moving], mid_keys[moving]]))
        m = int(moving.sum())
        clash = np.zeros_like(moving)
        clash[moving] = dup[:m] | dup[m:]
        hit |= clash
    return hit & moving


def duplicated(keys: np.ndarray) -> np.ndarray:
    """Bool mask (len(keys),): True where the key occurs more than once."""
    order = np.argsort(keys, kind="stable")
    sk = keys[order]
    eq = sk[1:] == sk[:-1]
    dup_sorted = np.zeros(len(keys), dtype=bool)
    dup_sorted[1:] |= eq
    dup_sorted[:-1] |= eq
    out = np.empty_like(dup_sorted)
    out[order] = dup_sorted
    return out
