"""The evaluation harness and `uavcover eval`: paired seeds, JSON fields, plots, bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from uavcover.cli import app
from uavcover.env.config import TaskConfig
from uavcover.env.instances import generate
from uavcover.planners.evaluate import evaluate, instance_digest

runner = CliRunner()

FIELDS = {
    "planner",
    "trials",
    "completion_time_mean",
    "completion_time_std",
    "coverage_mean",
    "completed_fraction",
    "completion_times",
    "lower_bounds",
    "ratio_to_lb_mean",
    "task",
}


def test_paired_seeds_give_identical_instances_across_planners():
    cfg = TaskConfig(size=12, agents=3)
    a = evaluate("nrl", cfg, trials=6, seed=3).summary
    b = evaluate("frontier", cfg, trials=6, seed=3).summary
    c = evaluate("random", cfg, trials=6, seed=3).summary
    assert a["instances"] == b["instances"] == c["instances"]
    assert a["lower_bounds"] == b["lower_bounds"]
    # trial i is exactly the instance of seed seed + i, whatever the batch
    inst = generate(cfg, np.array([3 + 4], dtype=np.uint64))
    assert a["instances"][4] == instance_digest(inst, 0)
    assert a["seeds"] == list(range(3, 9))


def test_eval_json_carries_the_documented_fields():
    res = runner.invoke(
        app, ["eval", "--planner", "frontier", "--trials", "4", "--size", "12", "--json"]
    )
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert set(out) >= FIELDS
    assert out["planner"] == "frontier" and out["trials"] == 4
    assert len(out["completion_times"]) == len(out["lower_bounds"]) == 4
    assert all(t >= lb for t, lb in zip(out["completion_times"], out["lower_bounds"], strict=True))
    assert out["task"]["size"] == [12, 12] and out["task"]["collision"] == "deactivate"
    assert np.isclose(out["completion_time_mean"], np.mean(out["completion_times"]))


def test_eval_table_and_plot(tmp_path):
    png = tmp_path / "paths.png"
    res = runner.invoke(
        app,
        [
            "eval",
            "--planner",
            "nrl",
            "--trials",
            "3",
            "--sensors",
            "5,7,9",
            "--wind",
            "0.1",
            "--plot",
            str(png),
        ],
    )
    assert res.exit_code == 0, res.output
    assert "completion time" in res.stdout and "T / LB" in res.stdout and "task:" in res.stdout
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--planner", "nope"], "unknown planner"),
        (["--planner", "nrl", "--policy", "x.pt"], "--policy"),
        (["--planner", "nrl", "--sensors", "7,x"], "--sensors"),
        (["--planner", "nrl", "--sensors", "7,8,7"], "sensors[1]"),
        (["--planner", "nrl", "--trials", "0"], "trials"),
        (["--planner", "nrl", "--wind", "1.5"], "wind"),
        (["--planner", "optimal", "--size", "16", "--trials", "1"], "small grids"),
        (["--planner", "nrl", "--plot", "out.jpg"], "--plot"),
    ],
)
def test_eval_bad_input_exits_2_with_one_line(args, needle):
    res = runner.invoke(app, ["eval", *args])
    assert res.exit_code == 2, res.output
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0]
