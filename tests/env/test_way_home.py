"""The way home: `TaskConfig.return_weight`, its reward, and the features that see it."""

from __future__ import annotations

import numpy as np
import pytest

from uavcover.env.config import RewardWeights, TaskConfig
from uavcover.env.core import CoverageEnv
from uavcover.env.features import FEATURES, NUM_BASE_FEATURES, action_features
from uavcover.env.instances import MapSpec
from uavcover.env.kernels import bfs_plane
from uavcover.errors import ConfigError

HOME = FEATURES.index("home")
FAR_HOME = FEATURES.index("far_home")
RET = FEATURES.index("ret")


def _bfs(free: np.ndarray, cell: tuple[int, int]) -> np.ndarray:
    src = np.zeros_like(free)
    src[cell] = True
    dist = np.empty(free.shape, np.int32)
    bfs_plane(free, src, dist, np.empty(free.size + 1, np.int64))
    return dist


def test_the_way_home_features_are_appended_and_zero_unless_the_task_counts_it() -> None:
    assert FEATURES[NUM_BASE_FEATURES:] == ("home", "far_home", "ret")
    env = CoverageEnv(TaskConfig(size=12, agents=2), 4)
    env.reset(3)
    for _ in range(3):
        env.step(np.ones((4, 2), np.int64))
    assert not action_features(env)[..., NUM_BASE_FEATURES:].any()


def test_home_features_follow_the_bfs_to_the_start_cell_on_the_known_map() -> None:
    """A wall nobody has seen is not on the agent's map (the way home goes through it);
    once sensed, the way home goes round it, as the env moves."""
    area = np.ones((12, 12), bool)
    obstacles = np.zeros((12, 12), bool)
    obstacles[6, :10] = True  # a wall with a gap at the east end
    spec = MapSpec(area=area, obstacles=obstacles, starts=np.array([[11, 0]]))
    task = TaskConfig(size=12, agents=1, sensors=(3,), return_weight=0.5)
    env = CoverageEnv(task, 1, map_spec=spec)
    env.reset(0)
    mask = env.action_mask()
    # walk north along the west edge to just below the wall: it is next to the agent now
    for _ in range(4):
        env.step(np.array([[1]]))  # action 1 is north (row - 1)
    assert tuple(env.pos[0, 0]) == (7, 0)
    f = action_features(env)
    mask = env.action_mask()
    known = env.knowledge_map()[0, 0] | ~env.needed_map()[0]
    trav = ~(env.blocked_map()[0] & known)
    for r, c in np.argwhere(env.blocked_map()[0]):
        if max(abs(r - 7), abs(c - 0)) <= 1:
            trav[r, c] = False  # next to the agent: its mask knows
    dist = _bfs(trav, (11, 0))
    here = dist[7, 0]
    from uavcover.env.actions import DELTAS

    for a in range(9):
        if not mask[0, 0, a]:
            assert not f[0, 0, a].any()
            continue
        r, c = np.array([7, 0]) + DELTAS[a]
        assert f[0, 0, a, HOME] == pytest.approx(0.5 * np.clip(dist[r, c] - here, -1, 1))
        assert f[0, 0, a, FAR_HOME] == pytest.approx(0.5 * np.log1p(dist[r, c]) / 5, rel=1e-6)
        assert f[0, 0, a, RET] == pytest.approx(0.5)
    # the true way home from beyond the wall goes round by the gap
    assert env.home_dist is not None
    assert env.home_dist[0, 0, 5, 0] == _bfs(area & ~obstacles, (11, 0))[5, 0] > 6


def test_covering_the_area_charges_the_longest_way_home_as_steps() -> None:
    rewards = RewardWeights(step_cost=0.05)
    base = TaskConfig(
        size=8, agents=2, sensors=(3, 3), obstacle_density=0.0, collision="stop", rewards=rewards
    )
    rng = np.random.default_rng(0)
    charged = 0
    envs = {w: CoverageEnv(base.with_(return_weight=w), 3) for w in (0.0, 2.0)}
    for env in envs.values():
        env.reset(7)
    while not envs[0.0].done.all():
        mask = envs[0.0].action_mask()
        a = np.array([[rng.choice(np.flatnonzero(m)) for m in row] for row in mask])
        before = {w: env.done.copy() for w, env in envs.items()}
        out = {w: env.step(a).rewards.copy() for w, env in envs.items()}
        finished = envs[0.0].done & ~before[0.0] & (envs[0.0].remaining == 0)
        way = envs[2.0].way_home()
        expected = out[0.0] - (0.05 * 2.0 * way * finished)[:, None] * envs[0.0].active
        np.testing.assert_allclose(out[2.0], expected, atol=1e-6)
        if finished.any():
            e = int(np.flatnonzero(finished)[0])
            free = envs[2.0].instances.area[e] & ~envs[2.0].instances.obstacles[e]
            longest = max(
                _bfs(free, tuple(envs[2.0].instances.starts[e, i]))[tuple(envs[2.0].pos[e, i])]
                for i in range(2)
                if envs[2.0].active[e, i]
            )
            assert way[e] == longest
            charged += int((way * finished).astype(bool).sum())
    assert charged >= 1
    with pytest.raises(ConfigError, match="above 0"):
        envs[0.0].way_home()


def test_return_weight_is_checked() -> None:
    with pytest.raises(ConfigError, match="return_weight"):
        TaskConfig(return_weight=-1.0)
