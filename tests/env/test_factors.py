"""The paper's environmental factors, checked statistically on seeded runs, and seeding."""

from __future__ import annotations

import numpy as np
import pytest

from uavcover.env import CoverageEnv, MapSpec, TaskConfig
from uavcover.env.actions import DELTAS, WIND_NEIGHBOURS


def _open_map(size=24):
    return TaskConfig(size=size, obstacle_density=0.0, collision="stop", max_steps=60)


def test_wind_replaces_moves_by_their_neighbours_with_probability_p() -> None:
    p = 0.3
    cfg = _open_map().with_(wind=p, sensors=(3, 3, 3))
    env = CoverageEnv(cfg, 200)
    env.reset(0)
    rng = np.random.default_rng(0)
    same = turned = other = 0
    for _ in range(20):
        a = rng.integers(1, 9, (200, 3))
        before = env.pos.copy()
        env.step(a)
        moved = env.pos - before
        ok = env.collisions == 0  # only steps without any collision so far
        for e, i in zip(*np.nonzero(ok & np.any(moved != 0, axis=2)), strict=True):
            d = tuple(moved[e, i])
            if d == tuple(DELTAS[a[e, i]]):
                same += 1
            elif d in {tuple(DELTAS[x]) for x in WIND_NEIGHBOURS[a[e, i]]}:
                turned += 1
            else:
                other += 1
    assert other == 0
    frac = turned / (same + turned)
    assert abs(frac - p) < 0.03, frac


def test_no_wind_means_no_replacement_and_stay_is_never_blown() -> None:
    env = CoverageEnv(_open_map().with_(wind=1.0), 50)
    env.reset(0)
    before = env.pos.copy()
    env.step(np.zeros((50, 3), dtype=int))
    np.testing.assert_array_equal(env.pos, before)


def test_dropout_probability_and_minimum_team() -> None:
    p = 0.05
    cfg = _open_map().with_(agents=6, sensors=(3,) * 6, dropout_prob=p, min_agents=2)
    env = CoverageEnv(cfg, 400)
    env.reset(0)
    drops = exposure = 0
    for _ in range(10):
        active_before = env.active.sum(axis=1)
        env.step(np.zeros((400, 6), dtype=int))
        free = active_before > 3  # well above min_agents: the cap cannot bind
        drops += (active_before - env.active.sum(axis=1))[free].sum()
        exposure += active_before[free].sum()
        assert env.active.sum(axis=1).min() >= 2
    assert abs(drops / exposure - p) < 0.01
    for _ in range(50):
        env.step(np.zeros((400, 6), dtype=int))
    assert env.active.sum(axis=1).min() == 2  # dropout stops at the minimum team


@pytest.mark.parametrize("n_drop", [1, 2])
def test_drop_n_agents_at_random_times(n_drop: int) -> None:
    cfg = _open_map().with_(drop_agents=n_drop, drop_window=8, max_steps=20)
    env = CoverageEnv(cfg, 100)
    env.reset(0)
    times = []
    for t in range(1, 12):
        before = env.active.copy()
        env.step(np.zeros((100, 3), dtype=int))
        times += [t] * int((before & ~env.active).sum())
    assert np.all(env.dropped.sum(axis=1) == n_drop)
    assert min(times) >= 1 and max(times) <= 8
    assert len(set(times)) > 4  # spread over the window
    assert np.all(env.active.sum(axis=1) == 3 - n_drop)


def test_dropped_agents_stop_acting_and_sensing() -> None:
    cfg = TaskConfig(
        size=12,
        agents=2,
        sensors=(3, 3),
        obstacle_density=0.0,
        drop_agents=1,
        drop_window=1,
        collision="stop",
    )
    env = CoverageEnv(cfg, 1, MapSpec(starts=np.array([[0, 0], [11, 11]])))
    env.reset(0)
    env.step(np.array([[3, 7]]))
    gone = int(np.flatnonzero(~env.active[0])[0])
    where = env.pos[0, gone].copy()
    env.step(np.array([[3, 7]]))
    np.testing.assert_array_equal(env.pos[0, gone], where)


@pytest.mark.parametrize("d", [1, 3])
def test_comm_delay_teammates_footprints_arrive_d_steps_late(d: int) -> None:
    cfg = TaskConfig(
        size=(5, 30), agents=2, sensors=(3, 3), obstacle_density=0.0, collision="stop", comm_delay=d
    )
    env = CoverageEnv(cfg, 1, MapSpec(starts=np.array([[2, 1], [2, 28]])))
    env.reset(0)
    start_b = np.zeros((5, 30), dtype=bool)
    start_b[1:4, 27:30] = True
    for t in range(0, d + 2):
        know_a = env.knowledge_map()[0, 0]
        own_a = np.zeros((5, 30), dtype=bool)
        own_a[1:4, 0 : 3 + t] = True  # agent a walks east one cell a step
        assert np.all(know_a[own_a])  # its own sensing is immediate
        # agent b's start footprint reaches a exactly d steps later
        assert bool(know_a[start_b].all()) == (t >= d), t
        env.step(np.array([[3, 0]]))
    # the team's true coverage has no delay
    assert env.seen_map()[0][start_b].all()


def test_area_change_policy_inputs_keep_their_size() -> None:
    dims = set()
    for size in (16, 20, 24, 32):
        env = CoverageEnv(TaskConfig(size=size), 2)
        out = env.reset(0)
        dims.add(out.obs[7].shape[-1])
    assert dims == {7 * 7 + 11 * 11 + 8 * 8 + 9}


def _run(cfg, seeds, steps=25, policy_seed=0):
    env = CoverageEnv(cfg, len(seeds))
    out = env.reset(np.array(seeds))
    obs = [out.obs[7].copy()]
    rewards = []
    rng = np.random.default_rng(policy_seed)
    actions = rng.integers(0, 9, (steps, 64, cfg.agents))
    for t in range(steps):
        out = env.step(actions[t, np.array(seeds) % 64])
        obs.append(out.obs[7].copy())
        rewards.append(out.rewards.copy())
    return env, np.stack(obs, 1), np.stack(rewards, 1)


FACTORS = TaskConfig(wind=0.3, dropout_prob=0.05, comm_delay=2, drop_agents=1, collision="stop")


def test_batched_equals_single_env_for_the_same_seeds() -> None:
    seeds = [3, 17, 40, 41, 63]
    batch, obs_b, rew_b = _run(FACTORS, seeds)
    for j, s in enumerate(seeds):
        single, obs_s, rew_s = _run(FACTORS, [s])
        np.testing.assert_array_equal(obs_b[j], obs_s[0])
        np.testing.assert_array_equal(rew_b[j], rew_s[0])
        np.testing.assert_array_equal(batch.trail[j], single.trail[0])
        np.testing.assert_array_equal(batch.instances.obstacles[j], single.instances.obstacles[0])


def test_same_seed_same_episode_different_seed_different_episode() -> None:
    _, obs1, rew1 = _run(FACTORS, [5, 6])
    _, obs2, rew2 = _run(FACTORS, [5, 6])
    np.testing.assert_array_equal(obs1, obs2)
    np.testing.assert_array_equal(rew1, rew2)
    _, obs3, _ = _run(FACTORS, [7, 8])
    assert not np.array_equal(obs1, obs3)


def test_pettingzoo_api_and_seed_tests() -> None:
    from pettingzoo.test import parallel_api_test, parallel_seed_test

    from uavcover.env import parallel_env

    parallel_api_test(parallel_env(sensors=[7, 7, 9]), num_cycles=300)
    parallel_api_test(
        parallel_env(size=10, agents=4, collision="stop", dropout_prob=0.1), num_cycles=300
    )
    parallel_seed_test(lambda: parallel_env(wind=0.2, dropout_prob=0.05, comm_delay=1))


def test_pettingzoo_multi_step_determinism_with_every_random_stream() -> None:
    # PettingZoo 1.27's parallel_seed_test compares only the first step after reset.
    from uavcover.env import parallel_env

    def episode(seed):
        env = parallel_env(
            wind=0.3, dropout_prob=0.05, comm_delay=2, drop_agents=1, collision="stop"
        )
        obs, _ = env.reset(seed=seed)
        rng = np.random.default_rng(1)
        out = [np.concatenate([obs[a] for a in sorted(obs)])]
        while env.agents:
            obs, rew, *_ = env.step({a: int(rng.integers(0, 9)) for a in env.agents})
            out.append(
                np.concatenate([obs[a] for a in sorted(obs)] + [np.array(sorted(rew.values()))])
            )
        return out

    a, b = episode(9), episode(9)
    assert len(a) == len(b) > 10
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)


def test_pettingzoo_agents_leave_when_inactive() -> None:
    from uavcover.env import parallel_env

    env = parallel_env(
        size=8,
        agents=2,
        sensors=[3, 3],
        obstacle_density=0.0,
        max_steps=50,
        map_spec=MapSpec(starts=np.array([[0, 0], [7, 7]])),
    )
    env.reset(seed=0)
    _, _, term, trunc, _ = env.step({"uav_0": 1, "uav_1": 0})  # uav_0 flies off the map
    assert term["uav_0"] and not term["uav_1"] and not trunc["uav_0"]
    assert env.agents == ["uav_1"]
    assert env.state().shape == (3 * 64 + 1,)
    img = env.core and __import__("uavcover.env.render", fromlist=["render_rgb"]).render_rgb(
        env.core
    )
    assert img.shape == (96, 96, 3)
