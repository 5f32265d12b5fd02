"""The per-action planner features (`uavcover.env.features`)."""

from __future__ import annotations

import numpy as np
import pytest

from uavcover.env.config import TaskConfig
from uavcover.env.core import CoverageEnv
from uavcover.env.features import FEATURES, NUM_FEATURES, action_features
from uavcover.planners.frontier import frontier_plus

ASSIGNED = FEATURES.index("assigned")


def test_shape_and_zeros_where_nothing_can_be_done() -> None:
    env = CoverageEnv(TaskConfig(size=(10, 14), agents=4, sensors=(3, 5, 5, 7)), 6)
    env.reset(11)
    env.active[0, 1] = False  # a dropped agent has no features
    f = action_features(env)
    assert f.shape == (6, 4, 9, NUM_FEATURES) and f.dtype == np.float32
    assert not f[0, 1].any()
    mask = env.action_mask()
    assert not f[~mask].any()
    assert np.isfinite(f).all()
    # the size does not depend on the grid or the team
    other = CoverageEnv(TaskConfig(size=8, agents=1), 2)
    other.reset(0)
    assert action_features(other).shape[-1] == NUM_FEATURES


@pytest.mark.parametrize(("delay", "wind"), [(0, 0.0), (2, 0.0), (0, 0.2)])
def test_assigned_moves_are_what_frontier_decides(delay: int, wind: float) -> None:
    """The `assigned` feature reproduces frontier's coordinated assignment: frontier's own
    move is one of the assigned moves in (nearly) every state of its episodes; under wind
    by the same wind-priced way to the target, under delay with the teammates where the
    agent believes they are now (`env.belief`); the assignment is frontier-plus's, whose
    gains count isolated cells more (`env.isolation`)."""
    env = CoverageEnv(TaskConfig(collision="deactivate", comm_delay=delay, wind=wind), 32)
    env.reset(4321)
    planner = frontier_plus()
    planner.reset(env)
    agree = total = 0
    for _ in range(10):
        f = action_features(env)
        actions = planner(env)
        live = env.active & ~env.done[:, None]
        e_idx, i_idx = np.nonzero(live)
        agree += int((f[e_idx, i_idx, actions[e_idx, i_idx], ASSIGNED] > 0.5).sum())
        total += len(e_idx)
        env.step(actions)
    assert total > 500
    assert agree / total >= 0.98, (agree, total)


def test_features_see_only_the_agents_knowledge() -> None:
    """An obstacle nobody has sensed does not change any feature: the hidden map stays
    hidden (unknown cells are assumed free)."""
    task = TaskConfig(size=16, agents=2, obstacle_density=0.0)
    a = CoverageEnv(task, 1)
    a.reset(5)
    base = action_features(a)
    known = a.knowledge_map()[0, 0]
    near = np.zeros_like(known)
    for r, c in a.pos[0]:
        near[max(r - 1, 0) : r + 2, max(c - 1, 0) : c + 2] = True
    r, c = np.argwhere(~known & ~near)[0]
    b = CoverageEnv(task, 1)
    b.reset(5)
    grid = b.code.reshape(1, b.hp, b.wp)
    grid[0, r + b.pad, c + b.pad] |= 4  # blocked, still unseen
    assert np.array_equal(action_features(b), base)


def test_wind_priced_search_near_the_agent_is_exact_there() -> None:
    """`kernels.risk_near` (Dijkstra that stops once the agent's 3 x 3 block is settled)
    gives the full search's (`risk_plane`) costs on that block."""
    from uavcover.env.actions import DELTAS, WIND_NEIGHBOURS
    from uavcover.env.kernels import risk_near, risk_plane

    rng = np.random.default_rng(3)
    h, w = 20, 17
    full = np.empty((h, w))
    near = np.empty((h, w))
    settled = np.empty((h, w), dtype=bool)
    queue = np.empty(h * w + 1, dtype=np.int64)
    inq = np.empty(h * w, dtype=bool)
    checked = 0
    for _ in range(40):
        free = rng.random((h, w)) > 0.2
        sr, sc, ar, ac = (int(v) for v in rng.integers(0, [h, w, h, w]))
        free[sr, sc] = True
        src = np.zeros((h, w), dtype=bool)
        src[sr, sc] = True
        risk_plane(free, src, full, queue, inq, DELTAS, WIND_NEIGHBOURS, 0.1, 40.0)
        risk_near(free, sr, sc, ar, ac, near, settled, DELTAS, WIND_NEIGHBOURS, 0.1, 40.0)
        block = (slice(max(ar - 1, 0), ar + 2), slice(max(ac - 1, 0), ac + 2))
        np.testing.assert_allclose(near[block][free[block]], full[block][free[block]])
        checked += int(np.isfinite(full[block]).sum())
    assert checked > 100


def _reference_first_moves(trav: np.ndarray, start: tuple[int, int]):
    """Plain BFS: dist to every cell and, per cell, the set of first moves that start a
    shortest path there (the env's moves: no corner cutting)."""
    from collections import deque

    from uavcover.env.actions import DELTAS

    h, w = trav.shape
    dist = np.full((h, w), -1)
    dist[start] = 0
    order, queue = [], deque([start])
    while queue:
        r, c = queue.popleft()
        order.append((r, c))
        for dr, dc in DELTAS[1:]:
            rr, cc = r + dr, c + dc
            if not (0 <= rr < h and 0 <= cc < w) or not trav[rr, cc] or dist[rr, cc] >= 0:
                continue
            if dr and dc and not (trav[rr, c] and trav[r, cc]):
                continue
            dist[rr, cc] = dist[r, c] + 1
            queue.append((rr, cc))
    first = np.zeros((h, w), np.int64)
    for r, c in order[1:]:  # in BFS order, so every predecessor is done
        for a, (dr, dc) in enumerate(DELTAS[1:], start=1):
            pr, pc = r - dr, c - dc  # a predecessor reaching (r, c) by move a
            if not (0 <= pr < h and 0 <= pc < w) or dist[pr, pc] != dist[r, c] - 1:
                continue
            if (pr, pc) != start and not trav[pr, pc]:
                continue
            if dr and dc and not (trav[pr + dr, pc] and trav[pr, pc + dc]):
                continue
            first[r, c] |= (1 << a) if (pr, pc) == start else first[pr, pc]
    return dist, first


@pytest.mark.parametrize("shape", [(16, 16), (7, 12), (1, 5)])
def test_first_moves_bfs_matches_a_plain_bfs(shape: tuple[int, int]) -> None:
    """The kernel's BFS over the valid-move bit sets (`_move_bits`) gives a plain BFS's
    distances and first moves, and its Voronoi split of two agents is the nearest one
    (ties to the first)."""
    from uavcover.env.actions import DELTAS
    from uavcover.env.features import (
        _UNREACHED,
        _VALID_MOVES,
        _first_moves,
        _move_bits,
        _pad_traversable,
    )

    h, w = shape
    rng = np.random.default_rng(3)
    tp = np.empty((h + 2) * (w + 2), bool)
    moves = np.empty(h * w, np.int32)
    offsets = DELTAS[:, 0] * w + DELTAS[:, 1]
    queue = np.empty(h * w + 16, np.int64)
    dist, first = np.empty((2, h * w), np.int32), np.empty((2, h * w), np.int32)
    for _ in range(20):
        trav = rng.random((h, w)) > 0.25
        starts = [(int(rng.integers(h)), int(rng.integers(w))) for _ in range(2)]
        _pad_traversable(trav, tp)
        _move_bits(tp, h, w, _VALID_MOVES, moves)
        nearest = np.full(h * w, _UNREACHED, np.int32)
        owner = np.full(h * w, -1, np.int32)
        for j, (r, c) in enumerate(starts):  # a start may be a blocked cell
            _first_moves(moves, offsets, r * w + c, j, queue, dist[j], first[j], nearest, owner)
            ref_dist, ref_first = _reference_first_moves(trav, (r, c))
            got = dist[j].reshape(h, w)
            np.testing.assert_array_equal(np.where(got == _UNREACHED, -1, got), ref_dist)
            np.testing.assert_array_equal(first[j].reshape(h, w), ref_first)
        reached = dist.min(axis=0) < _UNREACHED
        np.testing.assert_array_equal(owner, np.where(reached, dist.argmin(axis=0), -1))


def test_frontier_bfs_over_move_bits_is_bfs_plane() -> None:
    """`_bfs_moves` (multi-source, over the valid-move bit sets) is `kernels.bfs_plane`,
    and where it stops early, on the cells it had to reach."""
    from uavcover.env.actions import DELTAS
    from uavcover.env.features import (
        _UNREACHED,
        _VALID_MOVES,
        _bfs_moves,
        _move_bits,
        _pad_traversable,
    )
    from uavcover.env.kernels import bfs_plane

    rng = np.random.default_rng(5)
    for h, w in [(16, 16), (9, 23), (1, 6)]:
        tp = np.empty((h + 2) * (w + 2), bool)
        moves = np.empty(h * w, np.int32)
        queue = np.empty(h * w + 16, np.int64)
        dist, ref = np.empty(h * w, np.int32), np.empty((h, w), np.int32)
        for _ in range(20):
            trav = rng.random((h, w)) > 0.3
            sources = rng.random((h, w)) < 0.05  # some on blocked cells: they still start
            _pad_traversable(trav, tp)
            _move_bits(tp, h, w, _VALID_MOVES, moves)
            cells = np.flatnonzero(sources)
            offsets = DELTAS[:, 0] * w + DELTAS[:, 1]
            none = np.zeros(h * w, bool)
            _bfs_moves(moves, offsets, cells, len(cells), dist, queue, none, -1)
            bfs_plane(trav, sources, ref, queue)
            np.testing.assert_array_equal(dist.reshape(h, w), ref)
            need = (rng.random(h * w) < 0.1) & (ref.ravel() < _UNREACHED)
            _bfs_moves(moves, offsets, cells, len(cells), dist, queue, need, int(need.sum()))
            np.testing.assert_array_equal(dist[need], ref.ravel()[need])
