"""The way home over free cells: shortest, legal under the env's move rule, None if cut off."""

from __future__ import annotations

import itertools

import numpy as np

from uavcover.mission.route import free_path


def _legal(free: np.ndarray, path: np.ndarray) -> bool:
    for (r0, c0), (r1, c1) in itertools.pairwise(path):
        dr, dc = r1 - r0, c1 - c0
        if max(abs(dr), abs(dc)) != 1 or not free[r1, c1]:
            return False
        if dr and dc and not (free[r0 + dr, c0] and free[r0, c0 + dc]):
            return False  # a diagonal that cuts a blocked corner
    return True


def test_the_way_round_a_wall_is_shortest_and_cuts_no_corner() -> None:
    free = np.ones((6, 6), dtype=bool)
    free[0:5, 3] = False  # a wall with a gap at the bottom
    path = free_path(free, (0, 0), (0, 5))
    assert path is not None and _legal(free, path)
    assert tuple(path[0]) == (0, 0) and tuple(path[-1]) == (0, 5)
    # down to (5, 2) (5 moves: no diagonal into (5, 3) past the wall's end at (4, 3)), under
    # the wall to (5, 4) (2), diagonally to (4, 5) and up to (0, 5) (5): 12 moves
    assert len(path) - 1 == 12


def test_a_cut_off_goal_has_no_way_and_the_start_is_its_own_way() -> None:
    free = np.ones((4, 4), dtype=bool)
    free[:, 2] = False
    assert free_path(free, (0, 0), (0, 3)) is None
    assert free_path(free, (1, 1), (1, 1)).tolist() == [[1, 1]]
