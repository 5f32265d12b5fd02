"""`uavcover train`: run one algorithm with a progress bar and write its outputs.

Outputs in DIR: `policy.pt` (checkpoint with its config; `torch.load(weights_only=True)`),
`policy.npz` (EMAC: the actor as arrays, which plans without torch),
`curve.csv` (every eval_every episodes: mean completion time and coverage of greedy
episodes), `curve.png` (the paper's training figure) and `train.json` (settings, timing,
throughput).
"""

from __future__ import annotations

import json
import platform
from dataclasses import fields
from pathlib import Path
from typing import Any

import torch

from uavcover.learn import emac, iac, iql
from uavcover.learn.common import (
    config_dict,
    plain_data,
    plot_curves,
    row_score,
    save_checkpoint,
)
from uavcover.learn.npactor import export_actor

ALGORITHMS = ("emac", "emac-ppo", "iac", "iac-ppo", "iql")


def make_config(algo: str, **settings: Any):
    """The config dataclass of `algo` with `settings` (None values keep the defaults)."""
    settings = {k: v for k, v in settings.items() if v is not None}
    if algo == "emac":
        cls, build = emac.EmacConfig, emac.EmacConfig
    elif algo == "emac-ppo":
        cls, build = emac.EmacConfig, emac.EmacConfig.ppo
    elif algo == "iac":
        cls, build = iac.IacConfig, iac.IacConfig
    elif algo == "iac-ppo":
        cls, build = iac.IacConfig, iac.IacConfig.ppo
    elif algo == "iql":
        cls, build = iql.IqlConfig, iql.IqlConfig
    else:
        from uavcover.errors import ConfigError

        raise ConfigError(
            "algo", f"unknown algorithm {algo!r}", f"use one of {', '.join(ALGORITHMS)}"
        )
    names = {f.name for f in fields(cls)}
    unknown = sorted(set(settings) - names)
    if unknown:
        from uavcover.errors import ConfigError

        raise ConfigError("train", f"{algo} has no setting {unknown[0]!r}")
    defaults = {f.name: f.default for f in fields(cls)}
    for name, value in settings.items():
        _check_type(algo, name, value, defaults[name])
    if "sensors" in settings and settings["sensors"] is not None:
        settings["sensors"] = tuple(settings["sensors"])
    cfg = build(**settings)
    cfg.task()  # validate the task now, before any work
    return cfg


def _check_type(algo: str, name: str, value: Any, default: Any) -> None:
    """A setting must have its default's type (an int may stand for a float)."""
    from uavcover.errors import ConfigError

    if isinstance(default, bool):
        ok = isinstance(value, bool)
    elif isinstance(default, (int, float)):
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        ok = ok and (isinstance(default, float) or float(value).is_integer())
    elif isinstance(default, str):
        ok = isinstance(value, str)
    else:
        return  # tuples, None defaults and nested configs are checked by the task itself
    if not ok:
        kind = {bool: "true or false", int: "an integer", float: "a number", str: "text"}
        raise ConfigError(
            "train", f"{algo} setting {name!r} must be {kind[type(default)]}, got {value!r}"
        )


def run(algo: str, config: Any, out: Path, show_progress: bool = True) -> dict[str, Any]:
    """Train `algo` with `config`, write the outputs into `out`, return the summary."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    module = {"iac": iac, "iql": iql}.get(algo.split("-")[0], emac)
    out.mkdir(parents=True, exist_ok=True)
    with Progress(
        TextColumn(f"[bold]{algo}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("episodes  completion {task.fields[completion]:.1f}"),
        TextColumn("coverage {task.fields[coverage]:.3f}"),
        TimeElapsedColumn(),
        disable=not show_progress,
    ) as bar:
        task_id = bar.add_task(
            "train", total=config.episodes, completion=float("nan"), coverage=0.0
        )

        def progress(stats: dict[str, float]) -> None:
            bar.update(
                task_id,
                completed=stats["episodes"],
                completion=stats["completion"],
                coverage=stats["coverage"],
            )

        result = module.train(config, progress)
    task = config.task()
    meta = {
        "episodes": result.episodes,
        "agent_steps": result.agent_steps,
        "wall_s": round(result.wall_s, 2),
        "agent_steps_per_s": round(result.agent_steps / max(result.wall_s, 1e-9), 1),
        "torch": str(torch.__version__),
        "python": platform.python_version(),
        "final_eval_completion": result.curve.rows[-1]["eval_completion"],
        "final_eval_coverage": result.curve.rows[-1]["eval_coverage"],
    }
    if getattr(config, "keep_best", False):  # the checkpoint is the best evaluation's actor
        kept = min(result.curve.rows, key=lambda r: row_score(r, config.max_steps))
        meta["kept_eval_completion"] = kept["eval_completion"]
        meta["kept_at_episodes"] = kept["episodes"]
        if "families_score" in kept:
            meta["kept_families_score"] = round(kept["families_score"], 4)
    save_checkpoint(out / "policy.pt", algo, config_dict(config), task, result.state(), meta)
    if algo.startswith("emac"):  # the actor as arrays: planning with it needs no torch
        header = {"algo": algo, "config": config_dict(config), "task": task.describe()}
        header["meta"] = meta
        export_actor(result.networks["actor"].state_dict(), plain_data(header), out / "policy.npz")
    result.curve.write_csv(out / "curve.csv")
    title = f"{algo}: greedy on {task.height}x{task.width}"
    if getattr(config, "task_mix", "none") != "none":
        title += f" (trained on task mix {config.task_mix})"
    plot_curves({algo: result.curve.rows}, out / "curve.png", title)
    summary = {"algo": algo, "config": config_dict(config), "task": task.describe(), **meta}
    (out / "train.json").write_text(json.dumps(summary, indent=2))
    return summary
