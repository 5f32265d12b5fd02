"""Compiled inner loops of the environment step: sensing and observations (numba).

numpy's fancy indexing spends most of its time building index arrays for the many small
windows an observation reads (k x k, j x j, and 4 corners per far-field bin); these loops
read the padded code map directly. They are plain functions on arrays, compiled once and
cached on disk (`cache=True`). Every map is a flat padded uint8 code map (see core.py):
bits 0-1 coverage (0 = needs coverage and unseen), bit 2 blocked.
"""

from __future__ import annotations

import heapq

import numpy as np
from numba import njit

_PENDING = 8  # bit 3: seen during the current step (cleared when the step's sensing ends)
#: Distance of a cell `bfs_plane` did not reach.
BFS_UNREACHED = 1 << 20


@njit(cache=True, nogil=True)
def bfs_plane(free: np.ndarray, sources: np.ndarray, dist: np.ndarray, queue: np.ndarray) -> None:
    """Steps from the nearest source to every cell of one (H, W) grid, as the env moves:
    8-connected unit moves, a diagonal only past two free orthogonal neighbours (no corner
    cutting). free, sources (H, W) bool (sources outside `free` still start); dist (H, W)
    int32 filled in place (BFS_UNREACHED where no source reaches); queue (>= H * W,)
    int64 scratch. The planners' batched BFS runs it; the per-action features run the
    same search over precomputed move bit sets (`features._bfs_moves`, tested equal)."""
    h, w = free.shape
    head = 0
    tail = 0
    for r in range(h):
        for c in range(w):
            if sources[r, c]:
                dist[r, c] = 0
                queue[tail] = r * w + c
                tail += 1
            else:
                dist[r, c] = BFS_UNREACHED
    while head < tail:
        cell = queue[head]
        head += 1
        r = cell // w
        c = cell - r * w
        nd = dist[r, c] + 1
        for dr in range(-1, 2):
            rr = r + dr
            if rr < 0 or rr >= h:
                continue
            for dc in range(-1, 2):
                if dr == 0 and dc == 0:
                    continue
                cc = c + dc
                if cc < 0 or cc >= w:
                    continue
                if not free[rr, cc] or dist[rr, cc] <= nd:
                    continue
                if dr != 0 and dc != 0 and (not free[rr, c] or not free[r, cc]):
                    continue
                dist[rr, cc] = nd
                queue[tail] = rr * w + cc
                tail += 1


@njit(cache=True, nogil=True, inline="always")
def _legal_move(free, r, c, dr, dc, h, w):
    tr = r + dr
    tc = c + dc
    if tr < 0 or tr >= h or tc < 0 or tc >= w or not free[tr, tc]:
        return False
    return dr == 0 or dc == 0 or (free[r + dr, c] and free[r, c + dc])


@njit(cache=True, nogil=True, inline="always")
def _gusts_illegal(free, r, c, a, deltas, gusts, h, w):
    """How many of move a's two gust directions are illegal from (r, c), as a float."""
    bad = 0.0
    for g in range(2):
        d = gusts[a, g]
        if not _legal_move(free, r, c, deltas[d, 0], deltas[d, 1], h, w):
            bad += 1.0
    return bad


@njit(cache=True, nogil=True)
def risk_plane(
    free: np.ndarray,
    sources: np.ndarray,
    dist: np.ndarray,
    queue: np.ndarray,
    inq: np.ndarray,
    deltas: np.ndarray,
    gusts: np.ndarray,
    p_half: float,
    weight: float,
) -> None:
    """Cost-to-go to the nearest source under wind, on one (H, W) grid, in place.

    A move from u in direction a costs 1 + weight * p_half * (how many of its two gust
    directions `gusts[a]` are illegal from u: off the map, into a cell not `free`, or
    cutting a corner). free, sources (H, W) bool; dist (H, W) float64 (inf where no
    source reaches); queue (>= H * W + 1,) int64 and inq (H * W,) bool scratch; deltas
    (9, 2) and gusts (9, 2) int64 (`env.actions.DELTAS`, `WIND_NEIGHBOURS`). A
    label-correcting search (costs are not unit), exact; with p_half 0 it is `bfs_plane`.
    The one wind-priced distance of the project: frontier's steering and the per-action
    features run it.
    """
    h, w = free.shape
    cells = h * w
    ring = cells + 1
    head = 0
    tail = 0
    count = 0
    for r in range(h):
        for c in range(w):
            inq[r * w + c] = False
            if sources[r, c]:
                dist[r, c] = 0.0
                queue[tail] = r * w + c
                tail = (tail + 1) % ring
                count += 1
                inq[r * w + c] = True
            else:
                dist[r, c] = np.inf
    while count > 0:
        v = queue[head]
        head = (head + 1) % ring
        count -= 1
        inq[v] = False
        vr = v // w
        vc = v % w
        for a in range(1, 9):
            dr = deltas[a, 0]
            dc = deltas[a, 1]
            ur = vr - dr
            uc = vc - dc
            if ur < 0 or ur >= h or uc < 0 or uc >= w or not free[ur, uc]:
                continue
            if not _legal_move(free, ur, uc, dr, dc, h, w):
                continue
            bad = _gusts_illegal(free, ur, uc, a, deltas, gusts, h, w)
            cand = dist[vr, vc] + 1.0 + weight * p_half * bad
            if cand < dist[ur, uc] - 1e-9:
                dist[ur, uc] = cand
                u = ur * w + uc
                if not inq[u]:
                    queue[tail] = u
                    tail = (tail + 1) % ring
                    count += 1
                    inq[u] = True


@njit(cache=True, nogil=True)
def risk_near(
    free: np.ndarray,
    source_r: int,
    source_c: int,
    near_r: int,
    near_c: int,
    dist: np.ndarray,
    settled: np.ndarray,
    deltas: np.ndarray,
    gusts: np.ndarray,
    p_half: float,
    weight: float,
) -> None:
    """`risk_plane` from one source cell, exact on the 3 x 3 block around (near_r, near_c)
    and stopping there: Dijkstra (the costs are not unit) that ends once every free cell
    of that block is settled, so a target near the agent costs a few cells, not the grid.
    dist (H, W) float64 is exact on settled cells, an upper bound or inf elsewhere;
    settled (H, W) bool scratch. The other arguments are `risk_plane`'s.
    """
    h, w = free.shape
    want = 0
    for r in range(max(near_r - 1, 0), min(near_r + 2, h)):
        for c in range(max(near_c - 1, 0), min(near_c + 2, w)):
            if free[r, c]:
                want += 1
    for r in range(h):
        for c in range(w):
            dist[r, c] = np.inf
            settled[r, c] = False
    dist[source_r, source_c] = 0.0
    heap = [(0.0, source_r * w + source_c)]
    while len(heap) > 0 and want > 0:
        d, v = heapq.heappop(heap)
        vr = v // w
        vc = v - vr * w
        if settled[vr, vc] or d > dist[vr, vc]:
            continue
        settled[vr, vc] = True
        if abs(vr - near_r) <= 1 and abs(vc - near_c) <= 1 and free[vr, vc]:
            want -= 1
        for a in range(1, 9):
            dr = deltas[a, 0]
            dc = deltas[a, 1]
            ur = vr - dr
            uc = vc - dc
            if ur < 0 or ur >= h or uc < 0 or uc >= w or not free[ur, uc] or settled[ur, uc]:
                continue
            if not _legal_move(free, ur, uc, dr, dc, h, w):
                continue
            bad = _gusts_illegal(free, ur, uc, a, deltas, gusts, h, w)
            cand = d + 1.0 + weight * p_half * bad
            if cand < dist[ur, uc] - 1e-9:
                dist[ur, uc] = cand
                heapq.heappush(heap, (cand, ur * w + uc))


@njit(cache=True, nogil=True)
def sense(
    code: np.ndarray,
    cells: int,
    wp: int,
    pad: int,
    pos: np.ndarray,
    agents: np.ndarray,
    k: int,
    on: np.ndarray,
    n_new: np.ndarray,
    n_redundant: np.ndarray,
    team_new: np.ndarray,
) -> None:
    """Count, per sensing agent, the cells of its k x k footprint unseen before this step.

    Cells are only marked pending here, so that two agents seeing one new cell in the same
    step both count it; `team_new` (E,) counts each such cell once. `finish_sensing`
    turns pending cells into seen ones after every sensor group has sensed.
    code: (E * cells,) uint8 flat padded code maps; pos: (E, n, 2) cells; agents: (n_k,)
    indices of the agents with this k; on: (E, n) bool, the agent senses; n_new and
    n_redundant: (E, n) int64 outputs (written for `agents` only).
    """
    q = k // 2
    for e in range(pos.shape[0]):
        base = e * cells
        for s in range(agents.shape[0]):
            i = agents[s]
            n_new[e, i] = 0
            n_redundant[e, i] = 0
            if not on[e, i]:
                continue
            centre = base + (pos[e, i, 0] + pad) * wp + pos[e, i, 1] + pad
            new = 0
            again = 0
            for dy in range(-q, q + 1):
                row = centre + dy * wp
                for dx in range(-q, q + 1):
                    v = code[row + dx]
                    if v & 3 == 0:
                        new += 1
                        if not v & _PENDING:
                            team_new[e] += 1
                            code[row + dx] = v | _PENDING
                    elif v & 3 == 1:
                        again += 1
            n_new[e, i] = new
            n_redundant[e, i] = again


@njit(cache=True, nogil=True)
def finish_sensing(
    code: np.ndarray,
    cells: int,
    wp: int,
    pad: int,
    pos: np.ndarray,
    agents: np.ndarray,
    k: int,
    on: np.ndarray,
) -> None:
    """Turn the pending cells in the footprints of the sensing agents into seen cells."""
    q = k // 2
    for e in range(pos.shape[0]):
        base = e * cells
        for s in range(agents.shape[0]):
            i = agents[s]
            if not on[e, i]:
                continue
            centre = base + (pos[e, i, 0] + pad) * wp + pos[e, i, 1] + pad
            for dy in range(-q, q + 1):
                row = centre + dy * wp
                for dx in range(-q, q + 1):
                    v = code[row + dx]
                    if v & _PENDING:
                        code[row + dx] = (v & ~_PENDING) | 1


@njit(cache=True, nogil=True)
def stamp_own(
    own: np.ndarray,
    cells: int,
    wp: int,
    pad: int,
    pos: np.ndarray,
    agents: np.ndarray,
    k: int,
    on: np.ndarray,
) -> None:
    """Mark each sensing agent's footprint in its own map own ((E * n * cells,) bool)."""
    q = k // 2
    n = pos.shape[1]
    for e in range(pos.shape[0]):
        for s in range(agents.shape[0]):
            i = agents[s]
            if not on[e, i]:
                continue
            centre = (e * n + i) * cells + (pos[e, i, 0] + pad) * wp + pos[e, i, 1] + pad
            for dy in range(-q, q + 1):
                row = centre + dy * wp
                for dx in range(-q, q + 1):
                    own[row + dx] = True


@njit(cache=True, nogil=True)
def summed_area(
    done: np.ndarray,
    maps: np.ndarray,
    cells: int,
    wp: int,
    pad: int,
    h: int,
    w: int,
    sat: np.ndarray,
    done_of: np.ndarray,
) -> None:
    """Summed-area tables (maps, h+1, w+1) float32 of the nonzero cells of padded maps.

    done: (maps * cells,) flat padded maps; a cell counts when `done & 3` (code maps) or
    when True (bool knowledge maps, stored as 0/1); maps: the indices of the maps to
    (re)compute; done_of: (256,) value of each code.
    """
    for b in maps:
        base = b * cells
        for y in range(h):
            acc = np.float32(0.0)
            row = base + (y + pad) * wp + pad
            for x in range(w):
                acc += done_of[done[row + x]]
                sat[b, y + 1, x + 1] = sat[b, y, x + 1] + acc


#: Observation value of each code: terrain (blocked bit) and "needs nothing more" (any
#: coverage bit). Table lookups keep the window loops free of branches.
TERRAIN_OF_CODE = np.array([(v >> 2) & 1 for v in range(256)], dtype=np.float32)
DONE_OF_CODE = np.array([1.0 if v & 3 else 0.0 for v in range(256)], dtype=np.float32)


@njit(cache=True, nogil=True)
def observe(
    code: np.ndarray,
    know: np.ndarray,
    know_per_agent: bool,
    cells: int,
    wp: int,
    pad: int,
    h: int,
    w: int,
    pos: np.ndarray,
    envs: np.ndarray,
    agents: np.ndarray,
    k: int,
    j: int,
    sat: np.ndarray,
    bins: np.ndarray,
    bin_area: np.ndarray,
    inv_area: np.ndarray,
    last_action: np.ndarray,
    out: np.ndarray,
    terrain_of: np.ndarray,
    done_of: np.ndarray,
) -> None:
    """Write the observations (E, n_k, k*k + j*j + m*m + 9) of the agents with sensor k.

    code: flat padded code maps (terrain); know: flat padded maps whose nonzero cells need
    nothing more, per environment or (know_per_agent) per agent; sat: their summed-area
    tables (maps, h+1, w+1); bins: (4, m) row start, row end, column start, column end of
    the far-field bins relative to the window corner (r-h, c-w); bin_area, inv_area: (m*m,)
    float32 cells per bin and its inverse; terrain_of, done_of: (256,) float32 value of
    each code; envs: the environments to observe (the others' rows are left as they are).
    """
    m = bins.shape[1]
    n = pos.shape[1]
    sw = w + 1
    y0 = np.empty(m, np.int64)
    y1 = np.empty(m, np.int64)
    x0 = np.empty(m, np.int64)
    x1 = np.empty(m, np.int64)
    flat_sat = sat.reshape(-1)
    for e in envs:
        for s in range(agents.shape[0]):
            i = agents[s]
            r = pos[e, i, 0]
            c = pos[e, i, 1]
            offset = (r + pad) * wp + c + pad
            obs = out[e, s]
            o = 0
            corner = e * cells + offset - (k // 2) * (wp + 1)
            for dy in range(k):
                row = corner + dy * wp
                for dx in range(k):
                    obs[o + dx] = terrain_of[code[row + dx]]
                o += k
            b = e * n + i if know_per_agent else e
            corner = b * cells + offset - (j // 2) * (wp + 1)
            for dy in range(j):
                row = corner + dy * wp
                for dx in range(j):
                    obs[o + dx] = done_of[know[row + dx]]
                o += j
            for a in range(m):
                y0[a] = min(max(r - h + bins[0, a], 0), h)
                y1[a] = min(max(r - h + bins[1, a], 0), h)
                x0[a] = min(max(c - w + bins[2, a], 0), w)
                x1[a] = min(max(c - w + bins[3, a], 0), w)
            sbase = b * (h + 1) * sw
            for a in range(m):
                r0 = sbase + y0[a] * sw
                r1 = sbase + y1[a] * sw
                rows_in = y1[a] - y0[a]
                for bb in range(m):
                    inside = (flat_sat[r1 + x1[bb]] - flat_sat[r0 + x1[bb]]) - (
                        flat_sat[r1 + x0[bb]] - flat_sat[r0 + x0[bb]]
                    )
                    q = a * m + bb
                    # Off-map cells count as done: (inside + area - in-map area) / area. The
                    # numerator is an exact integer, so min() only trims a rounding ulp.
                    done = inside + (bin_area[q] - rows_in * (x1[bb] - x0[bb]))
                    obs[o] = min(done * inv_area[q], np.float32(1.0))
                    o += 1
            for a in range(9):
                obs[o + a] = 0.0
            obs[o + last_action[e, i]] = 1.0
