"""The teammate view: where the other active agents are, in the near and far fields' frames."""

from __future__ import annotations

import numpy as np

from uavcover.env import CoverageEnv, TaskConfig
from uavcover.env.instances import MapSpec
from uavcover.env.observe import far_field_bins
from uavcover.env.teammates import teammate_dim, teammate_view


def _env(starts: list[tuple[int, int]], **task) -> CoverageEnv:
    cfg = TaskConfig(size=16, agents=len(starts), obstacle_density=0.0, **task)
    env = CoverageEnv(cfg, 1, MapSpec(starts=np.array(starts)))
    env.reset(0)
    return env


def _reference(env: CoverageEnv, positions: np.ndarray, live: np.ndarray) -> np.ndarray:
    """Loop version: near window and far bins by definition."""
    cfg = env.config
    j, m, h, w = cfg.near_field, cfg.far_field, env.h, env.w
    bins, _ = far_field_bins(h, w, m)
    out = np.zeros((env.n, teammate_dim(j, m)), np.float32)
    for i in range(env.n):
        r, c = env.pos[0, i]
        for q in range(env.n):
            if q == i or not live[q]:
                continue
            dr, dc = positions[q, 0] - r, positions[q, 1] - c
            if abs(dr) <= j // 2 and abs(dc) <= j // 2:
                out[i, (dr + j // 2) * j + dc + j // 2] = 1
            for a in range(m):
                for b in range(m):
                    if bins[0, a] <= dr + h < bins[1, a] and bins[2, b] <= dc + w < bins[3, b]:
                        out[i, j * j + a * m + b] = 1
    return out


def test_view_matches_the_loop_reference() -> None:
    env = _env([(0, 5), (8, 8), (13, 3), (15, 15)])
    view = teammate_view(env)
    assert view.shape == (1, 4, teammate_dim(11, 8))
    np.testing.assert_array_equal(view[0], _reference(env, env.pos[0], env.active[0]))
    # agent 1 at (8, 8) sees agent 2 at (13, 3) in its near field at offset (+5, -5)
    assert view[0, 1, (5 + 5) * 11 + (-5 + 5)] == 1
    # nobody sees itself: agent 0's own cell (the near field's centre) is empty
    assert view[0, 0, 5 * 11 + 5] == 0


def test_view_changes_with_moves_and_forgets_inactive_teammates() -> None:
    env = _env([(4, 4), (4, 6), (10, 10)])
    env.step(np.array([[3, 0, 0]]))  # agent 0 moves (action 3); the others stay
    np.testing.assert_array_equal(teammate_view(env)[0], _reference(env, env.pos[0], env.active[0]))
    env.active[0, 2] = False
    view = teammate_view(env)[0]
    np.testing.assert_array_equal(view, _reference(env, env.pos[0], env.active[0]))
    assert view[2].sum() > 0  # the inactive agent still sees its teammates (the view is theirs)


def test_under_delay_teammates_are_where_they_were_d_steps_ago() -> None:
    env = _env([(4, 4), (4, 8)], comm_delay=2)
    start = env.pos[0].copy()
    for _ in range(2):
        env.step(np.array([[0, 3]]))
    assert not np.array_equal(env.pos[0], start)
    view = teammate_view(env)[0]
    past = env.trail[0, env.t - 2].astype(np.int64)
    np.testing.assert_array_equal(view, _reference(env, past, env.active[0]))
