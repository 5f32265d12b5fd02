"""Running a sweep (`uavcover sweep`): the trials, resuming, the ranking and its outputs.

Each trial (`sweep.Trial`) trains on one CPU (one torch thread, one numba thread), then
evaluates its checkpoint greedily on the held-out seeds, and sends back its numbers and
its output folder as bytes (`cluster.pack`). The driver writes `trials/ID/` and then
`trials/ID.json` (atomically, the record last), so an interrupted sweep re-runs only the
trials with no record; a record whose settings differ from the file's is run again.

The output folder: `results.csv` (a row per trial), `results.md` (the points ranked by the
mean over seeds of the evaluation's mean completion time), `results.png` (completion time
against each swept name), `best.pt` (and `best.npz` for EMAC: the best point's best seed),
`best.json` (which trial that is), `sweep.yaml` (the file it ran).
"""

from __future__ import annotations

import csv
import io
import json
import os
import platform
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from uavcover.learn.cluster import Executor, LocalExecutor, pack, pinned, unpack, write_atomic
from uavcover.learn.sweep import PLANNER, Sweep, Trial


def run_trial(trial: Trial) -> dict[str, Any]:
    """Train and evaluate one trial on one CPU; its record and output files (as bytes)."""
    import numba
    import torch

    import uavcover.learn  # noqa: F401  (registers the learned planners in a worker)
    from uavcover.env.config import TaskConfig
    from uavcover.learn import runner
    from uavcover.planners.evaluate import evaluate

    t0 = time.perf_counter()
    with pinned(1), tempfile.TemporaryDirectory(prefix=f"uavcover-{trial.id}-") as tmp:
        folder = Path(tmp)
        config = runner.make_config(trial.algo, **trial.settings)
        train = runner.run(trial.algo, config, folder, show_progress=False)
        policy = {"policy": str(folder / "policy.pt")}
        task = TaskConfig(**trial.eval_task)
        s = evaluate(PLANNER[trial.algo], task, trial.eval_trials, trial.eval_seed, policy).summary
        files = pack(folder)
        threads = {"torch": torch.get_num_threads(), "numba": numba.get_num_threads()}
    record = {
        "id": trial.id,
        "point": trial.point,
        "values": trial.values,
        "seed": trial.seed,
        "completion_mean": s["completion_time_mean"],
        "completion_std": s["completion_time_std"],
        "coverage_mean": s["coverage_mean"],
        "completed_fraction": s["completed_fraction"],
        "completion_times": s["completion_times"],
        "train_episodes": train["episodes"],
        "train_s": train["wall_s"],
        "trial_s": round(time.perf_counter() - t0, 3),
        "worker": f"{platform.node()}:{os.getpid()}",
        "threads": threads,
        "spec": trial.record(),
    }
    return {"record": record, "files": files}


def finished(out: Path, trial: Trial) -> dict[str, Any] | None:
    """The trial's record in `out` if it finished with the settings it has now."""
    path = out / "trials" / f"{trial.id}.json"
    if not path.is_file():
        return None
    record = json.loads(path.read_text())
    return record if record.get("spec") == json.loads(json.dumps(trial.record())) else None


def run_sweep(
    sweep: Sweep,
    out: Path,
    ex: Executor | None = None,
    progress: bool = True,
    on_trial: Callable[[dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Run the trials of `sweep` that `out` has no record of, then rank and write the outputs.

    on_trial: called with each new record as it is written. Returns the summary: trials,
    ran and reused (trial ids), wall_s, best (its record), ranking (per point).
    """
    ex = ex or LocalExecutor()
    (out / "trials").mkdir(parents=True, exist_ok=True)
    write_atomic(out / "sweep.yaml", sweep.text)
    records: dict[str, dict[str, Any]] = {}
    for trial in sweep.trials:
        done = finished(out, trial)
        if done is not None:
            records[trial.id] = done
    todo = [t for t in sweep.trials if t.id not in records]
    reused = sorted(records)
    t0 = time.perf_counter()
    with _Progress(len(sweep.trials), len(records), sweep, enabled=progress) as bar:
        bar.show(records)
        for i, result in ex.run(run_trial, todo, cpus=1):
            trial = todo[i]
            unpack(result["files"], out / "trials" / trial.id)
            record = result["record"]
            write_atomic(out / "trials" / f"{trial.id}.json", json.dumps(record, indent=2))
            records[trial.id] = record
            bar.show(records)
            if on_trial:
                on_trial(record)
    ordered = [records[t.id] for t in sweep.trials]
    ranking = rank(sweep, ordered)
    best = _best(ranking, ordered)
    write_outputs(sweep, out, ordered, ranking, best)
    return {
        "trials": len(ordered),
        "ran": [t.id for t in todo],
        "reused": reused,
        "wall_s": time.perf_counter() - t0,
        "best": best,
        "ranking": ranking,
    }


def rank(sweep: Sweep, records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Points from best to worst: the mean over seeds of the mean completion time (lower is
    better), ties by the higher coverage, then the file's order."""
    rows = []
    for p, values in enumerate(sweep.points):
        mine = [r for r in records if r["point"] == p]
        means = np.array([r["completion_mean"] for r in mine])
        rows.append(
            {
                "point": p,
                "values": values,
                "completion_mean": float(means.mean()),
                "completion_std": float(means.std(ddof=1)) if len(means) > 1 else 0.0,
                "per_seed": {r["seed"]: r["completion_mean"] for r in mine},
                "coverage_mean": float(np.mean([r["coverage_mean"] for r in mine])),
                "completed_fraction": float(np.mean([r["completed_fraction"] for r in mine])),
            }
        )
    rows.sort(key=lambda r: (r["completion_mean"], -r["coverage_mean"], r["point"]))
    for i, row in enumerate(rows):
        row["rank"] = i + 1
    return rows


def _best(ranking: list[dict[str, Any]], records: list[dict[str, Any]]) -> dict[str, Any]:
    """The best point's best seed (lowest mean completion, then the lower seed)."""
    top = ranking[0]["point"]
    mine = [r for r in records if r["point"] == top]
    return min(mine, key=lambda r: (r["completion_mean"], r["seed"]))


def write_outputs(
    sweep: Sweep,
    out: Path,
    records: list[dict[str, Any]],
    ranking: list[dict[str, Any]],
    best: dict[str, Any],
) -> None:
    """results.csv, results.md, results.png, best.pt (+ best.npz) and best.json in `out`."""
    names = list(sweep.names)
    buf = io.StringIO()
    writer = csv.writer(buf)
    head = ["trial", "point", *names, "seed", "completion_mean", "completion_std"]
    head += ["coverage_mean", "completed_fraction", "train_episodes", "train_s", "trial_s"]
    writer.writerow([*head, "worker"])
    for r in records:
        writer.writerow(
            [r["id"], r["point"], *(_cell(r["values"][n]) for n in names), r["seed"]]
            + [r[k] for k in head[3 + len(names) :]]
            + [r["worker"]]
        )
    write_atomic(out / "results.csv", buf.getvalue())
    write_atomic(out / "results.md", markdown(sweep, ranking, best))
    plot(sweep, records, out / "results.png")
    trial_dir = out / "trials" / best["id"]
    for suffix in ("pt", "npz"):
        src = trial_dir / f"policy.{suffix}"
        if src.is_file():
            write_atomic(out / f"best.{suffix}", src.read_bytes())
    info = {k: best[k] for k in ("id", "point", "values", "seed", "completion_mean")}
    write_atomic(out / "best.json", json.dumps(info | {"checkpoint": "best.pt"}, indent=2))


def markdown(sweep: Sweep, ranking: list[dict[str, Any]], best: dict[str, Any]) -> str:
    """The ranking as a Markdown table, with what the sweep ran."""
    names = list(sweep.names)
    spec = best["spec"]
    task = ", ".join(f"{k}={_cell(v)}" for k, v in spec["eval_task"].items())
    lines = [
        f"# Sweep {Path(sweep.path).name}: {sweep.algo}, {sweep.search} search",
        "",
        f"{len(sweep.points)} points x {len(sweep.trials) // len(sweep.points)} training "
        f"seeds; each trial evaluated greedily on {spec['eval_trials']} held-out trials from "
        f"seed {spec['eval_seed']} ({task}). Ranked by the mean over seeds of the mean "
        "completion time (steps; lower is better).",
        "",
        "| rank | " + " | ".join(names) + " | completion (mean ± std over seeds) | per seed "
        "| coverage | completed |",
        "|---|" + "---|" * len(names) + "---|---|---|---|",
    ]
    for row in ranking:
        seeds = ", ".join(f"{s}: {v:.2f}" for s, v in row["per_seed"].items())
        lines.append(
            f"| {row['rank']} | "
            + " | ".join(_cell(row["values"][n]) for n in names)
            + f" | {row['completion_mean']:.2f} ± {row['completion_std']:.2f} | {seeds} "
            f"| {row['coverage_mean']:.3f} | {row['completed_fraction']:.2f} |"
        )
    lines += [
        "",
        f"Best checkpoint: `best.pt`, trial {best['id']} (seed {best['seed']}, "
        f"{best['completion_mean']:.2f} steps).",
        "",
    ]
    return "\n".join(lines)


def plot(sweep: Sweep, records: list[dict[str, Any]], path: Path) -> None:
    """Completion time against each swept name: every trial a dot, each point's mean a line
    (grid) or a larger dot (random)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(sweep.names)
    fig, axes = plt.subplots(1, len(names), figsize=(4.2 * len(names), 3.4), squeeze=False)
    for ax, name in zip(axes[0], names, strict=True):
        raw = [r["values"][name] for r in records]
        numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in raw)
        labels = list(dict.fromkeys(_cell(v) for v in raw))  # in the file's order
        x = [float(v) if numeric else labels.index(_cell(v)) for v in raw]
        y = [r["completion_mean"] for r in records]
        ax.scatter(x, y, s=14, alpha=0.6, label="trial (one seed)")
        by: dict[float, list[float]] = {}
        for xi, yi in zip(x, y, strict=True):
            by.setdefault(xi, []).append(yi)
        xs = sorted(by)
        style = "o-" if sweep.search == "grid" else "o"
        ax.plot(xs, [np.mean(by[v]) for v in xs], style, color="C3", label="mean at this value")
        if not numeric:
            ax.set_xticks(range(len(labels)), labels)
        elif min(x) > 0 and max(x) / min(x) > 20:
            ax.set_xscale("log")
        ax.set_xlabel(name)
        ax.set_ylabel("eval completion time (steps)")
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=8)
    fig.suptitle(f"{Path(sweep.path).name}: {sweep.algo}", fontsize=10)
    fig.tight_layout()
    png = io.BytesIO()
    fig.savefig(png, format="png", dpi=110)
    plt.close(fig)
    write_atomic(path, png.getvalue())


def _cell(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, (list, tuple)):
        return ",".join(str(v) for v in value)
    return str(value)


class _Progress:
    """The driver's progress bar (rich, on stderr): trials done and the best so far."""

    def __init__(self, total: int, done: int, sweep: Sweep, enabled: bool) -> None:
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
        )

        self.sweep = sweep
        self.bar = Progress(
            TextColumn("[bold]sweep"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("trials  {task.fields[best]}"),
            TimeElapsedColumn(),
            console=Console(stderr=True),
            disable=not enabled,
        )
        self.task = self.bar.add_task("sweep", total=total, completed=done, best="")

    def __enter__(self) -> _Progress:
        self.bar.__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        self.bar.__exit__(*exc)

    def show(self, records: dict[str, dict[str, Any]]) -> None:
        """Update the count and the best trial so far."""
        best = min(records.values(), key=lambda r: r["completion_mean"], default=None)
        text = "" if best is None else f"best trial {best['completion_mean']:.2f} ({best['id']})"
        self.bar.update(self.task, completed=len(records), best=text)
