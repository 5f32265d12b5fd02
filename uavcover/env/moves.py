"""Which moves of a step collide, and which moves the action mask allows, for a whole batch
at once (the rules: core.py's docstring).

Collisions with the map are reads of the code map at the target cell (and, for a
diagonal, at the two orthogonal neighbours it passes); collisions between agents are two
movers of one environment with the same target cell or the same move midpoint (a swap,
or two diagonals crossing at a corner). One compiled pass over the batch: the numpy
version it replaces made some twenty array passes a step, about 110 us for 256
environments.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from uavcover.env.actions import DELTAS
from uavcover.env.codes import BLOCKED


def collisions(
    code: np.ndarray,
    occ: np.ndarray,
    flat: np.ndarray,
    pos: np.ndarray,
    actions: np.ndarray,
    wp: int,
) -> np.ndarray:
    """(E, n) bool: which of the moves collide.

    code, occ: (E, cells) padded flat code map and occupancy; flat: (E, n) padded flat
    cell of each agent; pos: (E, n, 2) its (row, col); actions: (E, n) in 0..8; wp: padded
    row length.
    """
    out = np.zeros(actions.shape, dtype=np.bool_)
    moves = np.ascontiguousarray(actions, dtype=np.int64)
    _collide(code, occ, flat, pos, moves, wp, DELTAS, BLOCKED, out)
    return out


@njit(cache=True, nogil=True, inline="always")
def _enterable(code, occ, e, here, dr, dc, wp, blocked):
    """Whether the move (dr, dc) from the padded flat cell `here` of environment e can be
    made: its target neither blocked nor occupied and, for a diagonal, neither orthogonal
    cell it passes blocked (no corner cutting). The collisions and the mask share it."""
    t = here + dr * wp + dc
    if (code[e, t] & blocked) != 0 or occ[e, t]:
        return False
    if dr != 0 and dc != 0:
        return ((code[e, here + dr * wp] | code[e, here + dc]) & blocked) == 0
    return True


@njit(cache=True, nogil=True)
def _collide(code, occ, flat, pos, actions, wp, deltas, blocked, out):
    """out (E, n) bool set where a move collides (`collisions`); midpoints in doubled
    coordinates, 2 * cell + delta, so that every move's midpoint is a point of its own."""
    e_len, n = actions.shape
    tgt = np.empty(n, np.int64)
    mid_r = np.empty(n, np.int64)
    mid_c = np.empty(n, np.int64)
    for e in range(e_len):
        for i in range(n):
            a = actions[e, i]
            if a == 0:
                continue
            dr = deltas[a, 0]
            dc = deltas[a, 1]
            here = flat[e, i]
            t = here + dr * wp + dc
            tgt[i] = t
            mid_r[i] = 2 * pos[e, i, 0] + dr
            mid_c[i] = 2 * pos[e, i, 1] + dc
            out[e, i] = not _enterable(code, occ, e, here, dr, dc, wp, blocked)
        for i in range(n):
            if actions[e, i] == 0:
                continue
            for j in range(i + 1, n):
                if actions[e, j] == 0:
                    continue
                if tgt[i] == tgt[j] or (mid_r[i] == mid_r[j] and mid_c[i] == mid_c[j]):
                    out[e, i] = True
                    out[e, j] = True


def action_mask(
    code: np.ndarray, occ: np.ndarray, flat: np.ndarray, playing: np.ndarray, wp: int
) -> np.ndarray:
    """(E, n, 9) bool: the moves that are not certain collisions (`CoverageEnv.action_mask`).

    code, occ: (E, cells) padded flat code map and occupancy; flat: (E, n) padded flat
    cell of each agent; playing: (E, n) bool agents that act (the others may only stay);
    wp: padded row length. One compiled pass (the numpy version took about 110 us for
    256 environments, as long as the collisions did).
    """
    out = np.empty((*flat.shape, len(DELTAS)), dtype=np.bool_)
    _mask(code, occ, flat, playing, wp, DELTAS, BLOCKED, out)
    return out


@njit(cache=True, nogil=True)
def _mask(code, occ, flat, playing, wp, deltas, blocked, out):
    """out (E, n, 9): stay always; a move where its target is neither blocked nor
    occupied and, for a diagonal, neither orthogonal cell it passes is blocked."""
    e_len, n = flat.shape
    for e in range(e_len):
        for i in range(n):
            out[e, i, 0] = True
            here = flat[e, i]
            for a in range(1, deltas.shape[0]):
                if not playing[e, i]:
                    out[e, i, a] = False
                    continue
                dr = deltas[a, 0]
                dc = deltas[a, 1]
                out[e, i, a] = _enterable(code, occ, e, here, dr, dc, wp, blocked)


@njit(cache=True, nogil=True)
def set_cells(occ: np.ndarray, flat: np.ndarray, which: np.ndarray, value: bool) -> None:
    """occ[e, flat[e, i]] = value for the agents which (E, n) bool; occ (E, cells)."""
    for e in range(flat.shape[0]):
        for i in range(flat.shape[1]):
            if which[e, i]:
                occ[e, flat[e, i]] = value
