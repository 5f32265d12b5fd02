"""Which unseen cells a greedy planner leaves behind: the isolated ones.

Greedy frontier assignment scores a target by the unseen cells its footprint gains per
step. A cell or two left in a corner or along an edge is worth little next to the open
area beside it, so the team sweeps past and flies back for it at the end (on the
example missions the learned policy's slow plans ended with one such cell left for a
dozen steps). A cell is *isolated* when few unseen cells lie around it (at most
`ISOLATION_MAX` in the `ISOLATION_WINDOW` x `ISOLATION_WINDOW` window centred on it);
counting such a cell `ISOLATION_BONUS` extra times in a footprint's gain makes the team
pick it up while it is near (where that pays: `bonus_applies`).

The three numbers were chosen on tuning seeds only (frontier with the bonus, 200
default-task and 24 x 24 trials from seed 7000, and 60 mission-like areas: tilted
quadrilaterals with the team launched at the edge): among bonus 3 to 8, windows 3 to 7
and thresholds 3 to 12, bonus 5, window 5, at most 6 did best on all three, taking
frontier from 13.58 to 12.88 steps, 51.38 to 41.56, and 32.03 to 27.65.
"""

from __future__ import annotations

import numpy as np

#: extra count of an isolated unseen cell in a footprint's gain
ISOLATION_BONUS = 5
#: side of the window around a cell whose unseen cells are counted (odd)
ISOLATION_WINDOW = 5
#: a cell with at most this many unseen cells in its window (itself included) is isolated
ISOLATION_MAX = 6
#: a team whose footprints together hold this share of the area's cells is crowded
CROWDED_SHARE = 0.75


def bonus_applies(sensor_k: np.ndarray, area_cells: np.ndarray, wind: float) -> np.ndarray:
    """(E,) bool: where counting isolated cells more pays. Not under wind: the isolated
    cells lie along edges and obstacles, where a gust turns a move into a collision (with
    the bonus the learned policy collided 0.30 times per trial at wind 0.2, 0.24 with a
    bonus of 2, without it 0.20; frontier 0.23). Not for a crowded team, whose
    footprints together hold `CROWDED_SHARE` of the area (8 agents with k = 7 on
    22 x 22: 10.19 steps with the bonus, 9.85 without, frontier 10.07): it sweeps past
    nothing, and the bonus only draws agents onto the same few cells. Both on the tuning
    seeds (200 trials from 7000).
    sensor_k: (n,) sensor sides; area_cells: (E,) cells of each environment's area."""
    swath = float(np.sum(np.asarray(sensor_k, dtype=np.float64) ** 2))
    return (swath < CROWDED_SHARE * np.asarray(area_cells)) & (wind <= 0)


def gain_weights(unseen: np.ndarray, bonus: int | np.ndarray = ISOLATION_BONUS) -> np.ndarray:
    """(E, ..., H, W) int32 weight of each cell in a footprint's gain: 1 per unseen cell,
    1 + bonus per isolated one, 0 elsewhere. unseen: (E, ..., H, W) bool; bonus: one int,
    or (E,) per environment."""
    m = np.asarray(unseen, dtype=np.int32)
    bonus = np.asarray(bonus, dtype=np.int32)
    if bonus.ndim == 1:
        bonus = bonus.reshape(-1, *([1] * (m.ndim - 1)))
    isolated = box_sum(m, ISOLATION_WINDOW) <= ISOLATION_MAX
    return m * (1 + bonus * isolated).astype(np.int32)


def box_sum(mask: np.ndarray, k: int) -> np.ndarray:
    """Count of True cells (or sum of int weights) in the k x k window centred on each
    cell, (..., H, W) int32: the footprint gains of the planners and of `gain_weights`.

    mask: (..., H, W) bool or int; cells beyond the edge count as 0. k odd.
    """
    r = k // 2
    m = np.asarray(mask, dtype=np.int32)
    *lead, h, w = m.shape
    s = np.zeros((*lead, h + 1, w + 1), dtype=np.int32)
    s[..., 1:, 1:] = m.cumsum(-2).cumsum(-1)
    r0 = np.clip(np.arange(h) - r, 0, h)
    r1 = np.clip(np.arange(h) + r + 1, 0, h)
    c0 = np.clip(np.arange(w) - r, 0, w)
    c1 = np.clip(np.arange(w) + r + 1, 0, w)
    return (
        s[..., r1[:, None], c1[None, :]]
        - s[..., r0[:, None], c1[None, :]]
        - s[..., r1[:, None], c0[None, :]]
        + s[..., r0[:, None], c0[None, :]]
    )
