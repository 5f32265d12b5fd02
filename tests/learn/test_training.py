"""Each algorithm learns something measurable on a tiny grid, and checkpoints round-trip."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
import torch

from uavcover.env import CoverageEnv
from uavcover.learn import emac, iac, iql
from uavcover.learn.common import EVAL_SEED, config_dict, load_checkpoint, save_checkpoint
from uavcover.learn.policy import LearnedPlanner
from uavcover.planners import get_planner, rollout

TINY = dict(
    size=8,
    agents=2,
    sensors=(3, 3),
    obstacle_density=0.0,
    max_steps=20,
    eval_every=10**9,
    eval_episodes=64,
)


def _random_coverage() -> float:
    task = emac.EmacConfig(**TINY).task().with_(collision="deactivate")
    ep = rollout(CoverageEnv(task, 64), get_planner("random", seed=0), seeds=EVAL_SEED)
    return float(ep.coverage.mean())


RUNS = {
    "emac": lambda: emac.train(emac.EmacConfig(episodes=2880, envs=16, seed=0, **TINY)),
    # emac-ppo's learning machinery on the observation alone (the per-action features make
    # even the untrained actor head for frontier: `test_feature_policy_learns`), 64 wide
    # as the observation-only policies are: at the recipe's 32 (which reads the features)
    # this run's coverage went from 0.665 to 0.612 in its 640 episodes, at 64 from 0.507
    # to 0.902
    "emac-ppo": lambda: emac.train(
        emac.EmacConfig.ppo(
            episodes=640,
            envs=32,
            seed=0,
            action_features=False,
            imitation_coef=0.0,
            pooled_critic=False,
            embed_dim=64,
            hidden=64,
            **TINY,
        )
    ),
    "iac": lambda: iac.train(iac.IacConfig(episodes=1920, envs=16, lr=1e-3, seed=0, **TINY)),
    "iac-ppo": lambda: iac.train(iac.IacConfig.ppo(episodes=640, envs=32, seed=0, **TINY)),
    "iql": lambda: iql.train(iql.IqlConfig(episodes=320, envs=32, seed=0, **TINY)),
}


@pytest.mark.parametrize("algo", list(RUNS))
def test_smoke_training_beats_random_and_the_untrained_policy(algo: str) -> None:
    result = RUNS[algo]()
    first, last = result.curve.rows[0], result.curve.rows[-1]
    # 20 steps cannot cover 8x8 with two 3x3 sensors wandering at random; coverage measures it
    assert last["eval_coverage"] > first["eval_coverage"] + 0.1, result.curve.rows
    assert last["eval_coverage"] > _random_coverage(), result.curve.rows
    assert result.agent_steps > 0 and result.episodes >= 320


def test_feature_policy_learns() -> None:
    """The shipped recipe (per-action features, imitation warm start, pooled critic): its
    greedy completion time falls well below the untrained actor's, with full coverage."""
    result = emac.train(emac.EmacConfig.ppo(episodes=640, envs=32, seed=0, **TINY))
    first, last = result.curve.rows[0], result.curve.rows[-1]
    assert last["eval_coverage"] == 1.0, result.curve.rows
    assert last["eval_completion"] < first["eval_completion"] - 1.0, result.curve.rows
    assert last["eval_coverage"] > _random_coverage(), result.curve.rows


@pytest.mark.parametrize("overlap", [False, True])
def test_training_is_seeded(overlap: bool) -> None:
    cfg = emac.EmacConfig.ppo(episodes=128, envs=32, seed=3, overlap=overlap, **TINY)
    a, b = emac.train(cfg), emac.train(cfg)
    actor_a, actor_b = a.networks["actor"], b.networks["actor"]
    for pa, pb in zip(actor_a.parameters(), actor_b.parameters(), strict=True):
        assert torch.equal(pa, pb)
    assert a.curve.rows[-1]["eval_coverage"] == b.curve.rows[-1]["eval_coverage"]


@pytest.mark.parametrize("overlap", [False, True])
def test_each_batch_is_played_by_the_parameters_it_should_be(monkeypatch, overlap: bool) -> None:
    """Without overlap batch b is played by the parameters its own update starts from; with
    overlap by those of the update before (one update of lag), and the collector never
    writes into the batch an update is reading."""
    played: list[list[torch.Tensor]] = []
    updated: list[list[torch.Tensor]] = []
    real_make_act, real_update = emac.make_act, emac._update

    def make_act(actor, *args):
        played.append([p.detach().clone() for p in actor.parameters()])
        return real_make_act(actor, *args)

    def update(actor, critic, optim, data, batch, *args):
        updated.append([p.detach().clone() for p in actor.parameters()])
        before = {k: v.copy() for k, v in batch.obs.items()}
        out = real_update(actor, critic, optim, data, batch, *args)
        for k, v in before.items():  # a collector sharing this storage would have changed it
            assert np.array_equal(v, batch.obs[k])
        return out

    monkeypatch.setattr(emac, "make_act", make_act)
    monkeypatch.setattr(emac, "_update", update)
    cfg = emac.EmacConfig.ppo(episodes=160, envs=32, seed=2, overlap=overlap, **TINY)
    emac.train(cfg)
    # make_act is also called for the greedy evaluations (first and last): 5 batches between
    played = played[1:-1]
    assert len(played) == len(updated) == 5
    lag = 1 if overlap else 0
    for b in range(5):
        source = updated[max(b - lag, 0)]
        assert all(torch.equal(p, q) for p, q in zip(played[b], source, strict=True)), b
    assert not all(torch.equal(p, q) for p, q in zip(updated[0], updated[1], strict=True))


def test_a_run_keeps_one_torch_thread_after_the_env_kernels_start() -> None:
    """numba's OpenMP start-up used to reset torch to every core (10-15 x slower small
    ops beside a busy core); `start_run` starts it first. A fresh process, since the pool
    starts once per process."""
    if (os.cpu_count() or 1) < 2:
        pytest.skip("one CPU: the thread count cannot change")
    code = (
        "import torch\n"
        "from uavcover.env import CoverageEnv\n"
        "from uavcover.env.features import action_features\n"
        "from uavcover.learn.common import start_run\n"
        "from uavcover.learn.emac import EmacConfig\n"
        "cfg = EmacConfig.ppo()\n"
        "start_run(cfg)\n"
        "torch.nn.Linear(300, 64)(torch.ones(2000, 300))\n"  # torch busy first, as in a run
        "env = CoverageEnv(cfg.task(), 4)\n"
        "env.reset(0)\n"
        "action_features(env)\n"
        "print(torch.get_num_threads())\n"
    )
    env = {k: v for k, v in os.environ.items() if k not in ("OMP_NUM_THREADS", "NUMBA_NUM_THREADS")}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "1", out.stdout + out.stderr


def test_checkpoint_round_trip_loads_with_weights_only(tmp_path) -> None:
    cfg = emac.EmacConfig.ppo(episodes=32, envs=32, seed=1, **TINY)
    res = emac.train(cfg)
    path = save_checkpoint(
        tmp_path / "p.pt",
        "emac-ppo",
        config_dict(cfg),
        cfg.task(),
        res.state(),
        {"note": "test"},
    )
    raw = torch.load(path, weights_only=True)  # no pickled code
    assert raw["algo"] == "emac-ppo" and raw["config"]["variant"] == "ppo"
    data = load_checkpoint(path)
    assert data["task"]["sensors"] == [3, 3]
    planner = LearnedPlanner(str(path))
    for name, p in planner.policy.net.state_dict().items():
        assert torch.equal(p, res.networks["actor"].state_dict()[name])
    env = CoverageEnv(cfg.task().with_(collision="deactivate"), 4)
    ep = rollout(env, planner, seeds=0)
    assert ep.coverage.min() > 0


def test_iac_and_iql_checkpoints_act(tmp_path) -> None:
    for algo, mod, cfg in [
        ("iac", iac, iac.IacConfig(episodes=32, envs=32, **TINY)),
        ("iql", iql, iql.IqlConfig(episodes=32, envs=32, **TINY)),
    ]:
        res = mod.train(cfg)
        path = save_checkpoint(
            tmp_path / f"{algo}.pt", algo, config_dict(cfg), cfg.task(), res.state(), {}
        )
        planner = LearnedPlanner(str(path), name=algo)
        env = CoverageEnv(cfg.task().with_(collision="deactivate"), 2)
        ep = rollout(env, planner, seeds=5)
        assert ep.trail.shape[2] == 2
        wrong = CoverageEnv(cfg.task().with_(agents=3, sensors=(3, 3, 3)), 1)
        wrong.reset(0)
        with pytest.raises(Exception, match="one network per agent"):
            planner.reset(wrong)


def test_bad_checkpoints_are_clear_errors(tmp_path) -> None:
    from uavcover.errors import ConfigError

    with pytest.raises(ConfigError, match="no checkpoint"):
        LearnedPlanner(str(tmp_path / "missing.pt"))
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"not a checkpoint")
    with pytest.raises(ConfigError, match="not a readable checkpoint"):
        LearnedPlanner(str(junk))
    with pytest.raises(ConfigError, match="no builtin policy"):
        LearnedPlanner("builtin:nope")


def test_sensor_adapter_crops_and_pads_the_terrain() -> None:
    from uavcover.learn.policy import adapt_sensor

    k, j, m = 5, 11, 8
    obs = np.arange(k * k + j * j + m * m + 9, dtype=np.float32)[None]
    small = adapt_sensor(obs, 5, 3)
    assert small.shape == (1, 9 + 121 + 64 + 9)
    assert small[0, :9].tolist() == [6, 7, 8, 11, 12, 13, 16, 17, 18]
    big = adapt_sensor(obs, 5, 7)
    assert big.shape == (1, 49 + 121 + 64 + 9)
    assert big[0, :7].tolist() == [0] * 7 and big[0, 8:13].tolist() == [0, 1, 2, 3, 4]
    np.testing.assert_array_equal(big[0, 49:], obs[0, 25:])
