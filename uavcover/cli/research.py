"""The researcher's commands: `eval`, `train`, `reproduce` and `bench env`."""

from __future__ import annotations

import json
from typing import Annotated, Any

import typer

from uavcover.cli.app import app, bench_app
from uavcover.cli.common import fail, git_revision, parse_sensors
from uavcover.errors import InputError

#: `--ray ADDRESS` and `--workers N`, as eval, reproduce and sweep take them (docs/cluster.md).
RayOption = Annotated[
    str | None,
    typer.Option(
        metavar="ADDRESS",
        help="Run on Ray: local (a runtime on this machine), auto (the cluster `ray start` "
        "made) or ray://HOST:PORT; needs uavcover\\[cluster]. See docs/cluster.md.",
    ),
]
WorkersOption = Annotated[
    int | None,
    typer.Option(help="With --ray: CPUs to use at most (local: the runtime's CPUs; default all)."),
]


@bench_app.command("env")
def bench_env(
    envs: Annotated[int, typer.Option(help="Environments stepped at once (E).")] = 256,
    agents: Annotated[int, typer.Option(help="Agents per environment (n).")] = 3,
    size: Annotated[int, typer.Option(help="Grid side M.")] = 16,
    sensor: Annotated[int, typer.Option(help="Sensor side k for every agent.")] = 7,
    steps: Annotated[int, typer.Option(help="Batched steps to time.")] = 500,
    seed: Annotated[int, typer.Option(help="Seed of instances and random actions.")] = 0,
    scaling: Annotated[
        bool, typer.Option(help="Also sweep M (16..64), n (2..32) and PettingZoo.")
    ] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Step random actions with full observations; print agent-steps per second."""
    from uavcover.env.bench import bench_env as run
    from uavcover.env.bench import scaling_sweep

    try:
        result = run(envs=envs, agents=agents, size=size, sensor=sensor, steps=steps, seed=seed)
        if scaling:
            result["scaling"] = scaling_sweep(seed=seed)
    except InputError as err:
        fail(str(err))
    if as_json:
        typer.echo(json.dumps(result))
        return
    from uavcover.env.bench import print_report

    print_report(result)


@bench_app.command("train")
def bench_train(
    episodes: Annotated[int, typer.Option(help="Training episodes to time.")] = 4096,
    envs: Annotated[
        int | None, typer.Option(help="Parallel environments E (default: the recipe's).")
    ] = None,
    seed: Annotated[int, typer.Option(help="Seed of the timed run.")] = 0,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    set_: Annotated[
        list[str] | None,
        typer.Option(
            "--set",
            help="Change a recipe setting as NAME=VALUE, e.g. --set epochs=4 --set "
            "overlap=false (repeatable; as `uavcover train --set`).",
        ),
    ] = None,
) -> None:
    """Train the shipped emac-ppo recipe on the default task; print agent-steps per second
    for the whole loop and the split between collecting episodes and updating."""
    from uavcover.learn.bench import bench_train as run
    from uavcover.learn.bench import print_bench_train
    from uavcover.learn.runner import make_config

    if episodes < 1:
        fail("--episodes must be at least 1")
    if envs is not None and envs < 1:
        fail("--envs must be at least 1")
    changes = _parse_settings(set_ or [])
    _refuse_own_options(changes, {k: TRAIN_OPTIONS[k] for k in ("episodes", "envs", "seed")})
    changes |= {} if envs is None else {"envs": envs}
    try:
        make_config("emac-ppo", **changes)  # the same checks as `uavcover train --set`
    except InputError as err:
        fail(str(err))
        return
    report = run(episodes=episodes, seed=seed, **changes)
    if as_json:
        typer.echo(json.dumps(report))
        return
    print_bench_train(report)


@bench_app.command("families")
def bench_families(
    planner: Annotated[
        list[str] | None,
        typer.Option(
            help="Planner to run (repeatable; default emac, frontier, frontier-plus, nrl, "
            "lawnmower)."
        ),
    ] = None,
    trials: Annotated[int, typer.Option(help="Paired trials per family.")] = 100,
    seed: Annotated[int, typer.Option(help="Seed of the first trial (held out: not 0-99).")] = 5000,
    policy: Annotated[
        str | None, typer.Option(help="Checkpoint for the learned planners (default builtin).")
    ] = None,
    family: Annotated[
        list[str] | None, typer.Option(help="Only families whose name contains this.")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Every planner on every task family (paired seeds); print a Markdown table."""
    import uavcover.learn  # noqa: F401  (registers the learned planners: emac, iac, iql)
    from uavcover.planners.base import planner_info, planner_names
    from uavcover.planners.families import markdown_table, run_families

    names = planner or ["emac", "frontier", "frontier-plus", "nrl", "lawnmower"]
    known = planner_names()
    for name in names:
        if name not in known:
            fail(f"unknown planner {name!r}; use one of: {', '.join(known)}")
    if trials < 1:
        fail("--trials must be at least 1")
    options = {
        n: {"policy": policy} for n in names if policy is not None and planner_info(n).learned
    }
    try:
        rows = run_families(names, trials, seed, options, family)
    except InputError as err:
        fail(str(err))
    if as_json:
        typer.echo(json.dumps({"rows": rows, "trials": trials, "seed": seed}))
        return
    typer.echo(f"families: {trials} paired trials each from seed {seed}; planners {names}")
    typer.echo(markdown_table(rows))


@app.command("eval")
def eval_(
    planner: Annotated[
        str, typer.Option(help="Planner name: nrl, frontier, lawnmower, random, optimal.")
    ],
    trials: Annotated[int, typer.Option(help="Trials; trial i uses seed SEED + i (paired).")] = 100,
    seed: Annotated[int, typer.Option(help="Seed of the first trial.")] = 0,
    size: Annotated[int, typer.Option(help="Grid side M.")] = 16,
    agents: Annotated[
        int | None, typer.Option(help="Team size n (default 3, or the length of --sensors).")
    ] = None,
    sensors: Annotated[
        str | None, typer.Option(help="Sensor side k per agent, e.g. 7,7,9 (default 7 each).")
    ] = None,
    obstacle_density: Annotated[float, typer.Option(help="Fraction of obstacle cells.")] = 0.1,
    max_steps: Annotated[int, typer.Option(help="Episode timeout (steps).")] = 100,
    comm_delay: Annotated[int, typer.Option(help="Communication delay d (steps).")] = 0,
    wind: Annotated[float, typer.Option(help="Wind turbulence probability p.")] = 0.0,
    drop_agents: Annotated[int, typer.Option(help="Agents that drop out during the episode.")] = 0,
    dropout_prob: Annotated[float, typer.Option(help="Per-step dropout probability.")] = 0.0,
    policy: Annotated[
        str | None, typer.Option(help="Checkpoint of a learned planner (learned planners only).")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    plot: Annotated[
        str | None, typer.Option(metavar="PNG", help="Draw trial 0's paths to this PNG.")
    ] = None,
    ray: RayOption = None,
    workers: WorkersOption = None,
) -> None:
    """Evaluate a planner on the gridworld task (evaluation collision mode: deactivate)."""
    import uavcover.learn  # noqa: F401  (registers the learned planners: emac, iac, iql)
    from uavcover.env.config import TaskConfig
    from uavcover.planners import planner_info
    from uavcover.planners.evaluate import evaluate, print_report

    try:
        info = planner_info(planner)
        if policy is not None and not info.learned:
            fail(f"--policy: planner {planner!r} is not learned and takes no policy")
        if plot is not None and not plot.lower().endswith(".png"):
            fail(f"--plot: {plot!r} should be a .png file")
        ks = parse_sensors(sensors)
        config = TaskConfig(
            size=size,
            agents=agents if agents is not None else (len(ks) if ks else 3),
            sensors=ks,
            obstacle_density=obstacle_density,
            max_steps=max_steps,
            collision="deactivate",
            comm_delay=comm_delay,
            wind=wind,
            drop_agents=drop_agents,
            dropout_prob=dropout_prob,
        )
        options = {"policy": policy} if policy is not None else {}
        if ray is None and workers is None:
            result = evaluate(planner, config, trials, seed, options, progress=not as_json)
        else:
            from uavcover.learn.cluster import evaluate_on, executor

            note = (lambda text: typer.echo(f"note: {text}", err=True)) if not as_json else None
            with executor(ray, workers) as ex:
                result = evaluate_on(ex, planner, config, trials, seed, options, note)
    except InputError as err:
        fail(str(err))
        return
    if plot is not None:
        from uavcover.planners.plot import plot_paths

        plot_paths(result, plot)
    if as_json:
        typer.echo(json.dumps(result.summary))
        return
    print_report(result)
    if plot is not None:
        typer.echo(f"paths of trial 0: {plot}")


@app.command("train")
def train_(
    algo: Annotated[
        str,
        typer.Option(help="Algorithm: emac (the paper's), emac-ppo (shipped), iac, iac-ppo, iql."),
    ],
    size: Annotated[int | None, typer.Option(help="Grid side M (default 16).")] = None,
    agents: Annotated[int | None, typer.Option(help="Team size n (default 3).")] = None,
    sensors: Annotated[
        str | None, typer.Option(help="Sensor side k per agent, e.g. 7,7,9.")
    ] = None,
    obstacle_density: Annotated[
        float | None, typer.Option(help="Fraction of obstacle cells.")
    ] = None,
    max_steps: Annotated[int | None, typer.Option(help="Episode timeout (steps).")] = None,
    episodes: Annotated[int | None, typer.Option(help="Training episodes (default 15000).")] = None,
    envs: Annotated[int | None, typer.Option(help="Parallel environments per batch.")] = None,
    seed: Annotated[int, typer.Option(help="Seed of parameters, sampling and instances.")] = 0,
    time_limit: Annotated[
        float | None, typer.Option(help="Stop after this many seconds of training.")
    ] = None,
    eval_every: Annotated[
        int | None, typer.Option(help="Episodes between greedy evaluations.")
    ] = None,
    out: Annotated[
        str | None, typer.Option(help="Output folder (default logs/train-ALGO-TIME).")
    ] = None,
    set_: Annotated[
        list[str] | None,
        typer.Option(
            "--set",
            help="Any other config field as NAME=VALUE, e.g. --set entropy_coef=0.02 "
            "--set teammates=false (repeatable; see docs/learning.md).",
        ),
    ] = None,
) -> None:
    """Train a policy: progress bar, curve.csv, curve.png and a checkpoint policy.pt."""
    import time as _time
    from pathlib import Path

    from uavcover.learn.runner import make_config, run

    ks = parse_sensors(sensors)
    extra = _parse_settings(set_ or [])
    _refuse_own_options(extra, TRAIN_OPTIONS)
    try:
        config = make_config(
            algo,
            **extra,
            size=size,
            agents=agents if agents is not None else (len(ks) if ks else None),
            sensors=ks,
            obstacle_density=obstacle_density,
            max_steps=max_steps,
            episodes=episodes,
            envs=envs,
            seed=seed,
            time_limit_s=time_limit,
            eval_every=eval_every,
        )
    except InputError as err:
        fail(str(err))
        return
    folder = Path(out) if out else Path("logs") / f"train-{algo}-{_time.strftime('%Y%m%d-%H%M%S')}"
    summary = run(algo, config, folder)
    typer.echo(
        f"{algo}: {summary['episodes']} episodes in {summary['wall_s']:.0f} s "
        f"({summary['agent_steps_per_s']:,.0f} agent-steps/s); greedy completion "
        f"{summary['final_eval_completion']:.2f} steps, "
        f"coverage {summary['final_eval_coverage']:.3f}"
        + (
            f"; kept the best, {summary['kept_eval_completion']:.2f} steps at "
            f"{summary['kept_at_episodes']:.0f} episodes"
            if "kept_eval_completion" in summary
            else ""
        )
        + (
            f" (families score {summary['kept_families_score']:.3f} of frontier's)"
            if "kept_families_score" in summary
            else ""
        )
    )
    typer.echo(f"checkpoint: {folder / 'policy.pt'}  curve: {folder / 'curve.png'}")


#: config fields `uavcover train` sets by an option of their own, and that option
TRAIN_OPTIONS = {
    "size": "--size",
    "agents": "--agents",
    "sensors": "--sensors",
    "obstacle_density": "--obstacle-density",
    "max_steps": "--max-steps",
    "episodes": "--episodes",
    "envs": "--envs",
    "seed": "--seed",
    "time_limit_s": "--time-limit",
    "eval_every": "--eval-every",
}


def _refuse_own_options(settings: dict[str, Any], options: dict[str, str]) -> None:
    """A --set NAME that has its own option is an error naming that option (exit 2)."""
    for name in settings:
        if name in options:
            fail(f"--set {name}: set it with {options[name]} instead")


def _parse_settings(items: list[str]) -> dict[str, Any]:
    """NAME=VALUE pairs; VALUE is read as JSON (numbers, true/false) or else as text."""
    import json

    out: dict[str, Any] = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            fail(f"--set {item!r}: expected NAME=VALUE, e.g. --set entropy_coef=0.02")
        try:
            out[name.strip()] = json.loads(value)
        except ValueError:
            out[name.strip()] = value
    return out


@app.command("reproduce")
def reproduce_(
    table: Annotated[
        list[int] | None, typer.Option(help="Table(s) 1-5 to regenerate (default: all).")
    ] = None,
    quick: Annotated[bool, typer.Option(help="A reduced run that finishes in minutes.")] = False,
    algo: Annotated[str, typer.Option(help="EMAC variant of the EMAC rows.")] = "emac-ppo",
    episodes: Annotated[int | None, typer.Option(help="Training episodes per policy.")] = None,
    trials: Annotated[int | None, typer.Option(help="Evaluation trials per row.")] = None,
    work: Annotated[str, typer.Option(help="Folder of trained policies and finished rows.")] = (
        "logs/reproduce"
    ),
    report: Annotated[
        str | None, typer.Option(help="Markdown report (default WORK/report.md).")
    ] = None,
    ray: RayOption = None,
    workers: WorkersOption = None,
) -> None:
    """Regenerate the paper's tables beside the paper's numbers (resumable)."""
    import dataclasses
    from pathlib import Path

    from uavcover.learn.reproduce import Budget, run_tables
    from uavcover.learn.reproduce import report as make_report

    tables = sorted(set(table or [1, 2, 3, 4, 5]))
    if any(t not in (1, 2, 3, 4, 5) for t in tables):
        fail(f"--table: {tables} must be between 1 and 5")
    budget = Budget.quick() if quick else Budget()
    changes = {k: v for k, v in (("episodes", episodes), ("trials", trials)) if v is not None}
    budget = dataclasses.replace(budget, **changes)
    work_dir = Path(work)
    commit = git_revision(short=True)
    from uavcover.learn.cluster import executor

    try:
        with executor(ray, workers) as ex:
            results = run_tables(tables, work_dir, budget, algo, on_row=typer.echo, ex=ex)
    except InputError as err:
        fail(str(err))
        return
    text = make_report(results, budget, commit, algo)
    out = Path(report) if report else work_dir / "report.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    typer.echo(text)
    typer.echo(f"report: {out}")
