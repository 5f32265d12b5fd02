"""Sweep files: every mistake is one `FILE:LINE field: problem` line; the example parses; a
sweep interrupted and run again re-runs only what had not finished (in this process)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from uavcover.learn.sweep import SweepError, load_sweep, parse_sweep
from uavcover.learn.sweep_run import run_sweep

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.timeout(120)

#: Tiny trainings: 8 x 8, two agents with 3 x 3 sensors, 16 episodes of 8 environments.
TINY = """\
algo: emac-ppo
task: {size: 8, agents: 2, sensors: [3, 3], max_steps: 40}
train: {envs: 8, eval_every: 16, eval_episodes: 4}
budget: {episodes: 16}
grid: {lr: [0.0003, 0.001], entropy_coef: [0.0, 0.02]}
seeds: [0]
eval: {trials: 6, seed: 5000}
"""


@pytest.mark.parametrize("name", sorted(p.name for p in (ROOT / "sweeps").glob("*.yaml")))
def test_every_shipped_sweep_file_parses(name: str) -> None:
    assert len(load_sweep(ROOT / "sweeps" / name).trials) > 0


def test_the_example_sweep_file_parses() -> None:
    sweep = load_sweep(ROOT / "sweeps" / "example.yaml")
    assert sweep.names == ("lr", "entropy_coef") and len(sweep.points) == 4
    assert len(sweep.trials) == 8 and {t.seed for t in sweep.trials} == {0, 1}
    first = sweep.trials[0]
    assert first.settings["torch_threads"] == first.settings["update_threads"] == 1
    assert first.eval_task["collision"] == "deactivate" and first.eval_seed == 5000


def test_a_random_search_draws_the_same_points_every_time() -> None:
    text = TINY.replace(
        "grid: {lr: [0.0003, 0.001], entropy_coef: [0.0, 0.02]}",
        "random: {count: 3, seed: 7, space: {lr: {loguniform: [1e-4, 1e-3]}, "
        "epochs: {int: [1, 3]}, teammates: [true, false]}}",
    )
    a, b = parse_sweep(text), parse_sweep(text)
    assert a.points == b.points and len(a.points) == 3 and a.search == "random"
    for p in a.points:
        assert 1e-4 <= p["lr"] <= 1e-3 and p["epochs"] in (1, 2, 3)
        assert isinstance(p["teammates"], bool)
    assert parse_sweep(text.replace("seed: 7", "seed: 8")).points != a.points


@pytest.mark.parametrize(
    ("old", "new", "expected"),
    [
        ("algo: emac-ppo", "algo: ppo", "sweep.yaml:1 algo: use one of emac, emac-ppo"),
        ("budget: {episodes: 16}", "budget: {}", "sweep.yaml:4 budget: give episodes: N"),
        ("{episodes: 16}", "{episodes: 0}", "sweep.yaml:4 budget.episodes: "),
        ("lr: [0.0003, 0.001]", "lr: [0.0003, fast]", "sweep.yaml:5 grid.lr[1]: emac-ppo "
         "setting 'lr' must be a number, got 'fast'"),
        ("entropy_coef:", "entropy_cof:", "sweep.yaml:5 grid.entropy_cof: not a training"),
        ("entropy_coef:", "seed:", "sweep.yaml:5 grid.seed: the sweep sets seed itself"),
        ("sensors: [3, 3]", "sensors: [3, 4]", "sweep.yaml:2 task: "),
        ("size: 8,", "sise: 8,", "sweep.yaml:2 task.sise: not a task field"),
        ("seeds: [0]", "seeds: []", "sweep.yaml:6 seeds: must have at least 1 item"),
        ("seeds: [0]", "seeds: [0, 0]", "sweep.yaml:6 seeds: a seed is listed twice"),
        ("eval: {", "evaluate: {", "sweep.yaml:7 evaluate: unknown key"),
        ("grid: {", "grid: [", "sweep.yaml:5 "),  # broken YAML: the line it breaks on
        ("grid: {lr: [0.0003, 0.001], entropy_coef: [0.0, 0.02]}",
         "random: {count: 2, seed: 0, space: {lr: {loguniform: [0, 1]}}}",
         "sweep.yaml:5 random.space.lr: loguniform: both ends must be above 0"),
        ("seeds: [0]", "seeds: [0]\nrandom: {count: 2, seed: 0, space: {lr: [0.001]}}",
         "sweep.yaml:1 (file): give exactly one of grid"),
    ],
)  # fmt: skip
def test_a_bad_sweep_file_is_one_line_with_its_line(old: str, new: str, expected: str) -> None:
    assert old in TINY
    with pytest.raises(SweepError) as err:
        parse_sweep(TINY.replace(old, new, 1))
    message = str(err.value)
    assert message.startswith(expected) and "\n" not in message, message


def test_the_command_refuses_a_bad_sweep_file_with_exit_2(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(TINY.replace("entropy_coef:", "entropy_cof:"))
    proc = subprocess.run(
        [sys.executable, "-m", "uavcover.cli", "sweep", str(bad), "--out", str(tmp_path / "o")],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: bad.yaml:5 grid.entropy_cof:"), lines
    assert not (tmp_path / "o").exists()


def test_ray_asked_for_but_not_installed_is_one_line_naming_the_extra(tmp_path: Path) -> None:
    """Without Ray (its import fails, as in a core install) each --ray command says what
    to install, in one line, exit 2."""
    sweep = tmp_path / "s.yaml"
    sweep.write_text(TINY)
    probe = (
        "import sys; sys.modules['ray'] = None\n"  # `import ray` now raises ImportError
        "from uavcover.cli import main\n"
        "sys.argv = ['uavcover', *sys.argv[1:]]\n"
        "main()\n"
    )
    for args in (
        ["eval", "--planner", "nrl", "--trials", "2", "--ray", "local"],
        ["sweep", str(sweep), "--ray", "auto", "--out", str(tmp_path / "o")],
        ["reproduce", "--table", "1", "--work", str(tmp_path / "w"), "--ray", "local"],
    ):
        proc = subprocess.run(
            [sys.executable, "-c", probe, *args], capture_output=True, text=True, timeout=120
        )
        lines = proc.stderr.strip().splitlines()
        assert proc.returncode == 2, (args, proc.stderr)
        assert lines == ["error: --ray needs Ray, which is not installed: "
                         "pip install 'uavcover[cluster]'"], lines  # fmt: skip


def test_an_interrupted_sweep_resumes_without_re_running_finished_trials(tmp_path: Path) -> None:
    sweep = parse_sweep(TINY)
    out = tmp_path / "out"
    seen: list[str] = []

    def stop_after_two(record: dict) -> None:
        seen.append(record["id"])
        if len(seen) == 2:
            raise KeyboardInterrupt  # what Ctrl-C does between two trials

    with pytest.raises(KeyboardInterrupt):
        run_sweep(sweep, out, progress=False, on_trial=stop_after_two)
    kept = {p.stem: p.stat().st_mtime_ns for p in (out / "trials").glob("*.json")}
    assert sorted(kept) == seen == ["p000-s0", "p001-s0"]
    assert not (out / "results.md").exists()

    summary = run_sweep(sweep, out, progress=False)
    assert summary["reused"] == ["p000-s0", "p001-s0"]
    assert summary["ran"] == ["p002-s0", "p003-s0"]
    for name, stamp in kept.items():  # the finished trials' records were not rewritten
        assert (out / "trials" / f"{name}.json").stat().st_mtime_ns == stamp
    table = (out / "results.md").read_text()
    assert table.count("\n| ") == 1 + 4  # the header and one row per point

    # a point whose settings changed is run again; the others are kept
    changed = parse_sweep(TINY.replace("0.001]", "0.002]"))
    again = run_sweep(changed, out, progress=False)
    assert again["ran"] == ["p002-s0", "p003-s0"] and again["reused"] == ["p000-s0", "p001-s0"]
    record = json.loads((out / "trials" / "p002-s0.json").read_text())
    assert record["values"]["lr"] == 0.002
