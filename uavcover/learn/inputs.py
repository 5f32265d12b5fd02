"""What a learned policy reads, built from the env without torch (so that planning with a
shipped policy needs no torch import): its observation vectors, the per-action features,
the action mask it acts under, and the pooled state its critic reads in training."""

from __future__ import annotations

import numpy as np
from numba import njit

from uavcover.env.codes import COVERAGE_BITS, UNSEEN
from uavcover.env.core import CoverageEnv
from uavcover.env.features import action_features
from uavcover.env.observe import adaptive_bins
from uavcover.env.teammates import teammate_dim, teammate_view

NEG_INF = -1e9  # logit of a masked action (finite, so that masked entropies stay finite)

#: The key of the action features in a policy's input dict (the other keys are sensor
#: sizes k >= 1): (E, n, 9, NUM_FEATURES) in agent order.
FEATURES_KEY = -1


def policy_obs_dims(env: CoverageEnv, teammates: bool) -> dict[int, int]:
    """k -> length of a policy input vector (`policy_obs`)."""
    extra = teammate_dim(env.config.near_field, env.config.far_field) if teammates else 0
    return {g.k: g.obs_dim + extra for g in env.groups}


def policy_obs(
    env: CoverageEnv, teammates: bool, features: bool = False, mask: np.ndarray | None = None
) -> dict[int, np.ndarray]:
    """What a learned policy reads: k -> (E, n_k, L_k) float32, the env's observations,
    followed by each agent's teammate view when `teammates`; with `features`, also
    FEATURES_KEY -> (E, n, 9, F) action features (`uavcover.env.features`). mask: this
    step's `env.action_mask()`, where the caller has it already."""
    if teammates:
        view = teammate_view(env)
        out = {g.k: np.concatenate([env.obs[g.k], view[:, g.agents]], axis=-1) for g in env.groups}
    else:
        out = dict(env.obs)
    if features:
        out[FEATURES_KEY] = action_features(env, mask)
    return out


def pooled_state(env: CoverageEnv, m: int = 8, rows: np.ndarray | None = None) -> np.ndarray:
    """A centralized critic's view of the whole state whatever the grid, (E, 3 m^2 + 3).

    The state maps (needs nothing more, blocked, agents) averaged over m x m adaptive
    bins of the grid, then the elapsed fraction of max_steps, the fraction still to
    cover and the fraction of the team still active. rows: only these environments
    (len(rows), 3 m^2 + 3), in that order.
    """
    e, h, w = env.num_envs, env.h, env.w
    rows = np.arange(e) if rows is None else np.asarray(rows, dtype=np.int64)
    r0, r1 = adaptive_bins(h, m)
    c0, c1 = adaptive_bins(w, m)
    out = np.empty((len(rows), 3 * m * m + 3), np.float32)
    _pooled_maps(env.code, env.occ, env.wp, env.pad, rows, r0, r1, c0, c1, out)
    out[:, -3] = env.t / env.config.max_steps
    out[:, -2] = env.remaining[rows] / np.maximum(env.needed_total[rows], 1)
    out[:, -1] = env.active[rows].sum(axis=1) / env.n
    return out


@njit(cache=True, nogil=True, inline="always")
def _add_cell(sums, br, bc, v, occupied):
    """Add one cell (code v, occupied) to bin (br, bc) of the three state maps' sums."""
    if (v & COVERAGE_BITS) != UNSEEN:
        sums[0, br, bc] += 1.0
    sums[1, br, bc] += v >> 2
    if occupied:
        sums[2, br, bc] += 1.0


@njit(cache=True, nogil=True)
def _pooled_maps(code, occ, wp, pad, rows, r0, r1, c0, c1, out):
    """out[j, :3 m^2] = the means over the bins [r0, r1) x [c0, c1) of environment
    rows[j]'s three state maps (those of `CoverageEnv.state`: coverage done, code >> 2,
    occupancy), read straight from the padded code and occupancy grids (E, cells), map by
    map, bins row-major: building the float maps first cost about as much as the means.
    Where the bins tile the grid (no overlap) each cell is read once."""
    m_r = len(r0)
    m_c = len(c0)
    h = r1[m_r - 1]
    w = c1[m_c - 1]
    tiled = r0[0] == 0 and c0[0] == 0
    for b in range(1, m_r):
        tiled = tiled and r0[b] == r1[b - 1]
    for b in range(1, m_c):
        tiled = tiled and c0[b] == c1[b - 1]
    bin_r = np.empty(h, np.int64)
    bin_c = np.empty(w, np.int64)
    for b in range(m_r):
        for r in range(r0[b], r1[b]):
            bin_r[r] = b
    for b in range(m_c):
        for c in range(c0[b], c1[b]):
            bin_c[c] = b
    sums = np.empty((3, m_r, m_c), np.float64)
    for j in range(len(rows)):
        e = rows[j]
        sums[:] = 0.0
        if tiled:
            for r in range(h):
                base = (r + pad) * wp + pad
                for c in range(w):
                    _add_cell(sums, bin_r[r], bin_c[c], code[e, base + c], occ[e, base + c])
        else:  # overlapping bins (a side shorter than m): each bin on its own
            for br in range(m_r):
                for bc in range(m_c):
                    for r in range(r0[br], r1[br]):
                        base = (r + pad) * wp + pad
                        for c in range(c0[bc], c1[bc]):
                            _add_cell(sums, br, bc, code[e, base + c], occ[e, base + c])
        x = 0
        for g in range(3):
            for br in range(m_r):
                for bc in range(m_c):
                    out[j, x] = sums[g, br, bc] / ((r1[br] - r0[br]) * (c1[bc] - c0[bc]))
                    x += 1


def pooled_cell(env: CoverageEnv, m: int = 8) -> np.ndarray:
    """(E, n) int64: the m x m bin (row * m + col) of each agent's cell (`pooled_state`)."""
    _, r1 = adaptive_bins(env.h, m)
    _, c1 = adaptive_bins(env.w, m)
    row = np.searchsorted(r1, env.pos[..., 0], side="right")
    col = np.searchsorted(c1, env.pos[..., 1], side="right")
    return np.minimum(row, m - 1) * m + np.minimum(col, m - 1)


def moves_first(mask: np.ndarray) -> np.ndarray:
    """The learned policies' action mask (..., 9): stay only when no move is valid.

    Staying never uncovers a cell, and a greedy policy that picks it once sees the same
    observation again and stays for ever; the shield may still fall back to stay.
    """
    out = mask.copy()
    out[..., 0] = ~mask[..., 1:].any(axis=-1)
    return out


def far_field_slices(
    sensors: list[int], near_field: int, far_field: int
) -> dict[int, tuple[int, int]]:
    """{k: (start, end)} of the far-field block in a type-k observation (`observe.py`)."""
    return {k: (k * k + near_field**2, k * k + near_field**2 + far_field**2) for k in set(sensors)}
