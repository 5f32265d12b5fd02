"""`uavcover bench train`: the shipped training recipe's throughput on the default task.

It trains `EmacConfig.ppo()` (what `uavcover train --algo emac-ppo` runs) for a fixed
number of episodes with the greedy evaluations off, after a short warm-up run that
compiles the environment's kernels, and reports agent-steps per second of the whole
loop and how the wall time splits between collecting episodes (env steps, features,
acting) and updating (returns, advantages, PPO epochs). With `overlap` (the preset) the
next batch is collected on a second thread while this one updates, so the two busy
times add up to more than the wall time.
"""

from __future__ import annotations

import platform
from typing import Any

import torch

from uavcover.learn.emac import EmacConfig, train


def bench_train(episodes: int = 4096, seed: int = 0, **changes: Any) -> dict[str, Any]:
    """Train the shipped recipe for `episodes` episodes; return its throughput figures.

    changes: EmacConfig fields to override (e.g. envs=512), reported in the settings.
    """
    base = EmacConfig.ppo(**changes)
    never = 10**12  # no greedy evaluation inside the timed run
    warm = EmacConfig.ppo(
        **{**changes, "episodes": base.envs, "eval_every": never, "eval_episodes": 2}
    )
    train(warm)
    cfg = EmacConfig.ppo(
        **{**changes, "episodes": episodes, "seed": seed, "eval_every": never, "eval_episodes": 2}
    )
    last: dict[str, float] = {}
    result = train(cfg, lambda s: last.update(s))
    loop_s = last.get("collect_s", 0.0) + last.get("update_s", 0.0)
    return {
        "agent_steps_per_s": result.agent_steps / result.wall_s,
        "agent_steps": result.agent_steps,
        "episodes": result.episodes,
        "wall_s": result.wall_s,
        "collect_s": last.get("collect_s", 0.0),
        "update_s": last.get("update_s", 0.0),
        "collect_share": last.get("collect_s", 0.0) / loop_s if loop_s else 0.0,
        "collect_agent_steps_per_s": result.agent_steps / max(last.get("collect_s", 1e-9), 1e-9),
        "settings": {
            "algo": "emac-ppo",
            "task": cfg.task().describe(),
            "envs": cfg.envs,
            "epochs": cfg.epochs,
            "minibatches": cfg.minibatches,
            "overlap": cfg.overlap,
            "bf16": cfg.bf16,
            "embed_dim": cfg.embed_dim,
            "hidden": cfg.hidden,
            "seed": seed,
            "torch_threads": cfg.torch_threads,
            "torch": torch.__version__,
            "python": platform.python_version(),
            "machine": platform.machine(),
        },
    }


def print_bench_train(report: dict[str, Any]) -> None:
    """The report as a few lines of text."""
    s = report["settings"]
    print(
        f"bench train: emac-ppo, {report['episodes']} episodes, E = {s['envs']}, "
        f"{s['epochs']} epochs x {s['minibatches']} mini-batches, "
        f"embedding {s['embed_dim']} and head {s['hidden']} wide, "
        f"overlap {'on' if s['overlap'] else 'off'}, bf16 {'on' if s['bf16'] else 'off'}, "
        f"seed {s['seed']}, {s['torch_threads']} torch thread(s), torch {s['torch']}"
    )
    print(f"  agent_steps_per_s  {report['agent_steps_per_s']:>12,.0f}  (collect + update)")
    print(
        f"  collect            {report['collect_s']:>10.1f} s  "
        f"({100 * report['collect_share']:.0f} %, "
        f"{report['collect_agent_steps_per_s']:,.0f} agent-steps/s)"
    )
    print(f"  update             {report['update_s']:>10.1f} s")
    if s["overlap"]:  # the two stages ran side by side: their sum exceeds the wall time
        both = max(0.0, report["collect_s"] + report["update_s"] - report["wall_s"])
        print(f"  overlapped         {both:>10.1f} s  (collect ran beside the update)")
    print(f"  agent steps        {report['agent_steps']:>12,}  in {report['wall_s']:.1f} s")
