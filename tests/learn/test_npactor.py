"""The numpy forward pass of EMAC's actor equals torch's, and a .npz policy plans alone."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from uavcover.env import CoverageEnv
from uavcover.env.config import TaskConfig
from uavcover.env.features import NUM_FEATURES
from uavcover.errors import ConfigError
from uavcover.learn import emac, networks, npactor
from uavcover.learn.common import config_dict, plain_data
from uavcover.learn.policy import LearnedPlanner
from uavcover.planners import rollout


def test_direct_scales_agree() -> None:
    assert npactor.DIRECT_SCALE == networks._DIRECT_SCALE


@pytest.mark.parametrize("features", [True, False])
def test_numpy_logits_equal_torch(features: bool) -> None:
    torch.manual_seed(0)
    dims = {5: 300, 7: 320}
    far = {5: (25 + 121, 25 + 121 + 64), 7: (49 + 121, 49 + 121 + 64)}
    net = networks.EmacActor(dims, 32, 48, far_fields=far, action_features=NUM_FEATURES * features)
    with torch.no_grad():  # non-trivial weights everywhere, the zero-initialised ones too
        for p in net.parameters():
            p.add_(0.3 * torch.randn_like(p))
    weights = {k: v.numpy() for k, v in net.state_dict().items()}
    npnet = npactor.NumpyEmacActor(weights, 32, far, NUM_FEATURES * features)
    rng = np.random.default_rng(1)
    feats = rng.random((4, 3, 9, NUM_FEATURES), dtype=np.float32) if features else None
    for k, d in dims.items():
        x = rng.random((4, 3, d), dtype=np.float32)
        with torch.no_grad():
            emb_t = net.embed_one(k, torch.from_numpy(x))
            ft = None if feats is None else torch.from_numpy(feats)
            logits_t = net.logits(emb_t, None, ft).numpy()
        emb_n = npnet.embed_one(k, x)
        np.testing.assert_allclose(emb_n, emb_t.numpy(), rtol=1e-5, atol=1e-5)
        np.testing.assert_allclose(npnet.logits(emb_n, feats), logits_t, rtol=1e-4, atol=1e-4)


def test_a_trained_export_plans_like_its_checkpoint(tmp_path) -> None:
    """Train briefly, export the actor; along an episode the .npz and the .pt give the same
    logits, state after state."""
    cfg = emac.EmacConfig.ppo(
        size=8, agents=2, sensors=(3, 5), max_steps=20, episodes=64, envs=32, eval_every=10**9,
        eval_episodes=4,
    )
    result = emac.train(cfg)
    from uavcover.learn.common import save_checkpoint

    task = cfg.task()
    save_checkpoint(tmp_path / "p.pt", "emac-ppo", config_dict(cfg), task, result.state(), {})
    header = plain_data(
        {"algo": "emac-ppo", "config": config_dict(cfg), "task": task.describe(), "meta": {}}
    )
    npactor.export_actor(result.networks["actor"].state_dict(), header, tmp_path / "p.npz")
    eval_task = TaskConfig(size=10, agents=2, sensors=(3, 5), collision="deactivate")
    env = CoverageEnv(eval_task, 8)
    env.reset(3)
    by_pt, by_npz = LearnedPlanner(str(tmp_path / "p.pt")), LearnedPlanner(str(tmp_path / "p.npz"))
    assert by_npz.policy.numpy and not by_pt.policy.numpy
    by_pt.reset(env)
    by_npz.reset(env)
    for _ in range(10):
        with torch.no_grad():
            want = by_pt._logits(env).numpy()
        np.testing.assert_allclose(by_npz._numpy_logits(env), want, rtol=1e-4, atol=1e-4)
        env.step(by_pt(env))
    ep = rollout(CoverageEnv(eval_task, 8), by_npz, seeds=3)
    assert ep.coverage.min() > 0.9


def test_a_file_that_is_not_an_export_fails_in_one_line(tmp_path) -> None:
    bad = tmp_path / "p.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(ConfigError, match="not a readable uavcover policy"):
        LearnedPlanner(str(bad))
    np.savez(tmp_path / "q.npz", header=np.frombuffer(b'{"format": "other"}', np.uint8))
    with pytest.raises(ConfigError, match="not a uavcover policy export"):
        LearnedPlanner(str(tmp_path / "q.npz"))


@pytest.mark.parametrize("spec", ["builtin:emac", "builtin:emac-16"])  # numpy, torch
def test_a_search_bias_is_added_to_the_logits_before_the_mask(spec: str) -> None:
    """`searching(bias=...)`: a large bias on one move makes every row take it where it
    is valid, the greedy row 0 and the sampling rows alike; nothing else changes."""
    env = CoverageEnv(TaskConfig(size=16, agents=3), num_envs=4)
    env.reset(5)
    planner = LearnedPlanner(spec, shield=False)
    planner.reset(env)
    assert planner.policy.numpy == (spec == "builtin:emac")
    mask = env.action_mask()
    move = int(np.flatnonzero(mask[0, 0, 1:])[0]) + 1  # a move agent 0 of row 0 may make

    def bias(env: CoverageEnv) -> np.ndarray:
        out = np.zeros((env.num_envs, env.n, 9), np.float32)
        out[:, 0, move] = 1e4
        return out

    searching = planner.searching(seed=1, bias=bias)
    searching.reset(env)
    actions = searching(env)
    valid = mask[:, 0, move]
    assert (actions[valid, 0] == move).all() and valid[0]
    assert planner.bias is None  # the copy carries the bias, not the planner
