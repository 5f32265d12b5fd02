"""`uavcover train` writes a checkpoint, the curve (CSV and PNG) and its settings."""

from __future__ import annotations

import csv
import json

import torch
from typer.testing import CliRunner

from uavcover.cli import app

runner = CliRunner()


def test_train_cli_writes_its_outputs(tmp_path) -> None:
    out = tmp_path / "run"
    result = runner.invoke(
        app,
        [
            "train",
            "--algo",
            "emac-ppo",
            "--size",
            "8",
            "--sensors",
            "3,5",
            "--max-steps",
            "20",
            "--episodes",
            "64",
            "--envs",
            "32",
            "--eval-every",
            "32",
            "--seed",
            "2",
            "--set",
            "entropy_coef=0.02",
            "--set",
            "teammates=false",
            "--out",
            str(out),
        ],
    )
    assert result.exit_code == 0, result.output
    assert "checkpoint:" in result.output
    ckpt = torch.load(out / "policy.pt", weights_only=True)
    assert ckpt["algo"] == "emac-ppo" and ckpt["task"]["sensors"] == [3, 5]
    assert ckpt["config"]["seed"] == 2 and ckpt["meta"]["episodes"] == 64
    assert ckpt["config"]["entropy_coef"] == 0.02 and ckpt["config"]["teammates"] is False
    assert ckpt["config"]["far_flags"] is True  # the emac-ppo preset
    with open(out / "curve.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [int(r["episodes"]) for r in rows] == [0, 32, 64]
    assert (out / "curve.png").read_bytes()[:4] == b"\x89PNG"
    summary = json.loads((out / "train.json").read_text())
    assert summary["agent_steps_per_s"] > 0


def test_train_cli_bad_input_exits_2(tmp_path) -> None:
    result = runner.invoke(app, ["train", "--algo", "ddpg", "--out", str(tmp_path / "x")])
    assert result.exit_code == 2
    assert "unknown algorithm" in result.output
    result = runner.invoke(
        app, ["train", "--algo", "emac", "--sensors", "4", "--out", str(tmp_path / "y")]
    )
    assert result.exit_code == 2 and "odd" in result.output
    for bad, says in [
        ("teammates=yes", "true or false"),
        ("epochs=1.5", "an integer"),
        ("nope=1", "no setting 'nope'"),
        ("entropy", "NAME=VALUE"),
        ("eval_every=300", "--eval-every"),
        ("task_mix=mixed", "use none or general"),
        ("select_on=best", "use task or families"),
        ("select_on=families", "needs task_mix=general"),
        ("time_limit_s=60", "--time-limit"),
    ]:
        result = runner.invoke(
            app, ["train", "--algo", "emac-ppo", "--set", bad, "--out", str(tmp_path / "z")]
        )
        assert result.exit_code == 2 and says in result.output, result.output
    assert not any((tmp_path / d).exists() for d in "xyz")


def test_bench_train_json_has_its_fields() -> None:
    result = runner.invoke(app, ["bench", "train", "--episodes", "64", "--envs", "32", "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    for key in ("agent_steps_per_s", "collect_s", "update_s", "collect_share", "agent_steps"):
        assert key in report, key
    assert report["agent_steps"] > 0 and report["agent_steps_per_s"] > 0
    assert 0 < report["collect_share"] < 1
    # the recipe collects the next batch beside the update: each stage fits in the wall
    # time, not their sum
    assert report["settings"]["overlap"] is True
    assert max(report["collect_s"], report["update_s"]) <= report["wall_s"] + 1e-6
    assert report["settings"]["envs"] == 32 and report["settings"]["algo"] == "emac-ppo"
    assert report["settings"]["hidden"] == report["settings"]["embed_dim"] == 32


def test_bench_train_set_changes_the_recipe() -> None:
    args = ["bench", "train", "--episodes", "64", "--envs", "32", "--json"]
    result = runner.invoke(app, [*args, "--set", "overlap=false", "--set", "epochs=2"])
    assert result.exit_code == 0, result.output
    report = json.loads(result.output)
    assert report["settings"]["overlap"] is False and report["settings"]["epochs"] == 2
    assert report["collect_s"] + report["update_s"] <= report["wall_s"] + 1e-6
    bad = runner.invoke(app, [*args, "--set", "epocs=1"])
    assert bad.exit_code == 2 and "epocs" in bad.output
    own = runner.invoke(app, [*args, "--set", "seed=3"])
    assert own.exit_code == 2 and "--seed" in own.output


def test_bench_train_refuses_a_bad_budget() -> None:
    result = runner.invoke(app, ["bench", "train", "--episodes", "0"])
    assert result.exit_code == 2 and "--episodes" in result.output
