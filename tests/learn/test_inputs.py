"""The critic's pooled state: bin means of the state maps, whatever the grid."""

from __future__ import annotations

import numpy as np
import pytest

from uavcover.env import CoverageEnv
from uavcover.env.config import TaskConfig
from uavcover.env.observe import adaptive_bins
from uavcover.learn.inputs import pooled_state


@pytest.mark.parametrize("size", [(16, 16), (12, 20), (37, 9)])
def test_pooled_state_is_the_mean_of_each_bin(size: tuple[int, int]) -> None:
    env = CoverageEnv(TaskConfig(size=list(size), agents=2, sensors=(3, 5), max_steps=30), 5)
    env.reset(4)
    rng = np.random.default_rng(0)
    for _ in range(6):  # some coverage, so that the maps are not uniform
        mask = env.action_mask()
        env.step(np.array([[rng.choice(np.flatnonzero(m)) for m in row] for row in mask]))
    h, w = size
    maps = env.state()[:, :-1].reshape(env.num_envs, 3, h, w)
    r0, r1 = adaptive_bins(h, 8)
    c0, c1 = adaptive_bins(w, 8)
    want = np.array(
        [
            [
                maps[e, g, r0[i] : r1[i], c0[j] : c1[j]].mean()
                for g in range(3)
                for i in range(8)
                for j in range(8)
            ]
            for e in range(env.num_envs)
        ]
    )
    got = pooled_state(env)
    assert got.shape == (env.num_envs, 3 * 64 + 3)
    np.testing.assert_allclose(got[:, :192], want, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(got[:, -2], env.remaining / np.maximum(env.needed_total, 1))
    np.testing.assert_allclose(got[:, -1], env.active.sum(axis=1) / env.n)
    rows = np.array([3, 0])  # only some environments, in the order asked
    np.testing.assert_array_equal(pooled_state(env, rows=rows), got[rows])
