"""Rollouts to the end of every episode, episode metrics, and pictures of an episode."""

from __future__ import annotations

import numpy as np

from uavcover.env import CoverageEnv, MapSpec, TaskConfig
from uavcover.env.render import render_rgb, save_png
from uavcover.env.rollout import run_episodes


def _sweep_east(env: CoverageEnv) -> np.ndarray:
    return np.full((env.num_envs, env.n), 3)  # everyone flies east


def test_run_episodes_metrics_and_paths() -> None:
    cfg = TaskConfig(size=(3, 10), agents=1, sensors=(3,), obstacle_density=0.0, max_steps=20)
    env = CoverageEnv(cfg, 2, MapSpec(starts=np.array([[1, 0]])))
    ep = run_episodes(env, _sweep_east, seeds=0)
    assert ep.completed.all() and np.all(ep.completion_time == 8)
    assert np.all(ep.coverage == 1.0)
    assert np.all(ep.end_step == 8)
    assert np.allclose(ep.path_length[:, 0], 8)
    assert np.all(ep.collisions == 0) and np.all(ep.dropouts == 0)
    path = ep.paths(0)[0]
    assert path.tolist() == [[1, c] for c in range(9)]
    assert ep.coverage_curve.shape == (2, 9)
    assert np.all(np.diff(ep.coverage_curve, axis=1) >= 0)


def test_unfinished_episode_counts_as_timeout() -> None:
    cfg = TaskConfig(size=12, agents=1, sensors=(3,), obstacle_density=0.0, max_steps=5)
    env = CoverageEnv(cfg, 1, MapSpec(starts=np.array([[6, 0]])))
    ep = run_episodes(env, lambda e: np.zeros((1, 1), dtype=int), seeds=0)
    assert not ep.completed[0] and ep.completion_time[0] == 5 and ep.coverage[0] < 1


def test_render_rgb_and_png(tmp_path) -> None:
    cfg = TaskConfig(size=(8, 10), agents=2, sensors=(3, 5))
    env = CoverageEnv(cfg, 1)
    env.reset(0)
    rng = np.random.default_rng(0)
    for _ in range(5):
        env.step(rng.integers(0, 9, (1, 2)))
    img = render_rgb(env, 0, cell_px=10)
    assert img.shape == (80, 100, 3) and img.dtype == np.uint8
    obstacle = np.argwhere(env.instances.obstacles[0])
    if len(obstacle):
        r, c = obstacle[0]
        assert tuple(img[r * 10 + 1, c * 10 + 1]) == (60, 60, 60)
    path = save_png(env, tmp_path / "paths.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_mark_seen_adds_outside_coverage_and_refreshes_observations() -> None:
    cfg = TaskConfig(size=(3, 10), agents=1, sensors=(3,), obstacle_density=0.0, max_steps=20)
    env = CoverageEnv(cfg, 1, MapSpec(starts=np.array([[1, 0]])))
    env.reset(0)
    seen = np.zeros((1, 3, 10), dtype=bool)
    seen[0, :, 5:] = True
    env.mark_seen(seen, last_action=np.array([[3]]))
    assert env.remaining[0] == 30 - 6 - 15 and not env.done[0]
    assert env.seen_map()[0, :, 5:].all() and env.last_action[0, 0] == 3
    assert env.obs[3][0, 0, -9:].argmax() == 3  # observation refreshed
    env.mark_seen(np.ones((1, 3, 10), dtype=bool))
    assert env.remaining[0] == 0 and env.done[0]
