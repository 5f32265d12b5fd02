"""Observations: the spec's four parts, in [0, 1], of a length that depends only on k."""

from __future__ import annotations

import numpy as np
import pytest
from env_reference import reference_obs  # tests/env is on the path (pytest prepend mode)

from uavcover.env import CoverageEnv, TaskConfig, obs_dim


def _agent_obs(env, e, i):
    for g in env.groups:
        hits = np.flatnonzero(g.agents == i)
        if hits.size:
            return env.obs[g.k][e, hits[0]]
    raise AssertionError


@pytest.mark.parametrize(
    "config",
    [
        TaskConfig(),
        TaskConfig(size=(12, 21), agents=4, sensors=(3, 7, 9, 5), collision="stop"),
        TaskConfig(size=9, agents=2, sensors=(5, 13), far_field=5, near_field=7),
        TaskConfig(size=(3, 7), agents=2, sensors=(3, 1), collision="stop"),
        TaskConfig(size=16, comm_delay=2, collision="stop", sensors=(7, 7, 9)),
    ],
)
def test_observations_match_the_reference(config: TaskConfig) -> None:
    env = CoverageEnv(config, 3)
    env.reset(5)
    rng = np.random.default_rng(1)
    for step in range(8):
        know = env.knowledge_map()
        for e in range(env.num_envs):
            for i in range(env.n):
                got = _agent_obs(env, e, i)
                want = reference_obs(env, e, i, know[e, i])
                np.testing.assert_allclose(
                    got, want, atol=1e-6, err_msg=f"step {step} env {e} agent {i}"
                )
        env.step(rng.integers(0, 9, (env.num_envs, env.n)))


@pytest.mark.parametrize("size", [8, 16, 33])
@pytest.mark.parametrize("agents", [1, 3, 8])
def test_shape_depends_only_on_k_and_values_in_unit_interval(size: int, agents: int) -> None:
    sensors = tuple(7 if i % 2 == 0 else 9 for i in range(agents))
    env = CoverageEnv(TaskConfig(size=size, agents=agents, sensors=sensors, collision="stop"), 4)
    out = env.reset(0)
    rng = np.random.default_rng(0)
    for _ in range(10):
        for k, arr in out.obs.items():
            assert arr.shape[-1] == obs_dim(k) == k * k + 121 + 64 + 9
            assert arr.dtype == np.float32
            assert arr.min() >= 0.0 and arr.max() <= 1.0
        out = env.step(rng.integers(0, 9, (4, agents)))


def test_last_action_one_hot_and_terrain_centre_is_free() -> None:
    env = CoverageEnv(TaskConfig(collision="stop"), 2)
    env.reset(3)
    env.step(np.full((2, 3), 3))
    obs = env.obs[7]
    assert np.all(obs[..., -9:].sum(axis=-1) == 1)
    moved = env.last_action
    assert np.all(np.argmax(obs[..., -9:], axis=-1) == moved)
    assert np.all(obs[..., 49 // 2] == 0)  # an agent never stands on a blocked cell


def test_state_for_the_critic() -> None:
    env = CoverageEnv(TaskConfig(size=(10, 12)), 2)
    env.reset(0)
    s = env.state()
    assert s.shape == (2, env.state_dim) == (2, 3 * 120 + 1)
    assert s.min() >= 0 and s.max() <= 1
    assert np.all(s[:, 240:360].sum(axis=1) == 3)  # three agents on the position map
    np.testing.assert_array_equal(s[:, 120:240].reshape(2, 10, 12), env.blocked_map())


def test_far_field_equals_torch_adaptive_average_pooling() -> None:
    import torch

    env = CoverageEnv(TaskConfig(size=(10, 13), agents=2, sensors=(3, 5), far_field=6), 1)
    env.reset(2)
    env.step(np.array([[4, 5]]))
    done = env.knowledge_map()[0, 0].astype(np.float32)
    h, w = done.shape
    for i in range(2):
        r, c = env.pos[0, i]
        window = np.ones((2 * h, 2 * w), dtype=np.float32)  # off-map counts as done
        for y in range(2 * h):
            for x in range(2 * w):
                rr, cc = r - h + y, c - w + x
                if 0 <= rr < h and 0 <= cc < w:
                    window[y, x] = done[rr, cc]
        want = torch.nn.functional.adaptive_avg_pool2d(torch.from_numpy(window)[None], 6)[0].numpy()
        got = _agent_obs(env, 0, i)
        k = env.sensor_k[i]
        np.testing.assert_allclose(got[k * k + 121 : k * k + 121 + 36], want.ravel(), atol=1e-6)



def test_finished_episodes_keep_the_observation_a_full_refresh_gives() -> None:
    """A step refreshes only the episodes still playing; an episode that is over keeps
    its observation, which must be what observing it again would write."""
    cfg = TaskConfig(size=(8, 9), agents=3, sensors=(3, 5, 7), obstacle_density=0.15)
    env = CoverageEnv(cfg, 24)
    env.reset(5)
    rng = np.random.default_rng(1)
    finished_steps = 0
    while not env.done.all():
        mask = env.action_mask()
        # a random valid move per agent (the small grid ends episodes at different steps)
        scores = np.where(mask, rng.random(mask.shape), -1.0)
        env.step(scores.argmax(axis=-1))
        kept = {k: v.copy() for k, v in env.obs.items()}
        env._observe()  # every environment
        for k, v in kept.items():
            assert np.array_equal(v, env.obs[k])
        finished_steps += int((env.done & (env.completion_step < env.t)).sum())
    assert finished_steps > 0  # some steps did leave finished episodes as they were
