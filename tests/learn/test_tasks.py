"""The generalist's randomized training tasks (`learn/tasks.py`)."""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from uavcover.env import CoverageEnv
from uavcover.env.config import RewardWeights
from uavcover.learn.tasks import area_mask, draw_task, edge_starts


def test_tilted_quadrilateral_is_one_convex_blob_inside_the_grid() -> None:
    for seed in range(50):
        area = area_mask("polygon", 25, 29, np.random.default_rng(seed))
        assert area is not None and 16 <= area.sum() < area.size
        _, parts = ndimage.label(area, structure=np.ones((3, 3)))
        assert parts == 1
        # convex: every row and column of the area is one run of cells
        for line in list(area) + list(area.T):
            idx = np.nonzero(line)[0]
            assert len(idx) == 0 or idx[-1] - idx[0] + 1 == len(idx)


def test_edge_starts_are_side_by_side_area_cells() -> None:
    for seed in range(50):
        rng = np.random.default_rng(seed)
        area = area_mask("polygon", 30, 30, rng)
        starts = edge_starts(area, 30, 30, 5, rng)
        assert len({tuple(s) for s in starts}) == 5
        assert area[starts[:, 0], starts[:, 1]].all()
        assert np.abs(starts - starts[0]).max() <= 2  # five cells within a 5 x 5 block
        # at the edge: the first cell has a neighbour outside the area (or the grid)
        r, c = starts[0]
        window = np.pad(area, 1)[r : r + 3, c : c + 3]
        assert not window.all()


def test_draws_follow_the_seed_and_every_draw_can_be_played() -> None:
    rewards = RewardWeights()
    a = [draw_task(np.random.default_rng(7), rewards) for _ in range(2)]
    assert a[0].task == a[1].task and a[0].envs == a[1].envs
    rng = np.random.default_rng(11)
    kinds_with_starts = 0
    for i in range(60):
        drawn = draw_task(rng, rewards)
        kinds_with_starts += drawn.spec.starts is not None
        env = CoverageEnv(drawn.task, 2, drawn.spec)
        env.reset(i)
        assert (env.needed_total > 0).all()
    assert 10 < kinds_with_starts < 50  # about half the batches launch from one edge
