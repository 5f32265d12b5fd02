"""Planner-like features of each agent's nine actions, from what the agent knows (numba).

A learned policy that reads only the paper's observation windows has to rediscover
geodesic distance, and the earlier attempts to imitate `frontier` failed because the
observation lacked what frontier decides on. These features give the policy, for each of
its 9 actions, the quantities a frontier planner computes, so that it can learn *when* to
decide differently (who goes where, the endgame, wind, stale knowledge). Everything is
computed from the agent's own knowledge, never from the hidden map:

- its map: the visit history it knows (`CoverageEnv.knowledge_map`: the team's coverage,
  or under communication delay its own sensing plus the team's of d steps ago);
  obstacles count only where they lie in known cells, outside the area or next to an
  active agent (its action mask tells); unknown cells are assumed free, as in frontier;
- its teammates where it knows them: now, or under delay where it believes they are now
  (`env.belief`: heard d steps ago, dead-reckoned along their last heard move);
- a frontier cell: a traversable known cell (or any traversable one, if no known cell
  sees anything new) whose k x k footprint holds cells still to cover.

Per view of the map (the team's, or under delay each agent's own) the kernel runs BFS
(8-connected, no corner cutting, as the env moves) from every agent, recording for each
cell which first moves start a shortest path to it; that gives every cell its nearest
agent (a geodesic Voronoi split) and frontier's coordinated assignment on the same view
(the best gain per step G / (V + 1) over the team, greedily, each chosen target claiming
its footprint grown by one cell: `planners.frontier.assign_targets`; an isolated unseen
cell counts 1 + `ISOLATION_BONUS` in G, `env.isolation`, as in `frontier-plus`), and one BFS from
all frontier cells per sensor size. For action a with next cell c = p + delta_a it
writes `FEATURES`:

    gain           unseen needed cells in the agent's footprint at c, / k^2
    d_any          D_all(c) - D_all(p), clipped to [-1, 1]: closer to the nearest frontier
    util_own       frontier's utility G(t) / (k^2 (V(t) + 1)) of the best own frontier t
                   that action a starts a shortest path to (V from the agent's cell)
    util_own_rel   util_own / its best over the valid actions
    assigned       1 if a starts a shortest path to the target the coordinated
                   assignment gives this agent (what `frontier` would head for); under
                   wind the path priced as frontier steers (`kernels.risk_near`, plus
                   the gust risk of the move itself), so it keeps off obstacles' edges
    util_claim     as util_own, over every frontier, with the cells claimed by the
                   teammates' assigned targets no longer counted as gain
    util_claim_rel util_claim / its best over the valid actions
    far_any        log(1 + D_all(c)) / 5, how far the nearest frontier is
    mate           max(0, 1 - Chebyshev distance from c to the nearest teammate / k)
    risk           the share of the move's two wind neighbours that are invalid moves
    stay           1 for action 0

and five per-agent scalars repeated on every action: the fraction still to cover (as the
agent knows it), wind p, delay / 5, the fraction of the team still active, and the
elapsed fraction of max_steps. Invalid actions get zeros (the mask removes them).

The length `NUM_FEATURES` does not depend on the grid or the team, so one policy serves
any area and team size.

One module over 400 lines on purpose: the compiled kernels share their scratch arrays
and the BFS and assignment helpers only make sense together.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import njit, prange
from numba.cpython.unsafe.numbers import trailing_zeros

from uavcover.env.actions import DELTAS, WIND_NEIGHBOURS, WIND_RISK_WEIGHT
from uavcover.env.belief import believed_positions
from uavcover.env.isolation import (
    ISOLATION_BONUS,
    ISOLATION_MAX,
    ISOLATION_WINDOW,
    bonus_applies,
)
from uavcover.env.kernels import BFS_UNREACHED, risk_near

FEATURES: tuple[str, ...] = (
    "gain",
    "d_any",
    "util_own",
    "util_own_rel",
    "assigned",
    "util_claim",
    "util_claim_rel",
    "far_any",
    "mate",
    "risk",
    "stay",
    "todo",
    "wind",
    "delay",
    "alive",
    "time",
)
NUM_FEATURES = len(FEATURES)
_UNREACHED = BFS_UNREACHED
#: the moves' (d_row, d_col), as tuples that numba compiles in as constants
_DR = tuple(int(d) for d in DELTAS[:, 0])
_DC = tuple(int(d) for d in DELTAS[:, 1])


def _valid_moves_table() -> np.ndarray:
    """(512,) int32: for the bit set of a cell's traversable neighbours (bit a: the cell
    action a moves onto, a = 1..8), the bit set of the actions valid from it: a diagonal
    only past both orthogonal neighbours (the env's no corner cutting)."""
    table = np.zeros(1 << 9, np.int32)
    for free in range(0, 1 << 9, 2):
        for a in range(1, 9):
            dr, dc = DELTAS[a]
            past = [b for b in range(1, 9) if tuple(DELTAS[b]) in ((dr, 0), (0, dc))]
            if free & (1 << a) and all(free & (1 << b) for b in past if dr and dc):
                table[free] |= 1 << a
    return table


#: `_valid_moves_table()`, indexed by the neighbours' bit set
_VALID_MOVES = _valid_moves_table()


@njit(cache=True, nogil=True)
def _pad_traversable(trav, tp):
    """tp ((H + 2) * (W + 2),) bool: trav (H, W) inside a border of blocked cells, flat, so
    that reading a cell's neighbours needs no bounds tests."""
    h, w = trav.shape
    wp = w + 2
    for c in range(wp):
        tp[c] = False
        tp[(h + 1) * wp + c] = False
    for r in range(h):
        tp[(r + 1) * wp] = False
        tp[(r + 1) * wp + w + 1] = False
        for c in range(w):
            tp[(r + 1) * wp + c + 1] = trav[r, c]


@njit(cache=True, nogil=True)
def _move_bits(tp, h, w, valid_moves, moves):
    """moves (H * W,) int32, flat: bit a of moves[r * W + c] is set iff action a (1..8) is
    a valid move from (r, c) on the padded map tp of `_pad_traversable`: onto a
    traversable cell, a diagonal only past two traversable orthogonal neighbours (the
    env's moves; (r, c) itself may be blocked). valid_moves: `_VALID_MOVES`. Computed
    once per view, it spares every BFS of the view the bounds and corner tests. The
    moves are the compile-time tuples _DR, _DC, and the table look-up is a loop of its
    own, so that the gathering loop vectorizes (0.95 against 2.8 us on one 16 x 16 map)."""
    wp = w + 2
    for r in range(h):
        base = (r + 1) * wp + 1
        row = r * w
        for c in range(w):
            free = 0
            for a in range(1, 9):
                free |= np.int32(tp[base + c + _DR[a] * wp + _DC[a]]) << a
            moves[row + c] = free
        for c in range(w):
            moves[row + c] = valid_moves[moves[row + c]]


@njit(cache=True, nogil=True)
def _first_moves(moves, offsets, start, j, queue, dist, first, nearest, owner):
    """BFS from the flat cell start over the valid moves of `_move_bits` that also
    records, per cell, the bit set of first moves (action indices) that start some
    shortest path to it: bit a of first[p] is set iff moving by action a is optimal for
    reaching p. offsets (9,): the flat index step of each action (d_row * W + d_col);
    dist, first (H * W,) int32 filled in place (_UNREACHED, 0 where the BFS does not
    reach); queue (>= H * W,) int64 scratch. On the default task's maps 5.5 us a BFS with
    its share of `_move_bits` and the Voronoi split, against 6.8 testing the bounds and
    corners per neighbour on a padded map and copying out (its branches on the neighbours'
    distances, which no predictor guesses, are most of the rest; branch-free forms of
    them were slower).

    It also extends the geodesic Voronoi split of the BFS run before it on the same view:
    nearest, owner (H * W,) int32 hold the least distance so far and its agent; a cell this
    BFS (agent j) reaches strictly closer becomes j's, so ties stay with the earlier agent.
    """
    for p in range(dist.shape[0]):
        dist[p] = _UNREACHED
        first[p] = 0
    dist[start] = 0
    if nearest[start] > 0:
        nearest[start] = 0
        owner[start] = j
    queue[0] = start
    head = 0
    tail = 1
    while head < tail:
        p = queue[head]
        head += 1
        nd = dist[p] + 1
        own = first[p]
        valid = moves[p]
        for a in range(1, 9):
            if not valid & (1 << a):
                continue
            q = p + offsets[a]
            dq = dist[q]
            if dq < nd:
                continue
            bits = own if nd > 1 else (1 << a)
            if dq == nd:
                first[q] |= bits
                continue
            dist[q] = nd
            first[q] = bits
            queue[tail] = q
            tail += 1
            if nd < nearest[q]:
                nearest[q] = nd
                owner[q] = j


@njit(cache=True, nogil=True)
def _bfs_moves(moves, offsets, sources, count, dist, queue, need, n_need):
    """`kernels.bfs_plane` over the valid moves of `_move_bits`: steps from the nearest of
    the flat cells sources[:count] to every cell, dist (H * W,) int32 in place; queue
    (>= H * W,) int64 scratch. It stops once it has reached the n_need cells of need
    (H * W,) bool (a cell's distance is final when reached), leaving the cells beyond
    them _UNREACHED or partial; n_need < 0: to the end."""
    left = n_need
    for p in range(dist.shape[0]):
        dist[p] = _UNREACHED
    for x in range(count):
        dist[sources[x]] = 0
        queue[x] = sources[x]
        if need[sources[x]]:
            left -= 1
    head = 0
    tail = count
    while head < tail and left != 0:
        p = queue[head]
        head += 1
        nd = dist[p] + 1
        valid = moves[p]
        for a in range(1, 9):
            if valid & (1 << a):
                q = p + offsets[a]
                if dist[q] > nd:
                    dist[q] = nd
                    queue[tail] = q
                    tail += 1
                    if need[q]:
                        left -= 1


@njit(cache=True, nogil=True)
def _mark_block(need, trav, h, w, r0, c0, value):
    """Sets need (H * W,) bool to value on the traversable cells (trav (H, W)) of the
    3 x 3 block at (r0, c0), clipped to the grid; returns how many cells changed."""
    changed = 0
    for r in range(max(r0 - 1, 0), min(r0 + 2, h)):
        for c in range(max(c0 - 1, 0), min(c0 + 2, w)):
            if trav[r, c] and need[r * w + c] != value:
                need[r * w + c] = value
                changed += 1
    return changed


@njit(cache=True, nogil=True)
def _box_at(integral, h, w, q, r, c):
    """The sum in the (2q+1)^2 window at (r, c), clipped to the grid, from an integral
    image (H + 1, W + 1): integral[r, c] = the sum over [0, r) x [0, c)."""
    r0 = max(r - q, 0)
    r1 = min(r + q + 1, h)
    c0 = max(c - q, 0)
    c1 = min(c + q + 1, w)
    return integral[r1, c1] - integral[r0, c1] - integral[r1, c0] + integral[r0, c0]


@njit(cache=True, nogil=True)
def _unclaimed_integral(unseen, claimed, h, w, integral):
    """integral (H + 1, W + 1): the integral image of the unseen (H, W) cells that are not
    claimed (H, W) (row and column 0 stay 0)."""
    for r in range(h):
        run = 0
        for c in range(w):
            if unseen[r, c] and not claimed[r, c]:
                run += 1
            integral[r + 1, c + 1] = integral[r, c + 1] + run


@njit(cache=True, nogil=True)
def _weights_integral(unseen, claimed, counts, h, w, bonus, integral):
    """integral (H + 1, W + 1): the integral image of `env.isolation.gain_weights` of the
    mask unseen and not claimed (H, W) bool: 1 per cell of the mask, 1 + bonus where at
    most ISOLATION_MAX mask cells lie in its window; counts: the mask's own integral
    image (`_unclaimed_integral`), from which the windows' counts are read."""
    qi = ISOLATION_WINDOW // 2
    for r in range(h):
        run = 0
        for c in range(w):
            if unseen[r, c] and not claimed[r, c]:
                run += 1 + bonus if _box_at(counts, h, w, qi, r, c) <= ISOLATION_MAX else 1
            integral[r + 1, c + 1] = integral[r, c + 1] + run


@njit(cache=True, nogil=True)
def _best_by_move(cells, gains, count, h, w, claim_integral, q, dist, first, k, owner, who, util):
    """The utilities of agent `who`'s actions over the frontier cells t of the list (flat
    indices and their gains G, the first `count` of cells and gains): util[0, a] = max
    G(t) / (k^2 (V(t) + 1)) over the cells t that who owns (owner (H, W)) and that action
    a starts a shortest path to (a = 0: the agent's own cell), util (2, 9); util[1] the
    same over every cell of the list, G the window sum (q) of the integral image
    claim_integral instead. One loop over the list for both."""
    util[:, :] = 0.0
    kk = k * k
    for x in range(count):
        cell = cells[x]
        r = cell // w
        c = cell - r * w
        d = dist[r, c]
        if d >= _UNREACHED:
            continue
        g_own = gains[x] if owner[r, c] == who else 0
        g_claim = _box_at(claim_integral, h, w, q, r, c)
        # a ratio of 0 leaves the maxima as they are (they start at 0)
        own = g_own / (kk * (d + 1.0)) if g_own > 0 else 0.0
        claim = g_claim / (kk * (d + 1.0)) if g_claim > 0 else 0.0
        if d == 0:
            util[0, 0] = max(util[0, 0], own)
            util[1, 0] = max(util[1, 0], claim)
            continue
        bits = first[r, c]
        while bits:  # over the set bits only
            a = trailing_zeros(bits)
            bits &= bits - 1
            if own > util[0, a]:
                util[0, a] = own
            if claim > util[1, a]:
                util[1, a] = claim


@njit(cache=True, nogil=True, parallel=True)
def _fill(
    known,
    needed,
    blocked,
    area,
    pos,
    view_pos,
    view_live,
    live,
    ks,
    deltas,
    valid_moves,
    mask,
    scalars,
    shared,
    gusts,
    p_half,
    weight,
    bonus,
    chunks,
    out,
):
    """The features of every live agent of every environment (see the module docstring).

    known: (E, n, H, W) each agent's map of cells needing nothing more (shared: (E, 1, H,
    W), the team's); needed, blocked, area: (E, H, W); pos: (E, n, 2); view_pos (E, n, n, 2)
    and view_live (E, n, n): agent i's knowledge of agent q; live (E, n); ks (n,); deltas
    (9, 2); valid_moves `_VALID_MOVES`; mask (E, n, 9); scalars (E, n, 5); shared: every
    agent has the same view (no delay), so the map, the BFS and the assignment are computed
    once per environment; gusts (9, 2) the wind neighbours of each move, p_half half the
    wind probability and weight the price of a gust collision (steps per unit probability);
    bonus (E,) the assignment's extra count of an isolated cell (`env.isolation`); chunks:
    how many slices the environments are split into (one per thread); out (E, n, 9, F)
    float32, zeroed by the caller.
    """
    e_len, _, h, w = known.shape
    n = pos.shape[1]
    cap = 4 * (h + w)
    offsets = deltas[:, 0] * w + deltas[:, 1]
    # the scratch arrays are made once per slice of environments (one per thread) and
    # reused: for each environment every array below is written before it is read (the
    # integral images' row and column 0 stay 0, and need is all False between searches)
    for chunk in prange(chunks):
        trav = np.empty((h, w), np.bool_)
        kn = np.empty((h, w), np.bool_)
        unseen = np.empty((h, w), np.bool_)
        unseen_int = np.zeros((h + 1, w + 1), np.int32)
        unclaimed_int = np.zeros((h + 1, w + 1), np.int32)
        weight_int = np.zeros((h + 1, w + 1), np.int32)
        claimed = np.empty((h, w), np.bool_)
        taken = np.empty((h, w), np.bool_)
        d_all = np.empty((h, w), np.int32)
        d_ag = np.empty((n, h, w), np.int32)
        first = np.empty((n, h, w), np.int32)
        owner = np.empty((h, w), np.int32)
        util = np.empty((2, 9), np.float64)
        queue = np.empty(h * w + 16, np.int64)
        tp = np.empty((h + 2) * (w + 2), np.bool_)
        moves = np.empty(h * w, np.int32)
        nearest = np.empty(h * w, np.int32)
        need = np.zeros(h * w, np.bool_)
        rdist = np.empty((h, w), np.float64)
        settled = np.empty((h, w), np.bool_)
        move_cost = np.empty(9, np.float64)
        team = np.empty((n, 2), np.int64)
        target = np.empty((n, 2), np.int64)
        todo = np.empty(n, np.bool_)
        kfirst = np.empty(n, np.int64)
        size_cells = np.empty((n, h * w), np.int64)
        size_gain = np.empty((n, h * w), np.int32)
        size_count = np.empty(n, np.int64)
        cands = np.empty((n, h * w), np.int64)
        cand_gain = np.empty((n, h * w), np.int32)
        ncand = np.empty(n, np.int64)
        known_front = np.empty(h * w, np.int64)
        known_gain = np.empty(h * w, np.int32)
        any_front = np.empty(h * w, np.int64)
        any_gain = np.empty(h * w, np.int32)
        front = known_front
        front_gain = known_gain
        n_front = 0
        for e in range(chunk * e_len // chunks, (chunk + 1) * e_len // chunks):
            views = 1 if shared else n
            for v in range(views):
                viewer = 0 if shared else v
                any_live = False
                for j in range(n):
                    if live[e, j] and (shared or j == v):
                        any_live = True
                if not any_live:
                    continue
                for j in range(n):
                    if view_live[e, viewer, j]:
                        team[j, 0] = view_pos[e, viewer, j, 0]
                        team[j, 1] = view_pos[e, viewer, j, 1]
                    else:
                        team[j, 0] = -1
                        team[j, 1] = -1
                # the viewer's map (unknown cells are assumed free), its unseen cells' count
                # and integral image
                total = 0
                for r in range(h):
                    run = 0
                    for c in range(w):
                        # bitwise, not short-circuit: no branches on the map's cells
                        kn_rc = known[e, viewer, r, c] | (not needed[e, r, c])
                        kn[r, c] = kn_rc
                        unseen[r, c] = not kn_rc
                        trav[r, c] = not (blocked[e, r, c] & (kn_rc | (not area[e, r, c])))
                        run += not kn_rc
                        unseen_int[r + 1, c + 1] = unseen_int[r, c + 1] + run
                    total += run
                for j in range(n):  # obstacles next to an active agent are known (its mask)
                    if team[j, 0] < 0:
                        continue
                    for dr in range(-1, 2):
                        for dc in range(-1, 2):
                            rr = team[j, 0] + dr
                            cc = team[j, 1] + dc
                            if 0 <= rr < h and 0 <= cc < w and blocked[e, rr, cc]:
                                trav[rr, cc] = False
                # every agent's distances and optimal first moves; Voronoi owner of each cell
                owner_flat = owner.reshape(h * w)
                for p in range(h * w):
                    owner_flat[p] = -1
                    nearest[p] = _UNREACHED
                _pad_traversable(trav, tp)
                _move_bits(tp, h, w, valid_moves, moves)
                for j in range(n):
                    if team[j, 0] < 0:
                        continue
                    start = team[j, 0] * w + team[j, 1]
                    dist_j = d_ag[j].reshape(h * w)
                    first_j = first[j].reshape(h * w)
                    _first_moves(
                        moves, offsets, start, j, queue, dist_j, first_j, nearest, owner_flat
                    )
                # frontier's coordinated assignment (gain per step, greedy over the team, a
                # chosen target claims its footprint grown by one cell), on this view
                for j in range(n):
                    target[j, 0] = team[j, 0]
                    target[j, 1] = team[j, 1]
                    todo[j] = team[j, 0] >= 0
                claimed[:, :] = False
                taken[:, :] = False
                # the gain weights (`env.isolation`: isolated cells count more) before any
                # claim, as an integral image iw
                iw = unseen_int
                if bonus[e] != 0:
                    _weights_integral(unseen, claimed, unseen_int, h, w, bonus[e], weight_int)
                    iw = weight_int
                # the candidate targets of each sensor size, in row-major order with their
                # gains before any claim: traversable known cells whose footprint gains
                # something (agents of one size share them: kept at the index of the size's
                # first agent, kfirst)
                for j in range(n):
                    kfirst[j] = j
                    for j2 in range(j):
                        if ks[j2] == ks[j]:
                            kfirst[j] = j2
                            break
                    if kfirst[j] == j:
                        qj = ks[j] // 2
                        m = 0
                        for r in range(h):
                            for c in range(w):
                                if trav[r, c] and kn[r, c]:
                                    g = _box_at(iw, h, w, qj, r, c)
                                    if g > 0:
                                        size_cells[j, m] = r * w + c
                                        size_gain[j, m] = g
                                        m += 1
                        size_count[j] = m
                # each agent's: those it reaches; the scan of every round goes over them only
                for j in range(n):
                    ncand[j] = 0
                    if not todo[j]:
                        continue
                    sj = kfirst[j]
                    dj = d_ag[j].reshape(h * w)
                    for x in range(size_count[sj]):
                        cell = size_cells[sj, x]
                        if dj[cell] < _UNREACHED:
                            cands[j, ncand[j]] = cell
                            cand_gain[j, ncand[j]] = size_gain[sj, x]
                            ncand[j] += 1
                for _round in range(n):
                    # before the first choice nothing is claimed: the gains are the
                    # candidates' own; after it, the gains of the unclaimed cells, by window
                    # sums at the candidates only (once somebody is left to choose)
                    if _round > 0:
                        left = False
                        for j in range(n):
                            if todo[j]:
                                left = True
                        if not left:
                            break
                        _unclaimed_integral(unseen, claimed, h, w, unclaimed_int)
                        iw = unclaimed_int
                        if bonus[e] != 0:
                            _weights_integral(
                                unseen, claimed, unclaimed_int, h, w, bonus[e], weight_int
                            )
                            iw = weight_int
                    best_s = -np.inf
                    best_j = -1
                    best_r = 0
                    best_c = 0
                    for j in range(n):
                        if not todo[j]:
                            continue
                        dj = d_ag[j]
                        qj = ks[j] // 2
                        for x in range(ncand[j]):
                            cell = cands[j, x]
                            r = cell // w
                            c = cell - r * w
                            if taken[r, c]:
                                continue
                            gj = cand_gain[j, x]
                            g2 = _box_at(iw, h, w, qj, r, c) if _round > 0 else gj
                            sc = g2 / (dj[r, c] + 1.0) if g2 > 0 else -1e6 + gj - dj[r, c]
                            if sc > best_s:
                                best_s = sc
                                best_j = j
                                best_r = r
                                best_c = c
                    if best_j < 0:
                        break
                    target[best_j, 0] = best_r
                    target[best_j, 1] = best_c
                    todo[best_j] = False
                    taken[best_r, best_c] = True
                    reach = ks[best_j] // 2 + 1
                    for r in range(max(best_r - reach, 0), min(best_r + reach + 1, h)):
                        for c in range(max(best_c - reach, 0), min(best_c + reach + 1, w)):
                            claimed[r, c] = True
                last_k = -1
                for i in range(n):
                    if not live[e, i] or not (shared or i == v):
                        continue
                    k = ks[i]
                    q = k // 2
                    if k != last_k:  # the frontier and its distance field depend on k only
                        last_k = k
                        # the reachable traversable cells whose footprint gains something, and
                        # their gains: the frontier is the known ones, unless none sees anything
                        n_known = 0
                        n_any = 0
                        for r in range(h):
                            for c in range(w):
                                if not trav[r, c] or owner[r, c] < 0:
                                    continue
                                g = _box_at(unseen_int, h, w, q, r, c)
                                if g <= 0:
                                    continue
                                any_front[n_any] = r * w + c
                                any_gain[n_any] = g
                                n_any += 1
                                if kn[r, c]:
                                    known_front[n_known] = r * w + c
                                    known_gain[n_known] = g
                                    n_known += 1
                        front = known_front if n_known > 0 else any_front
                        front_gain = known_gain if n_known > 0 else any_gain
                        n_front = n_known if n_known > 0 else n_any
                        # the field is read on the 3 x 3 blocks of this agent and of the next
                        # ones of its size (until the size changes), on the cells the agents
                        # can move to (traversable): the BFS stops once it has reached them
                        # (need is all False between the searches)
                        n_need = 0
                        last = i
                        for i2 in range(i, n):
                            if not live[e, i2] or not (shared or i2 == v):
                                continue
                            if ks[i2] != k:
                                break
                            r2 = pos[e, i2, 0]
                            c2 = pos[e, i2, 1]
                            n_need += _mark_block(need, trav, h, w, r2, c2, True)
                            last = i2
                        d_all_flat = d_all.reshape(h * w)
                        _bfs_moves(moves, offsets, front, n_front, d_all_flat, queue, need, n_need)
                        for i2 in range(i, last + 1):
                            _mark_block(need, trav, h, w, pos[e, i2, 0], pos[e, i2, 1], False)
                    # the others' claims: unseen cells outside the footprints (grown by one)
                    # of the targets the assignment gave my teammates
                    for r in range(h):
                        for c in range(w):
                            claimed[r, c] = False
                    for j in range(n):
                        if j == i or team[j, 0] < 0:
                            continue
                        reach = ks[j] // 2 + 1
                        tr = target[j, 0]
                        tc = target[j, 1]
                        for r in range(max(tr - reach, 0), min(tr + reach + 1, h)):
                            for c in range(max(tc - reach, 0), min(tc + reach + 1, w)):
                                claimed[r, c] = True
                    _unclaimed_integral(unseen, claimed, h, w, unclaimed_int)
                    _best_by_move(
                        front,
                        front_gain,
                        n_front,
                        h,
                        w,
                        unclaimed_int,
                        q,
                        d_ag[i],
                        first[i],
                        k,
                        owner,
                        i,
                        util,
                    )
                    util_own = util[0]
                    util_claim = util[1]
                    pr = pos[e, i, 0]
                    pc = pos[e, i, 1]
                    base_all = min(d_all[pr, pc], cap)
                    top_own = 0.0
                    top_claim = 0.0
                    for a in range(9):
                        if mask[e, i, a]:
                            top_own = max(top_own, util_own[a])
                            top_claim = max(top_claim, util_claim[a])
                    tr = target[i, 0]
                    tc = target[i, 1]
                    to_target = first[i, tr, tc]
                    if p_half > 0 and not (tr == pr and tc == pc):
                        # under wind, frontier heads for its target by the wind-priced way
                        # (`steer`: cost-to-go plus the gust risk of the move itself), which
                        # may be longer than the shortest one
                        risk_near(
                            trav, tr, tc, pr, pc, rdist, settled, deltas, gusts, p_half, weight
                        )
                        for a in range(1, 9):
                            move_cost[a] = np.inf
                            r = pr + deltas[a, 0]
                            c = pc + deltas[a, 1]
                            if mask[e, i, a] and 0 <= r < h and 0 <= c < w:
                                bad = 0.0
                                for g in range(2):
                                    if not mask[e, i, gusts[a, g]]:
                                        bad += 1.0
                                move_cost[a] = rdist[r, c] + weight * p_half * bad
                        best = move_cost[1:].min()
                        if best < np.inf:
                            to_target = 0
                            for a in range(1, 9):
                                if move_cost[a] <= best + 1e-9:
                                    to_target |= 1 << a
                    for a in range(9):
                        if not mask[e, i, a]:
                            continue
                        r = pr + deltas[a, 0]
                        c = pc + deltas[a, 1]
                        if r < 0 or r >= h or c < 0 or c >= w:
                            continue
                        f = out[e, i, a]
                        f[0] = _box_at(unseen_int, h, w, q, r, c) / (k * k)
                        da = min(d_all[r, c], cap)
                        f[1] = max(-1.0, min(1.0, da - base_all))
                        f[2] = util_own[a]
                        f[3] = util_own[a] / top_own if top_own > 0 else 0.0
                        if a == 0:
                            f[4] = 1.0 if (tr == pr and tc == pc) else 0.0
                        else:
                            f[4] = 1.0 if to_target & (1 << a) else 0.0
                        f[5] = util_claim[a]
                        f[6] = util_claim[a] / top_claim if top_claim > 0 else 0.0
                        f[7] = np.log1p(da) / 5.0
                        cheb = 1 << 20
                        for j in range(n):
                            if j != i and team[j, 0] >= 0:
                                dd = max(abs(team[j, 0] - r), abs(team[j, 1] - c))
                                if dd < cheb:
                                    cheb = dd
                        f[8] = max(0.0, 1.0 - cheb / k)
                        if a != 0:  # the share of the two gust turns that are invalid
                            bad = 0.0
                            for g in range(2):
                                if not mask[e, i, gusts[a, g]]:
                                    bad += 1.0
                            f[9] = 0.5 * bad
                        f[10] = 1.0 if a == 0 else 0.0
                        f[11] = total / max(1.0, scalars[e, i, 0])
                        for s in range(1, 5):
                            f[11 + s] = scalars[e, i, s]


def action_features(env, mask: np.ndarray | None = None) -> np.ndarray:
    """(E, n, 9, NUM_FEATURES) float32: every agent's per-action features (module doc).

    Rows of inactive agents and of masked actions are zero. mask: `env.action_mask()` of
    this step where the caller already has it (it is a quarter of the time outside the
    kernel).
    """
    cfg = env.config
    e, n = env.num_envs, env.n
    known = env.knowledge_map(shared=True)  # no delay: (E, 1, H, W), the kernel's view 0
    needed = env.needed_map()
    blocked = env.blocked_map()
    area = env.instances.area
    live = env.active & ~env.done[:, None]
    pos = env.pos.astype(np.int64)
    traversable = None
    if cfg.comm_delay > 0:  # each agent's map of where a teammate can move (as the kernel's)
        traversable = ~(blocked[:, None] & (known | ~needed[:, None] | ~area[:, None]))
    view_pos, view_live = believed_positions(env, traversable)
    view_live &= env.active[:, None, :]  # a loss is heard at once
    idx = np.arange(n)
    view_live[:, idx, idx] = live
    mask = env.action_mask() if mask is None else mask
    scalars = np.empty((e, n, 5), np.float32)
    scalars[..., 0] = np.maximum(env.needed_total, 1)[:, None]
    scalars[..., 1] = cfg.wind
    scalars[..., 2] = cfg.comm_delay / 5.0
    scalars[..., 3] = (live.sum(axis=1) / n)[:, None]
    scalars[..., 4] = env.t / cfg.max_steps
    out = np.zeros((e, n, 9, NUM_FEATURES), np.float32)
    _fill(
        np.ascontiguousarray(known),
        np.ascontiguousarray(needed),
        np.ascontiguousarray(blocked),
        np.ascontiguousarray(area),
        pos,
        view_pos,
        view_live,
        live,
        env.sensor_k,
        DELTAS,
        _VALID_MOVES,
        mask,
        scalars,
        cfg.comm_delay == 0,
        WIND_NEIGHBOURS,
        0.5 * cfg.wind,
        WIND_RISK_WEIGHT,
        ISOLATION_BONUS * bonus_applies(env.sensor_k, area.sum(axis=(1, 2)), cfg.wind),
        max(1, min(e, numba.get_num_threads())),
        out,
    )
    return out
