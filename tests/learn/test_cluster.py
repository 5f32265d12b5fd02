"""Through a local Ray runtime (2 CPUs, started once for the module): a 2 x 2 sweep writes
its table and best checkpoint, and eval's and reproduce's results equal the local ones."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import ray
from typer.testing import CliRunner

from uavcover.cli import app
from uavcover.env.config import TaskConfig
from uavcover.learn.cluster import RayExecutor, evaluate_on
from uavcover.learn.common import load_checkpoint
from uavcover.planners.evaluate import evaluate

from .test_sweep import TINY

runner = CliRunner()
pytestmark = pytest.mark.timeout(120)


@pytest.fixture(scope="module", autouse=True)
def ray_runtime():
    """One Ray runtime for every test here; the commands' `--ray local` join it."""
    # address="local": a new runtime even where `ray start` left a cluster to join
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def test_a_2x2_sweep_through_ray_writes_its_table_and_best_checkpoint(tmp_path: Path) -> None:
    sweep, out = tmp_path / "tiny.yaml", tmp_path / "out"
    sweep.write_text(TINY)
    result = runner.invoke(app, ["sweep", str(sweep), "--ray", "local", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert "4 trials (4 run, 0 reused)" in result.output
    rows = [line.split(" | ") for line in (out / "results.md").read_text().splitlines()
            if line[:3] in ("| 1", "| 2", "| 3", "| 4")]  # fmt: skip
    assert [r[0] for r in rows] == ["| 1", "| 2", "| 3", "| 4"]
    means = [float(r[3].split(" ")[0]) for r in rows]
    assert means == sorted(means)  # ranked by the mean completion time
    csv_rows = (out / "results.csv").read_text().splitlines()
    assert len(csv_rows) == 1 + 4 and csv_rows[0].startswith("trial,point,lr,entropy_coef,seed")
    assert (out / "results.png").read_bytes()[:4] == b"\x89PNG"
    best = json.loads((out / "best.json").read_text())
    top = [float(v) for v in rows[0][1:3]]
    assert [best["values"]["lr"], best["values"]["entropy_coef"]] == top
    checkpoint = load_checkpoint(out / "best.pt")
    assert checkpoint["config"]["lr"] == best["values"]["lr"]
    assert checkpoint["config"]["torch_threads"] == checkpoint["config"]["update_threads"] == 1
    kept = out / "trials" / best["id"] / "policy.pt"
    assert (out / "best.pt").read_bytes() == kept.read_bytes()
    records = [json.loads(p.read_text()) for p in (out / "trials").glob("*.json")]
    assert len({r["worker"] for r in records}) == 2  # two at a time, each in its own process
    assert all(r["threads"] == {"torch": 1, "numba": 1} for r in records)  # one CPU each


def test_eval_through_ray_equals_local_eval_trial_by_trial() -> None:
    task = TaskConfig(size=10, agents=3, wind=0.2, comm_delay=1, drop_agents=1)
    local = evaluate("emac", task, 7, 300)
    parts = evaluate_on(RayExecutor(ray, 2), "emac", task, 7, 300)  # chunks of 4 and 3
    a, b = dict(local.summary), dict(parts.summary)
    a.pop("wall_s"), b.pop("wall_s")
    assert a == b  # every completion time, coverage, lower bound, instance digest and mean
    for name in ("trail", "coverage_curve", "path_length", "end_step"):
        assert np.array_equal(getattr(local.episodes, name), getattr(parts.episodes, name))


@pytest.mark.parametrize("planner", ["emac", "frontier"])
def test_the_eval_command_through_ray_prints_the_local_report(planner: str) -> None:
    """frontier's tie-breaks span its batch: it runs as one chunk, and still matches."""
    args = ["eval", "--planner", planner, "--trials", "6", "--size", "8", "--agents", "2"]
    args += ["--seed", "40", "--json"]
    local = runner.invoke(app, args)
    remote = runner.invoke(app, [*args, "--ray", "local"])
    assert local.exit_code == 0 and remote.exit_code == 0, remote.output
    a, b = json.loads(local.stdout), json.loads(remote.stdout)
    a.pop("wall_s"), b.pop("wall_s")
    assert a == b


@pytest.mark.slow  # about 40 s: three trainings, twice
@pytest.mark.timeout(600)
def test_reproduce_through_ray_gives_the_sequential_rows_and_resumes(tmp_path: Path) -> None:
    args = ["reproduce", "--quick", "--table", "2", "--episodes", "16", "--trials", "3"]
    seq = runner.invoke(app, [*args, "--work", str(tmp_path / "seq")])
    par = runner.invoke(app, [*args, "--work", str(tmp_path / "ray"), "--ray", "local"])
    assert seq.exit_code == 0 and par.exit_code == 0, par.output
    for path in sorted((tmp_path / "seq" / "rows").glob("*.json")):
        a = json.loads(path.read_text())
        b = json.loads((tmp_path / "ray" / "rows" / path.name).read_text())
        a.pop("train_s"), b.pop("train_s")  # the one figure that is the clock's
        assert a == b, path.name
    again = runner.invoke(app, [*args, "--work", str(tmp_path / "ray"), "--ray", "local"])
    assert again.exit_code == 0 and "table 2:" not in again.output and "trained" not in again.output


def test_a_bad_input_error_in_a_worker_is_the_local_one_line() -> None:
    """A policy that cannot serve the team fails in the worker; the driver prints the same
    line as the local run (Ray wraps it with the worker's traceback otherwise)."""
    args = ["eval", "--planner", "iac", "--agents", "2", "--trials", "2"]
    local = runner.invoke(app, args)
    remote = runner.invoke(app, [*args, "--ray", "local"])
    assert local.exit_code == remote.exit_code == 2, remote.output
    line = local.output.strip().splitlines()[-1]
    assert line.startswith("error: policy: builtin:iac-16") and "one network per agent" in line
    assert remote.output.strip().splitlines()[-1] == line
