"""The BFS the planners steer by: compiled and numpy versions agree, and match the env."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from uavcover.planners.grid import UNREACHED, _bfs_numpy, bfs_distance, box_sum


@settings(max_examples=40, deadline=None)
@given(
    h=st.integers(2, 14),
    w=st.integers(2, 14),
    density=st.floats(0.0, 0.6),
    seed=st.integers(0, 2**16),
)
def test_compiled_bfs_matches_the_array_bfs(h, w, density, seed):
    rng = np.random.default_rng(seed)
    free = rng.random((3, h, w)) >= density
    src = rng.random((3, h, w)) > 0.95
    assert (bfs_distance(free, src) == _bfs_numpy(free, src)).all()


def test_bfs_has_no_corner_cutting():
    free = np.ones((1, 2, 2), dtype=bool)
    free[0, 0, 1] = False
    src = np.zeros_like(free)
    src[0, 0, 0] = True
    # (1, 1) is diagonal from (0, 0) but (0, 1) is blocked: two steps, via (1, 0)
    assert bfs_distance(free, src)[0, 1, 1] == 2
    free[0, 1, 0] = False
    assert bfs_distance(free, src)[0, 1, 1] == UNREACHED


def test_box_sum_counts_clipped_windows():
    m = np.ones((4, 5), dtype=bool)
    s = box_sum(m, 3)
    assert s[0, 0] == 4 and s[1, 1] == 9 and s[3, 4] == 4


def test_wind_priced_distance_is_bfs_without_wind_and_dearer_along_walls():
    from uavcover.planners.grid import risk_distance

    rng = np.random.default_rng(3)
    free = rng.random((4, 10, 12)) > 0.2
    src = np.zeros_like(free)
    src[:, 5, 6] = True
    free[:, 5, 6] = True
    steps = bfs_distance(free, src).astype(float)
    steps[steps >= UNREACHED] = np.inf
    assert np.array_equal(risk_distance(free, src, 0.0, 40.0), steps)
    windy = risk_distance(free, src, 0.2, 40.0)
    assert (windy[np.isfinite(steps)] >= steps[np.isfinite(steps)]).all()
    # the goal sits in the north-east corner: stepping east along the north edge risks a
    # gust off the map, so from its west neighbour the safe way (S, then NE) is cheaper
    open_map = np.ones((1, 3, 6), dtype=bool)
    goal = np.zeros_like(open_map)
    goal[0, 0, 5] = True
    d = risk_distance(open_map, goal, 0.2, 40.0)[0]
    assert d[0, 4] == 2.0 and d[1, 4] == 1.0
