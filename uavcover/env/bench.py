"""`uavcover bench env`: the batched environment's throughput on random actions.

Each batched step computes the full observations of every agent. Episodes use the
training collision rule ("stop") so that agents stay in play; finished batches are reset
inside the timed loop, so the figure includes instance generation.
"""

from __future__ import annotations

import platform
import time
from typing import Any

import numpy as np

from uavcover.env.config import TaskConfig
from uavcover.env.core import CoverageEnv


def bench_env(
    envs: int = 256,
    agents: int = 3,
    size: int = 16,
    sensor: int = 7,
    steps: int = 500,
    seed: int = 0,
) -> dict[str, Any]:
    """Time `steps` batched steps; return agent-steps per second and the settings."""
    config = TaskConfig(size=size, agents=agents, sensors=(sensor,) * agents, collision="stop")
    env = CoverageEnv(config, envs)
    rng = np.random.default_rng(seed)
    actions = rng.integers(0, 9, size=(min(steps, 64), envs, agents))
    env.reset(seed)
    for i in range(3):  # warm-up: first-touch allocations
        env.step(actions[i])
    env.reset(seed)
    resets = 0
    start = time.perf_counter()
    for i in range(steps):
        env.step(actions[i % len(actions)])
        if env.done.all():
            env.reset(seed + (resets + 1) * envs)
            resets += 1
    elapsed = time.perf_counter() - start
    return {
        "benchmark": "env",
        "agent_steps_per_s": envs * agents * steps / elapsed,
        "env_steps_per_s": envs * steps / elapsed,
        "ms_per_batched_step": 1e3 * elapsed / steps,
        "envs": envs,
        "agents": agents,
        "size": size,
        "sensor": sensor,
        "steps": steps,
        "resets": resets,
        "seed": seed,
        "obs_dim": int(env.groups[0].obs_dim),
        "python": platform.python_version(),
        "numpy": np.__version__,
    }


def bench_pettingzoo(
    steps: int = 2000, size: int = 16, agents: int = 3, seed: int = 0
) -> dict[str, Any]:
    """Agent-steps per second through the PettingZoo ParallelEnv (one environment)."""
    from uavcover.env.pettingzoo_env import parallel_env

    env = parallel_env(size=size, agents=agents, collision="stop")
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    done_steps = 0
    agent_steps = 0
    start = time.perf_counter()
    while done_steps < steps:
        if not env.agents:
            env.reset(seed=seed + done_steps)
        actions = {a: int(rng.integers(0, 9)) for a in env.agents}
        agent_steps += len(actions)
        env.step(actions)
        done_steps += 1
    elapsed = time.perf_counter() - start
    return {"agent_steps_per_s": agent_steps / elapsed, "size": size, "agents": agents}


def scaling_sweep(seed: int = 0) -> dict[str, Any]:
    """How the rate scales with grid side M and team size n (E = 256, k = 7)."""
    by_size = [bench_env(size=m, steps=200, seed=seed) for m in (16, 32, 64)]
    by_agents = [bench_env(agents=n, steps=200, seed=seed, size=32) for n in (2, 8, 32)]
    return {
        "by_size": [
            {"size": r["size"], "agent_steps_per_s": r["agent_steps_per_s"]} for r in by_size
        ],
        "by_agents": [
            {"agents": r["agents"], "size": r["size"], "agent_steps_per_s": r["agent_steps_per_s"]}
            for r in by_agents
        ],
        "pettingzoo": bench_pettingzoo(seed=seed),
    }


def print_report(result: dict[str, Any]) -> None:
    """Print a benchmark result as a short table."""
    from rich.console import Console
    from rich.table import Table

    console = Console()
    table = Table(title="uavcover bench env", show_header=True)
    table.add_column("setting")
    table.add_column("value", justify="right")
    for key in ("envs", "agents", "size", "sensor", "steps", "resets", "seed", "obs_dim"):
        table.add_row(key, str(result[key]))
    table.add_row("ms per batched step", f"{result['ms_per_batched_step']:.3f}")
    table.add_row("env-steps/s", f"{result['env_steps_per_s']:,.0f}")
    table.add_row("[bold]agent-steps/s", f"[bold]{result['agent_steps_per_s']:,.0f}")
    console.print(table)
    if "scaling" in result:
        sc = result["scaling"]
        t2 = Table(title="scaling (E = 256, k = 7)")
        t2.add_column("case")
        t2.add_column("agent-steps/s", justify="right")
        for r in sc["by_size"]:
            t2.add_row(f"M = {r['size']}, n = 3", f"{r['agent_steps_per_s']:,.0f}")
        for r in sc["by_agents"]:
            t2.add_row(f"M = {r['size']}, n = {r['agents']}", f"{r['agent_steps_per_s']:,.0f}")
        t2.add_row(
            "PettingZoo ParallelEnv (E = 1)", f"{sc['pettingzoo']['agent_steps_per_s']:,.0f}"
        )
        console.print(t2)
