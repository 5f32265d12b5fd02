"""The evaluation harness behind `uavcover eval`: paired seeds, one batch, one report.

Trial i is environment i of one batch, reset with seed `seed + i`; an instance (map and
starts) depends only on its seed, so every planner meets the same instances and results
are paired. Every report carries the task settings, the per-trial lower bound LB
(`bound.py`) and the ratio T / LB.
"""

from __future__ import annotations

import hashlib
import itertools
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import stats

from uavcover.env.config import TaskConfig
from uavcover.env.core import CoverageEnv
from uavcover.env.instances import Instances, MapSpec
from uavcover.env.rollout import Episodes
from uavcover.errors import ConfigError
from uavcover.planners.base import get_planner, rollout
from uavcover.planners.bound import lower_bounds


@dataclass(frozen=True)
class EvalResult:
    """An evaluation: the JSON summary plus what plotting needs.

    summary:   the `--json` object (see `evaluate`).
    episodes:  per-trial metrics and trails.
    instances: the trials' maps and starts.
    seen:      (E, H, W) bool cells seen by the end of each trial.
    sensors:   (n,) k per agent.
    """

    summary: dict[str, Any]
    episodes: Episodes
    instances: Instances
    seen: np.ndarray
    sensors: np.ndarray


def instance_digest(instances: Instances, e: int) -> str:
    """A short hash of trial e's area, obstacles and starts (for checking pairing)."""
    h = hashlib.sha1()
    for arr in (instances.area[e], instances.obstacles[e], instances.starts[e]):
        h.update(np.ascontiguousarray(arr).tobytes())
    return h.hexdigest()[:16]


def evaluate(
    planner: str,
    config: TaskConfig,
    trials: int = 100,
    seed: int = 0,
    options: dict[str, Any] | None = None,
    map_spec: MapSpec | None = None,
    progress: bool = False,
) -> EvalResult:
    """Run `planner` on trials seed .. seed + trials - 1 of `config`, all in one batch.

    summary fields: planner, trials, seed, completion_time_mean / _std / _ci95 (the 95 %
    t-interval of the mean, [lo, hi]), coverage_mean, completed_fraction, path_length_mean
    (cells flown per trial, all agents), redundancy_mean (re-observed cells per trial),
    collisions_mean, lower_bound_mean, ratio_to_lb_mean (mean of T / max(LB, 1)),
    completion_times, lower_bounds, coverages, seeds, instances (digests), wall_s, task.
    """
    if trials < 1:
        raise ConfigError("trials", f"must be at least 1, got {trials}")
    if seed < 0:
        raise ConfigError("seed", f"must be >= 0, got {seed}")
    plan = get_planner(planner, **(options or {}))
    env = CoverageEnv(config, trials, map_spec)
    seeds = seed + np.arange(trials)
    t0 = time.perf_counter()
    if progress:
        episodes = _rollout_with_progress(env, plan, seeds, planner)
    else:
        episodes = rollout(env, plan, seeds)
    wall_s = time.perf_counter() - t0
    inst = env.instances
    assert inst is not None
    horizons = getattr(plan, "horizons", None)
    extra = {} if horizons is None else {"optimal_horizons": [int(v) for v in horizons]}
    seen, sensors = env.seen_map().copy(), env.sensor_k.copy()
    return _result(planner, config.describe(), seed, episodes, inst, seen, sensors, wall_s, extra)


def independent_trials(planner: str, options: dict[str, Any] | None = None) -> bool:
    """Whether `planner`'s trial i acts the same whatever other trials share its batch.

    Only then may the trials be split into chunks (`uavcover eval --ray`) and give what one
    batch gives. The environment's own randomness is per trial (`env/rng.py`); a planner
    says so with an `independent_trials` attribute (the greedy learned planners do). The
    classical ones break ties with one generator for the whole batch, so their trial i
    depends on the batch size.
    """
    return bool(getattr(get_planner(planner, **(options or {})), "independent_trials", False))


def merge(parts: list[EvalResult], wall_s: float | None = None) -> EvalResult:
    """One result from chunks of consecutive trials (in seed order), as if one batch ran.

    Every per-trial array is concatenated; a chunk that ended sooner than the longest is
    padded with its last step (a finished trial's state no longer changes). The summary is
    computed by the same code as `evaluate`'s, so every mean is the one-batch mean.
    wall_s: the report's wall time (default: the chunks' sum).
    """
    if not parts:
        raise ConfigError("trials", "no evaluation chunks to merge")
    first = parts[0].summary
    for prev, part in itertools.pairwise(parts):
        if part.summary["seed"] != prev.summary["seed"] + prev.summary["trials"]:
            raise ConfigError("trials", "evaluation chunks must be consecutive seed ranges")
    steps = max(p.episodes.coverage_curve.shape[1] for p in parts)

    def cat(get, time_axis: bool = False) -> np.ndarray:
        arrays = [get(p) for p in parts]
        if time_axis:
            arrays = [_pad_steps(a, steps) for a in arrays]
        return np.concatenate(arrays, axis=0)

    ep = Episodes(
        **{
            name: cat(lambda p, n=name: getattr(p.episodes, n), name in _TIME_AXIS)
            for name in Episodes.__dataclass_fields__
        }
    )
    inst = Instances(
        **{n: cat(lambda p, n=n: getattr(p.instances, n)) for n in Instances.__dataclass_fields__}
    )
    extra: dict[str, Any] = {}
    if "optimal_horizons" in first:
        extra["optimal_horizons"] = [h for p in parts for h in p.summary["optimal_horizons"]]
    total = sum(p.summary["wall_s"] for p in parts) if wall_s is None else wall_s
    seen = cat(lambda p: p.seen)
    return _result(
        first["planner"],
        first["task"],
        first["seed"],
        ep,
        inst,
        seen,
        parts[0].sensors,
        total,
        extra,
    )


#: Episodes' arrays with a time axis (axis 1), which chunks may have of different lengths.
_TIME_AXIS = ("coverage_curve", "trail", "trail_active")


def _pad_steps(a: np.ndarray, steps: int) -> np.ndarray:
    if a.shape[1] == steps:
        return a
    pad = [(0, 0)] * a.ndim
    pad[1] = (0, steps - a.shape[1])
    return np.pad(a, pad, mode="edge")


def _result(
    planner: str,
    task: dict[str, Any],
    seed: int,
    episodes: Episodes,
    inst: Instances,
    seen: np.ndarray,
    sensors: np.ndarray,
    wall_s: float,
    extra: dict[str, Any],
) -> EvalResult:
    """The EvalResult of finished trials seed, seed + 1, ... (see `evaluate`'s fields)."""
    trials = len(episodes.completion_time)
    seeds = seed + np.arange(trials)
    lbs = lower_bounds(inst, sensors)
    times = episodes.completion_time.astype(np.float64)
    std = float(times.std(ddof=1)) if trials > 1 else 0.0
    half = float(stats.t.ppf(0.975, trials - 1) * std / np.sqrt(trials)) if trials > 1 else 0.0
    mean = float(times.mean())
    summary: dict[str, Any] = {
        "planner": planner,
        "trials": trials,
        "seed": seed,
        "completion_time_mean": mean,
        "completion_time_std": std,
        "completion_time_ci95": [mean - half, mean + half],
        "coverage_mean": float(episodes.coverage.mean()),
        "completed_fraction": float(episodes.completed.mean()),
        "path_length_mean": float(episodes.path_length.sum(axis=1).mean()),
        "redundancy_mean": float(episodes.redundant.mean()),
        "collisions_mean": float(episodes.collisions.mean()),
        "dropouts_mean": float(episodes.dropouts.mean()),
        "lower_bound_mean": float(lbs.mean()),
        "ratio_to_lb_mean": float((times / np.maximum(lbs, 1)).mean()),
        "completion_times": [int(v) for v in episodes.completion_time],
        "lower_bounds": [int(v) for v in lbs],
        "coverages": [float(v) for v in episodes.coverage],
        "seeds": [int(s) for s in seeds],
        "instances": [instance_digest(inst, e) for e in range(trials)],
        "wall_s": wall_s,
        "task": task,
        **extra,
    }
    return EvalResult(summary, episodes, inst, seen, sensors)


def _rollout_with_progress(env: CoverageEnv, plan: Any, seeds: np.ndarray, name: str) -> Episodes:
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    columns = (
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("steps, {task.fields[live]} trials running"),
        TimeElapsedColumn(),
    )
    with Progress(*columns, console=Console(stderr=True), transient=True) as bar:
        task = bar.add_task(f"eval {name}", total=env.config.max_steps, live=env.num_envs)

        def on_step(e: CoverageEnv) -> None:
            bar.update(task, completed=e.t, live=int((~e.done).sum()))

        return rollout(env, plan, seeds, on_step=on_step)


def print_report(result: EvalResult, console: Any = None) -> None:
    """The evaluation table and the task settings, with rich."""
    from rich.console import Console
    from rich.table import Table

    console = console or Console()
    s = result.summary
    lo, hi = s["completion_time_ci95"]
    table = Table(title=f"uavcover eval: {s['planner']}, {s['trials']} trials, seeds {s['seed']}..")
    table.add_column("metric")
    table.add_column("value", justify="right")
    rows = [
        (
            "completion time (steps)",
            f"{s['completion_time_mean']:.2f} ± {s['completion_time_std']:.2f}",
        ),
        ("95% interval of the mean", f"[{lo:.2f}, {hi:.2f}]"),
        ("coverage", f"{s['coverage_mean']:.4f}"),
        ("completed fraction", f"{s['completed_fraction']:.2f}"),
        ("path length (cells, team)", f"{s['path_length_mean']:.1f}"),
        ("redundant observations", f"{s['redundancy_mean']:.1f}"),
        ("collisions", f"{s['collisions_mean']:.2f}"),
        ("dropouts", f"{s['dropouts_mean']:.2f}"),
        ("lower bound LB (steps)", f"{s['lower_bound_mean']:.2f}"),
        ("T / LB", f"{s['ratio_to_lb_mean']:.3f}"),
    ]
    if "optimal_horizons" in s:
        rows.append(("T* (CP-SAT)", f"{np.mean(s['optimal_horizons']):.2f}"))
    rows.append(("wall time (s)", f"{s['wall_s']:.2f}"))
    for name, value in rows:
        table.add_row(name, value)
    console.print(table)
    task = ", ".join(f"{k}={v}" for k, v in s["task"].items() if k != "rewards")
    console.print(f"task: {task}")
