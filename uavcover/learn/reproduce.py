"""`uavcover reproduce`: the paper's five tables with our task defaults, beside its numbers.

Each row trains the policy it needs (or reuses one another row trained) and evaluates it
with the paired-seed harness (`uavcover.planners.evaluate`, 100 trials). The work is
resumable: trained policies (`WORK/policies/*.pt`) and finished rows (`WORK/rows/*.json`)
are kept, so an interrupted run continues where it stopped and a finished table is not
recomputed. The trainings and then the evaluations are jobs of an executor
(`learn/cluster.py`): one after another here, or parallel Ray tasks (`--ray`). The Markdown
report puts our numbers beside the paper's, with the settings, the training time per row
and notes where our trend differs from the paper's.
"""

from __future__ import annotations

import itertools
import json
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from uavcover.env.config import TaskConfig
from uavcover.errors import ConfigError
from uavcover.learn import runner
from uavcover.learn.cluster import (
    Executor,
    LocalExecutor,
    pack,
    policy_file,
    unpack,
    write_atomic,
)

SMALL, LARGE = 7, 9


@dataclass(frozen=True)
class Row:
    """One row of a table: what to train (policy key) and how to evaluate."""

    table: int
    label: str
    paper: float | None
    planner: str  # a registry name: emac, iac, iql, nrl, frontier
    policy: str | None = None  # key of the trained policy (None: classical planner)
    eval_task: dict[str, Any] = field(default_factory=dict)
    paper_coverage: float | None = None


@dataclass(frozen=True)
class Budget:
    """How hard to try: training episodes per policy, evaluation trials, timeouts."""

    episodes: int = 15_000
    envs: int = 64
    trials: int = 100
    time_limit_s: float | None = None
    seed: int = 0

    @staticmethod
    def quick() -> Budget:
        """A reduced run that finishes in a few minutes (tests, smoke checks)."""
        return Budget(episodes=64, envs=32, trials=8, time_limit_s=20.0)


def _steps(size: int) -> int:
    """Timeout for a grid side: 100 at 16, growing with the area (the paper's 32 x 32 needs
    147 steps)."""
    return min(400, round(100 * (size / 16) ** 2))


def policies(algo: str) -> dict[str, tuple[str, dict[str, Any]]]:
    """Policy key -> (algorithm, task settings) for every policy the tables need."""
    out: dict[str, tuple[str, dict[str, Any]]] = {
        "t1-emac": (algo, {}),
        "t1-emac-paper": ("emac", {}),
        "t1-iac": ("iac", {}),
        "t1-iac-ppo": ("iac-ppo", {}),
        "t1-iql": ("iql", {}),
    }
    for n in (2, 4, 8):
        out[f"t2-{n}"] = (algo, {"size": 22, "agents": n, "max_steps": _steps(22)})
    for m in (20, 24, 28, 32):
        out[f"t3-{m}"] = (algo, {"size": m, "max_steps": _steps(m)})
    for name, team in TEAMS.items():
        out[f"t5-{name}"] = (algo, {"size": 20, "sensors": team, "max_steps": _steps(20)})
    return out


TEAMS = {
    "sss": (SMALL, SMALL, SMALL),
    "ssl": (SMALL, SMALL, LARGE),
    "sll": (SMALL, LARGE, LARGE),
    "lll": (LARGE, LARGE, LARGE),
}


def rows() -> list[Row]:
    """Every row of tables 1-5 (the paper's numbers, as docs/reproduction.md prints them)."""
    out = [
        Row(1, "IQL", 40.86, "iql", "t1-iql", paper_coverage=0.99),
        Row(1, "IAC (paper algorithm)", 18.43, "iac", "t1-iac", paper_coverage=1.00),
        Row(1, "IAC (iac-ppo)", 18.43, "iac", "t1-iac-ppo", paper_coverage=1.00),
        Row(1, "NRL", 19.80, "nrl", paper_coverage=1.00),
        Row(1, "EMAC (paper algorithm)", 15.91, "emac", "t1-emac-paper", paper_coverage=1.00),
        Row(1, "EMAC (shipped variant)", 15.91, "emac", "t1-emac", paper_coverage=1.00),
        Row(1, "frontier (not in the paper)", None, "frontier"),
    ]
    for n, paper in zip((2, 4, 8), (60.95, 31.85, 16.20), strict=True):
        out.append(
            Row(
                2,
                f"{n} agents",
                paper,
                "emac",
                f"t2-{n}",
                {"size": 22, "agents": n, "max_steps": _steps(22)},
            )
        )
    out.append(Row(3, "16 x 16", 15.91, "emac", "t1-emac"))
    for m, paper in zip((20, 24, 28, 32), (30.44, 50.76, 82.85, 147.30), strict=True):
        out.append(
            Row(3, f"{m} x {m}", paper, "emac", f"t3-{m}", {"size": m, "max_steps": _steps(m)})
        )
    t4 = [
        ("baseline", 15.91, {}),
        ("dropout 1 agent", 24.50, {"drop_agents": 1}),
        ("dropout 2 agents", 41.81, {"drop_agents": 2}),
        ("delay 1 step", 17.06, {"comm_delay": 1}),
        ("delay 2 steps", 19.40, {"comm_delay": 2}),
        ("delay 4 steps", 19.08, {"comm_delay": 4}),
        ("wind 10 %", 18.73, {"wind": 0.1}),
        ("wind 20 %", 20.01, {"wind": 0.2}),
        ("wind 40 %", 28.19, {"wind": 0.4}),
        ("area 20 x 20", 36.42, {"size": 20, "max_steps": _steps(20)}),
        ("area 24 x 24", 62.32, {"size": 24, "max_steps": _steps(24)}),
        ("area 28 x 28", 132.25, {"size": 28, "max_steps": _steps(28)}),
        ("area 32 x 32", 235.74, {"size": 32, "max_steps": _steps(32)}),
    ]
    out += [Row(4, label, paper, "emac", "t1-emac", task) for label, paper, task in t4]
    for (name, team), paper in zip(TEAMS.items(), (32.72, 27.58, 24.28, 22.79), strict=True):
        out.append(
            Row(
                5,
                f"{name} ({', '.join(map(str, team))})",
                paper,
                "emac",
                f"t5-{name}",
                {"size": 20, "sensors": team, "max_steps": _steps(20)},
            )
        )
    return out


def run_tables(
    tables: list[int],
    work: Path,
    budget: Budget,
    algo: str = "emac-ppo",
    on_row: Callable[[str], None] | None = None,
    ex: Executor | None = None,
) -> list[dict[str, Any]]:
    """Train what the rows of `tables` need and evaluate them; return the row results.

    First every missing policy is trained, then every unfinished row evaluated, each a job
    of `ex` (default: here, one after another; `cluster.executor` for Ray), each result
    written as it arrives (an interrupted run resumes from them). The jobs and settings
    are the same either way, so Ray gives the sequential numbers (but a `time_limit_s`
    stops a training wherever the clock says).
    """
    if algo not in ("emac", "emac-ppo"):
        raise ConfigError("algo", f"{algo!r} is not an EMAC variant", "use emac or emac-ppo")
    ex = ex or LocalExecutor()
    specs = policies(algo)
    (work / "rows").mkdir(parents=True, exist_ok=True)
    (work / "policies").mkdir(parents=True, exist_ok=True)
    chosen = [row for row in rows() if row.table in tables]
    todo = [row for row in chosen if not _row_path(work, row).is_file()]
    needed = sorted({r.policy for r in todo if r.policy} - _trained(work), key=list(specs).index)
    jobs = [_TrainJob(key, *specs[key], budget) for key in needed]
    configs = [job.config() for job in jobs]  # checked here, before any work
    # a training's CPUs: as many as it uses torch threads
    cpus = [max(c.torch_threads, c.update_threads) for c in configs]
    for i, files in ex.run(_train, jobs, cpus=cpus):
        _keep_policy(work, jobs[i].key, files)
        if on_row:
            on_row(f"trained {jobs[i].key}")
    keys = {r.policy for r in todo if r.policy}
    policy = {k: (work / "policies" / f"{k}.pt").read_bytes() for k in keys}
    evals = [_EvalJob(row, policy.get(row.policy or ""), budget.trials) for row in todo]
    for i, s in ex.run(_evaluate_row, evals):
        row = evals[i].row
        out = {k: getattr(row, k) for k in ("table", "label", "paper", "paper_coverage")}
        out |= {"planner": row.planner, "policy": row.policy}
        out["algo"] = specs[row.policy][0] if row.policy else None
        out["train_s"] = _train_s(work, row.policy) if row.policy else None
        write_atomic(_row_path(work, row), json.dumps(out | s, indent=2))
        if on_row:
            on_row(f"table {row.table}: {row.label}")
    return [json.loads(_row_path(work, row).read_text()) for row in chosen]


def _row_path(work: Path, row: Row) -> Path:
    return work / "rows" / f"t{row.table}-{_slug(row.label)}.json"


def _trained(work: Path) -> set[str]:
    """Keys of the policies already trained (their checkpoint and its record both there)."""
    folder = work / "policies"
    return {p.stem for p in folder.glob("*.pt") if (folder / f"{p.stem}.json").is_file()}


@dataclass(frozen=True)
class _TrainJob:
    key: str
    algo: str
    task: dict[str, Any]
    budget: Budget

    def config(self) -> Any:
        b = self.budget
        return runner.make_config(
            self.algo,
            episodes=b.episodes,
            envs=b.envs,
            seed=b.seed,
            time_limit_s=b.time_limit_s,
            eval_every=max(100, b.episodes // 20),
            **self.task,
        )


def _train(job: _TrainJob) -> dict[str, bytes]:
    """Train one policy; its output folder as bytes (policy.pt, curve.csv, train.json ...)."""
    with tempfile.TemporaryDirectory(prefix=f"uavcover-{job.key}-") as tmp:
        runner.run(job.algo, job.config(), Path(tmp), show_progress=False)
        return pack(Path(tmp))


def _keep_policy(work: Path, key: str, files: dict[str, bytes]) -> None:
    """WORK/policies/KEY/ (the run's outputs), KEY.pt, then KEY.json: the record comes last,
    so a policy counts as trained only once all of it is on disk."""
    folder = work / "policies" / key
    unpack(files, folder)
    (folder / "policy.pt").replace(work / "policies" / f"{key}.pt")
    summary = json.loads(files["train.json"])
    record = {"wall_s": summary["wall_s"], "episodes": summary["episodes"]}
    write_atomic(work / "policies" / f"{key}.json", json.dumps(record))


def _train_s(work: Path, key: str) -> float:
    return json.loads((work / "policies" / f"{key}.json").read_text())["wall_s"]


@dataclass(frozen=True)
class _EvalJob:
    row: Row
    policy: bytes | None
    trials: int


def _evaluate_row(job: _EvalJob) -> dict[str, Any]:
    """One row's evaluation (paired seeds 0 ..); the numbers its record keeps."""
    import uavcover.learn  # noqa: F401  (registers the learned planners in a worker)
    from uavcover.planners.evaluate import evaluate

    task = TaskConfig(collision="deactivate", **job.row.eval_task)
    if job.policy is None:
        s = evaluate(job.row.planner, task, job.trials, seed=0).summary
    else:
        with policy_file("policy.pt", job.policy) as path:
            options = {"policy": str(path)}
            s = evaluate(job.row.planner, task, job.trials, seed=0, options=options).summary
    keep = ("completion_time_mean", "completion_time_std", "coverage_mean")
    keep += ("completed_fraction", "ratio_to_lb_mean", "trials", "task")
    return {k: s[k] for k in keep}


def _slug(label: str) -> str:
    return "".join(c if c.isalnum() else "-" for c in label.lower()).strip("-")


TITLES = {
    1: "Table 1: comparison to baselines (16 x 16, 3 agents, 100 steps)",
    2: "Table 2: agent scalability (22 x 22)",
    3: "Table 3: environment scalability (3 agents)",
    4: "Table 4: robustness (the table-1 EMAC policy, trained without factors)",
    5: "Table 5: heterogeneous teams (20 x 20; small 7 x 7, large 9 x 9 sensors)",
}


def report(results: list[dict[str, Any]], budget: Budget, commit: str, algo: str) -> str:
    """The Markdown report: our numbers beside the paper's, per table, with trend notes."""
    lines = [
        "# Reproducing the paper's tables",
        "",
        f"Made from commit `{commit}` with `uavcover reproduce` (EMAC rows: `{algo}`; the "
        "table-1 row 'EMAC (paper algorithm)' is the paper's Monte-Carlo EMAC).",
        f"Budget: {budget.episodes} training episodes per policy, {budget.envs} parallel "
        f"environments, {budget.trials} paired evaluation trials (seeds 0..{budget.trials - 1}), "
        f"training time limit {budget.time_limit_s or 'none'} s, seed {budget.seed}.",
        "Task defaults: see `uavcover/env/config.py` (16 x 16, 3 agents, 7 x 7 sensors, 10 % "
        "obstacles); evaluation collisions deactivate the agent. Completion time counts the "
        "timeout when the area is not covered. Our sensors, obstacles and starts are guesses "
        "at the paper's unstated setup, so absolute numbers differ; orderings and ratios are "
        "what to compare.",
        "",
    ]
    for table in sorted({r["table"] for r in results}):
        rs = [r for r in results if r["table"] == table]
        lines += [
            f"## {TITLES[table]}",
            "",
            "| setting | paper (steps) | ours (steps, mean ± std) | coverage | completed "
            "| T / LB | training (s) |",
            "|---|---|---|---|---|---|---|",
        ]
        for r in rs:
            paper = f"{r['paper']:.2f}" if r["paper"] is not None else "—"
            train = f"{r['train_s']:.0f}" if r["train_s"] is not None else "—"
            lines.append(
                f"| {r['label']} | {paper} | {r['completion_time_mean']:.2f} ± "
                f"{r['completion_time_std']:.2f} | {r['coverage_mean']:.3f} | "
                f"{r['completed_fraction']:.2f} | {r['ratio_to_lb_mean']:.2f} | {train} |"
            )
        lines += [""] + [f"- {note}" for note in _trend_notes(table, rs)] + [""]
    return "\n".join(lines)


#: A trained policy "learns" within the budget when it covers the whole area in at least
#: this fraction of the evaluation trials (an untrained one runs into the timeout).
LEARNS_COMPLETED_FRACTION = 0.5


def _who_learns(completed: dict[str, float]) -> str:
    """Of two policies (name -> completed fraction), which learned, in words."""
    yes = [name for name, c in completed.items() if c >= LEARNS_COMPLETED_FRACTION]
    if not yes:
        return "neither learns"
    return "both learn" if len(yes) == len(completed) else f"only {yes[0]} learns"


def _trend_notes(table: int, rs: list[dict[str, Any]]) -> list[str]:
    """Where our trend agrees or differs with the paper's; every verdict is computed from
    the rows' numbers."""
    by = {r["label"]: r["completion_time_mean"] for r in rs}
    completed = {r["label"]: r["completed_fraction"] for r in rs}
    notes = []
    if table == 1 and {"IQL", "IAC (iac-ppo)", "NRL", "EMAC (shipped variant)"} <= set(by):
        e, iac, iql, nrl = (
            by["EMAC (shipped variant)"],
            by["IAC (iac-ppo)"],
            by["IQL"],
            by["NRL"],
        )
        order = "holds" if e < iac < iql else "differs"
        notes.append(
            f"Paper ordering EMAC < IAC < IQL {order} with EMAC and IAC trained alike "
            f"(emac-ppo, iac-ppo): {e:.2f} / {iac:.2f} / {iql:.2f}."
        )
        if {"EMAC (paper algorithm)", "IAC (paper algorithm)"} <= set(by):
            ep, ip = by["EMAC (paper algorithm)"], by["IAC (paper algorithm)"]
            ce, ci = completed["EMAC (paper algorithm)"], completed["IAC (paper algorithm)"]
            verdict = _who_learns({"EMAC": ce, "IAC": ci})
            notes.append(
                f"With the paper's Monte-Carlo training EMAC {ep:.2f} and IAC {ip:.2f} "
                f"(area covered in {ce:.0%} and {ci:.0%} of the trials): {verdict} within "
                f"this budget (learning = covering the area in at least "
                f"{LEARNS_COMPLETED_FRACTION:.0%} of the trials; docs/learning.md)."
            )
        notes.append(f"EMAC / NRL = {e / nrl:.2f} (paper 0.80).")
        if "frontier (not in the paper)" in by:
            f = by["frontier (not in the paper)"]
            stronger = "frontier finishes sooner" if f < e else "EMAC finishes sooner"
            if f == e:
                stronger = "the two finish together"
            notes.append(f"EMAC / frontier = {e / f:.2f} ({stronger}).")
    ordered = [r["completion_time_mean"] for r in rs]
    papers = [r["paper"] for r in rs]
    if table in (2, 3, 5) and len(rs) > 1 and None not in papers:
        ours_up = all(b >= a for a, b in itertools.pairwise(ordered))
        ours_down = all(b <= a for a, b in itertools.pairwise(ordered))
        paper_up = all(b >= a for a, b in itertools.pairwise(papers))
        trend = "rises" if paper_up else "falls"
        agrees = ours_up if paper_up else ours_down
        notes.append(
            f"The paper's completion time {trend} down the table; ours "
            f"{'does too' if agrees else 'does not (see the numbers)'}."
        )
    if table == 4 and "baseline" in by:
        base = by["baseline"]
        worse = [label for label, v in by.items() if label != "baseline" and v < base - 1e-9]
        notes.append(
            "Every factor slows the team down, as in the paper."
            if not worse
            else f"Faster than the baseline under: {', '.join(worse)} (the paper has none)."
        )
    return notes
