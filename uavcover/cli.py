"""The `uavcover` command line: thin typer commands over library functions.

This is the only module that reads flags and the environment and chooses paths. Errors a
user caused (`InputError`) print one line and exit with code 2.
"""

from __future__ import annotations

import json
import sys
from typing import Annotated, Any

import typer

from uavcover import __version__
from uavcover.errors import InputError

app = typer.Typer(
    name="uavcover",
    help="Coverage mission planning for heterogeneous UAV teams.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
bench_app = typer.Typer(help="Performance benchmarks (print their figures).", no_args_is_help=True)
app.add_typer(bench_app, name="bench")


def _fail(message: str) -> None:
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code=2)


def _parse_sensors(text: str | None) -> tuple[int, ...] | None:
    if text is None or text == "":
        return None
    try:
        return tuple(int(v) for v in text.split(","))
    except ValueError:
        _fail(f"--sensors: {text!r} is not a comma-separated list of odd integers (e.g. 7,7,9)")
    return None


@app.callback(invoke_without_command=True)
def _root(
    version: Annotated[bool, typer.Option("--version", help="Print the version and exit.")] = False,
) -> None:
    if version:
        typer.echo(__version__)
        raise typer.Exit()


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
        _fail(str(err))
    if as_json:
        typer.echo(json.dumps(result))
        return
    from uavcover.env.bench import print_report

    print_report(result)


# -- plan, inspect, bench plan (issue 5) --------------------------------------------------------
def _provenance() -> dict[str, str]:
    """Versions and git revision for the log's metadata (the CLI reads the environment)."""
    import platform
    import subprocess
    from importlib.metadata import PackageNotFoundError, version
    from pathlib import Path

    out = {"uavcover": __version__, "python": platform.python_version()}
    for dist in ("numpy", "shapely", "pyproj", "mcap", "pydantic"):
        try:
            out[dist] = version(dist)
        except PackageNotFoundError:
            out[dist] = "missing"
    try:
        repo = Path(__file__).resolve().parents[1]
        rev = subprocess.run(
            ["git", "-C", str(repo), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5
        )
        out["git_revision"] = rev.stdout.strip() if rev.returncode == 0 else "unknown"
    except (OSError, subprocess.SubprocessError):
        out["git_revision"] = "unknown"
    out["argv"] = " ".join(sys.argv)
    return out


@app.command("plan")
def plan(
    mission_file: Annotated[str, typer.Argument(metavar="MISSION.yaml", help="The mission file.")],
    out: Annotated[
        str | None, typer.Option(help="Output directory (default logs/<name>-<timestamp>/).")
    ] = None,
    planner: Annotated[
        list[str] | None,
        typer.Option("--planner", help="Plan with these (repeat); default: the file's."),
    ] = None,
    quiet: Annotated[bool, typer.Option(help="Print only the output directory.")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Rasterize the area, run the planners, write missions, GeoJSON, a map and the MCAP log."""
    import time
    from pathlib import Path

    from uavcover.mission import load_mission
    from uavcover.mission.plan import plan_mission

    try:
        mission = load_mission(mission_file)
        if out is None:
            stamp = time.strftime("%Y%m%d-%H%M%S", time.gmtime())
            out_dir = Path(mission.output or "logs") / f"{mission.name}-{stamp}"
        else:
            out_dir = Path(out)
        result = plan_mission(mission, out_dir, planners=planner or None, provenance=_provenance())
    except InputError as err:
        _fail(str(err))
        return
    if as_json:
        typer.echo(
            json.dumps(
                {
                    "out": str(result.out_dir),
                    "files": result.files,
                    "timings_s": result.timings_s,
                    "planners": [r.row() for r in result.runs.values()],
                }
            )
        )
    elif quiet:
        typer.echo(str(result.out_dir))
    else:
        from uavcover.mission.report import print_report

        print_report(result)


@app.command("inspect")
def inspect(
    log: Annotated[str, typer.Argument(metavar="LOG.mcap", help="An MCAP log.")],
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    plot: Annotated[str | None, typer.Option(help="Write a coverage-over-steps PNG here.")] = None,
    export_tlog: Annotated[
        str | None,
        typer.Option(metavar="TLOG", help="Write a flight log's MAVLink frames as a .tlog."),
    ] = None,
) -> None:
    """Summarize a log like `mcap info`, plus the mission outcome; recover crashed logs (exit 3)."""
    from uavcover.errors import LogError
    from uavcover.record import format_summary, read_summary

    try:
        summary = read_summary(log)
        if export_tlog:
            from uavcover.record.tlog import export_tlog as write_tlog

            summary["tlog_frames"] = write_tlog(log, export_tlog)
    except LogError as err:
        _fail(str(err))
        return
    if plot:
        from uavcover.mission.figure import plot_coverage

        plot_coverage(plot, summary)
    typer.echo(json.dumps(summary) if as_json else format_summary(summary))
    if summary["recovered"]:
        raise typer.Exit(code=3)


@bench_app.command("plan")
def bench_plan(
    missions: Annotated[
        list[str] | None,
        typer.Argument(help="Mission files (default: the example and large ones)."),
    ] = None,
    planner: Annotated[
        list[str] | None, typer.Option("--planner", help="Plan with these (repeat).")
    ] = None,
    end_to_end: Annotated[
        bool, typer.Option(help="Also time `uavcover plan` in a fresh interpreter.")
    ] = True,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Time the phases of `uavcover plan` (load, rasterize, plan, convert, write)."""
    from pathlib import Path

    from uavcover.mission.bench import bench_plan as run
    from uavcover.mission.bench import print_bench

    paths = (
        [Path(m) for m in missions]
        if missions
        else [Path("missions/example.yaml"), Path("missions/large.yaml")]
    )
    try:
        report = run(paths, planners=planner or None, end_to_end=end_to_end)
    except InputError as err:
        _fail(str(err))
        return
    if as_json:
        typer.echo(json.dumps(report))
    else:
        print_bench(report)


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
) -> None:
    """Evaluate a planner on the gridworld task (evaluation collision mode: deactivate)."""
    import uavcover.learn  # noqa: F401  (registers the learned planners: emac, iac, iql)
    from uavcover.env.config import TaskConfig
    from uavcover.planners import planner_info
    from uavcover.planners.evaluate import evaluate, print_report

    try:
        info = planner_info(planner)
        if policy is not None and not info.learned:
            _fail(f"--policy: planner {planner!r} is not learned and takes no policy")
        if plot is not None and not plot.lower().endswith(".png"):
            _fail(f"--plot: {plot!r} should be a .png file")
        ks = _parse_sensors(sensors)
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
        result = evaluate(planner, config, trials, seed, options, progress=not as_json)
    except InputError as err:
        _fail(str(err))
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


@app.command("sim")
def sim_(
    vehicles: Annotated[int, typer.Option(help="Number of vehicles; vehicle i has sysid i+1.")] = 1,
    home: Annotated[
        str | None,
        typer.Option(
            metavar="LAT,LON,ALT",
            help="Home of vehicle 1, ALT AMSL in m (default PX4 SITL's 47.397742,8.545594,488).",
        ),
    ] = None,
    spacing_m: Annotated[float, typer.Option(help="Vehicle i starts i*D m east of home.")] = 5.0,
    speedup: Annotated[float, typer.Option(help="Simulated seconds per wall second.")] = 1.0,
    wind_speed: Annotated[float, typer.Option(metavar="M_S", help="Mean wind speed.")] = 0.0,
    wind_from: Annotated[
        float, typer.Option(metavar="DEG", help="Direction the wind blows from.")
    ] = 270.0,
    turbulence: Annotated[float, typer.Option(help="Gust sigma / mean wind speed.")] = 0.0,
    seed: Annotated[int, typer.Option(help="Seed of the turbulence and packet loss.")] = 0,
    signing_key: Annotated[
        str | None, typer.Option(metavar="HEX", help="MAVLink 2 signing key (64 hex digits).")
    ] = None,
    bind: Annotated[str, typer.Option(help="Address the vehicles bind.")] = "127.0.0.1",
    link_loss_s: Annotated[
        float | None, typer.Option(help="RTL after this long without a GCS heartbeat.")
    ] = None,
    packet_loss: Annotated[float, typer.Option(help="Injected datagram loss, 0..1.")] = 0.0,
    kill: Annotated[
        list[str] | None,
        typer.Option(metavar="SYSID@SECONDS", help="That vehicle dies then (repeat)."),
    ] = None,
    autopilot: Annotated[
        str,
        typer.Option(
            metavar="px4|ardupilot",
            help="Autopilot the vehicles play: modes, HEARTBEAT, mission numbering.",
        ),
    ] = "px4",
    tcp: Annotated[
        int | None,
        typer.Option(
            metavar="PORT",
            help="Also serve MAVLink over TCP: vehicle i listens on PORT+10*i (SITL: 5760).",
        ),
    ] = None,
    world: Annotated[
        str | None,
        typer.Option(
            metavar="WORLD.geojson",
            help="Obstacles (footprints with height_m above home) the vehicles hit and sense.",
        ),
    ] = None,
    obstacle_range: Annotated[
        float | None,
        typer.Option(metavar="M", help="With --world: range of the distance sensor (50 m)."),
    ] = None,
) -> None:
    """Run the built-in MAVLink vehicle simulator (PX4 SITL ports) until Ctrl-C."""
    from sim.launch import config_from_options, run_until_interrupted

    try:
        config = config_from_options(
            vehicles=vehicles,
            home=home,
            spacing_m=spacing_m,
            speedup=speedup,
            wind_speed_m_s=wind_speed,
            wind_from_deg=wind_from,
            turbulence=turbulence,
            seed=seed,
            signing_key=signing_key,
            bind=bind,
            link_loss_s=link_loss_s,
            packet_loss=packet_loss,
            kill=kill,
            autopilot=autopilot,
            tcp_port=tcp,
            world=world,
            obstacle_range_m=obstacle_range,
        )
        run_until_interrupted(config, echo=typer.echo)
    except ValueError as err:
        _fail(str(err))
    except OSError as err:
        _fail(f"--bind/ports: cannot open the vehicles' ports on {bind} ({err.strerror})")


@bench_app.command("sim")
def bench_sim(
    vehicles: Annotated[int, typer.Option(help="Vehicles flying missions at once.")] = 8,
    seconds: Annotated[float, typer.Option(help="Simulated seconds to run.")] = 300.0,
    telemetry_hz: Annotated[float, typer.Option(help="Position/attitude stream rate.")] = 10.0,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Fly missions with full telemetry on one thread; print the real-time factor."""
    from sim.bench import bench_sim as run
    from sim.bench import print_report

    if not 1 <= vehicles <= 250:
        _fail(f"--vehicles: {vehicles} is not in 1..250")
    if not 1.0 <= seconds <= 36000.0:
        _fail(f"--seconds: {seconds} is not in 1..36000")
    try:
        result = run(vehicles=vehicles, sim_seconds=seconds, telemetry_hz=telemetry_hz)
    except ValueError as err:
        _fail(str(err))
        return
    if as_json:
        typer.echo(json.dumps(result))
    else:
        print_report(result)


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

    ks = _parse_sensors(sensors)
    extra = _parse_settings(set_ or [])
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
        _fail(str(err))
        return
    folder = Path(out) if out else Path("logs") / f"train-{algo}-{_time.strftime('%Y%m%d-%H%M%S')}"
    summary = run(algo, config, folder)
    typer.echo(
        f"{algo}: {summary['episodes']} episodes in {summary['wall_s']:.0f} s "
        f"({summary['agent_steps_per_s']:,.0f} agent-steps/s); greedy completion "
        f"{summary['final_eval_completion']:.2f} steps, "
        f"coverage {summary['final_eval_coverage']:.3f}"
    )
    typer.echo(f"checkpoint: {folder / 'policy.pt'}  curve: {folder / 'curve.png'}")


def _parse_settings(items: list[str]) -> dict[str, Any]:
    """NAME=VALUE pairs; VALUE is read as JSON (numbers, true/false) or else as text."""
    import json

    out: dict[str, Any] = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            _fail(f"--set {item!r}: expected NAME=VALUE, e.g. --set entropy_coef=0.02")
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
) -> None:
    """Regenerate the paper's tables beside the paper's numbers (resumable)."""
    import dataclasses
    import subprocess
    from pathlib import Path

    from uavcover.learn.reproduce import Budget, run_tables
    from uavcover.learn.reproduce import report as make_report

    tables = sorted(set(table or [1, 2, 3, 4, 5]))
    if any(t not in (1, 2, 3, 4, 5) for t in tables):
        _fail(f"--table: {tables} must be between 1 and 5")
    budget = Budget.quick() if quick else Budget()
    changes = {k: v for k, v in (("episodes", episodes), ("trials", trials)) if v is not None}
    budget = dataclasses.replace(budget, **changes)
    work_dir = Path(work)
    try:
        commit = (
            subprocess.run(
                ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=False
            ).stdout.strip()
            or "unknown"
        )
    except OSError:
        commit = "unknown"
    try:
        results = run_tables(tables, work_dir, budget, algo, on_row=typer.echo)
    except InputError as err:
        _fail(str(err))
        return
    text = make_report(results, budget, commit, algo)
    out = Path(report) if report else work_dir / "report.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    typer.echo(text)
    typer.echo(f"report: {out}")


# -- fly (issue 7) ------------------------------------------------------------------------------
def _kill_faults(texts: list[str], team_ids: list[str]) -> dict[int, float]:
    """['VEHICLE@SECONDS'] (team id or system id) -> {vehicle index: simulated time}."""
    out: dict[int, float] = {}
    for text in texts:
        who, sep, at = text.partition("@")
        index = team_ids.index(who) if who in team_ids else None
        if index is None and who.isdigit() and 1 <= int(who) <= len(team_ids):
            index = int(who) - 1
        try:
            t_s = float(at)
        except ValueError:
            t_s = -1.0
        if not sep or index is None or not t_s >= 0:
            _fail(
                f"--kill: {text!r} is not VEHICLE@SECONDS with VEHICLE one of "
                f"{', '.join(team_ids)} (or 1..{len(team_ids)}) and SECONDS >= 0"
            )
        out[index] = t_s
    return out


@app.command("fly")
def fly(
    mission_file: Annotated[str, typer.Argument(metavar="MISSION.yaml", help="The mission file.")],
    connect: Annotated[
        list[str] | None,
        typer.Option(
            "--connect",
            metavar="URL",
            help="A vehicle's MAVLink URL (repeat), e.g. udpin:0.0.0.0:14550.",
        ),
    ] = None,
    sim: Annotated[bool, typer.Option("--sim", help="Fly on the built-in simulator.")] = False,
    mode: Annotated[
        str, typer.Option(help="static (upload plans) or reactive (policy in the loop).")
    ] = ("static"),
    planner: Annotated[
        str | None, typer.Option(help="Planner flown (static) or deciding (reactive).")
    ] = None,
    speedup: Annotated[
        float, typer.Option(help="--sim: simulated seconds per wall second.")
    ] = 10.0,
    sim_autopilot: Annotated[
        str,
        typer.Option(metavar="px4|ardupilot", help="--sim: the autopilot the vehicles play."),
    ] = "px4",
    kill: Annotated[
        list[str] | None,
        typer.Option(
            metavar="VEHICLE@SECONDS",
            help="--sim: that vehicle (team id or sysid) dies at that flight time (repeat).",
        ),
    ] = None,
    out: Annotated[
        str | None, typer.Option(help="Output directory (default logs/<name>-fly-<timestamp>/).")
    ] = None,
    time_limit: Annotated[float, typer.Option(help="Flight seconds before the run ends.")] = 3600.0,
    loss_timeout: Annotated[
        float, typer.Option(help="Seconds without a heartbeat before a vehicle is lost.")
    ] = 3.0,
    signing_key_file: Annotated[
        str | None,
        typer.Option(help="Signing key file (else $UAVCOVER_SIGNING_KEY; 64 hex digits)."),
    ] = None,
    policy: Annotated[
        str | None, typer.Option(help="Checkpoint for a learned planner (overrides the file's).")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Upload and fly the mission over MAVLink (or on the simulator), react, record to MCAP."""
    import contextlib
    import math
    import os
    import time
    from pathlib import Path

    from uavcover.errors import LinkError
    from uavcover.link.fly import FlyOptions, fly
    from uavcover.link.signing import KEY_ENV, parse_key, read_key_file
    from uavcover.mission import load_mission

    if mode not in ("static", "reactive"):
        _fail(f"--mode: {mode!r} is not static or reactive")
    if sim == bool(connect):
        _fail("give --sim or --connect URL (one per vehicle), not both and not neither")
    if kill and not sim:
        _fail("--kill: faults are injected by the simulator; use it with --sim")
    if sim_autopilot not in ("px4", "ardupilot"):
        _fail(f"--sim-autopilot: {sim_autopilot!r} is not px4 or ardupilot")
    if sim_autopilot != "px4" and not sim:
        _fail("--sim-autopilot: the autopilot is the simulator's; use it with --sim")
    if not (math.isfinite(speedup) and 0 < speedup <= 200):
        _fail(f"--speedup: {speedup} is not in (0, 200]")
    if not (math.isfinite(time_limit) and time_limit > 0):
        _fail(f"--time-limit: {time_limit} must be a positive number of seconds")
    if not (math.isfinite(loss_timeout) and loss_timeout > 0):
        _fail(f"--loss-timeout: {loss_timeout} must be a positive number of seconds")
    try:
        mission = load_mission(mission_file)
        if policy is not None:
            import dataclasses

            mission = dataclasses.replace(mission, policy=policy)
        key = None
        if signing_key_file:
            key = read_key_file(signing_key_file)
        elif os.environ.get(KEY_ENV):
            key = parse_key(os.environ[KEY_ENV], KEY_ENV)
        faults = _kill_faults(kill or [], [v.id for v in mission.team])
        if out is None:
            stamp = time.strftime("%Y%m%d-%H%M%S", time.gmtime())
            out_dir = Path(mission.output or "logs") / f"{mission.name}-fly-{stamp}"
        else:
            out_dir = Path(out)
        if out_dir.exists() and (not out_dir.is_dir() or any(out_dir.iterdir())):
            _fail(f"--out: {out_dir} exists and is not empty; choose another")
    except InputError as err:
        _fail(str(err))
        return
    options = FlyOptions(
        mode=mode,
        planner=planner,
        time_limit_s=time_limit,
        loss_timeout_s=loss_timeout,
        signing_key=key,
        land_timeout_s=max(60.0, 3600.0 / speedup) if sim else 600.0,
    )
    meta = {
        "sim": str(sim),
        "speedup": f"{speedup:g}" if sim else "",
        "sim_autopilot": sim_autopilot if sim else "",
        "argv": " ".join(sys.argv),
    }
    with contextlib.ExitStack() as stack:
        urls = list(connect or [])
        on_tick = None
        if sim:
            from sim import Simulator
            from sim.launch import FlightFaults, flight_sim_config

            config = flight_sim_config(
                len(mission.team), mission.home[0], mission.home[1], speedup,
                mission.wind_speed_m_s, mission.wind_from_deg, mission.turbulence,
                signing_key=key, autopilot=sim_autopilot,
            )  # fmt: skip
            simulator = stack.enter_context(Simulator(config))
            urls = [e.url for e in simulator.endpoints]
            on_tick = FlightFaults(simulator, faults)

        display = None
        if not as_json and sys.stdout.isatty():
            from uavcover.link.display import LiveDisplay

            display = stack.enter_context(LiveDisplay(mission.name))
        try:
            on_status = display.update if display else None
            result = fly(mission, urls, out_dir, options, meta, on_status, on_tick)
        except InputError as err:
            _fail(str(err))
            return
        except LinkError as err:
            typer.echo(f"error: {err}", err=True)
            raise typer.Exit(code=1) from None
    if as_json:
        typer.echo(json.dumps({"log": str(result.log_path), **result.outcome()}))
    else:
        o = result.outcome()
        done = (
            f"full coverage after {o['completion_s']:.1f} s" if o["completed"] else "not complete"
        )
        typer.echo(
            f"{mission.name}: {mode} flight ({result.planner}) ended: {o['end_reason']}; "
            f"coverage {o['covered_fraction']:.3f}, {done}; flight {o['flight_s']:.1f} s; "
            f"{len(o['losses'])} lost, {o['replans']} re-plans"
        )
        for loss in o["losses"]:
            typer.echo(f"  lost {loss}")
        typer.echo(f"log: {result.log_path}")
    if result.interrupted:
        raise typer.Exit(code=130)


def main() -> None:
    """Console-script entry point."""
    try:
        app()
    except InputError as err:  # raised outside a command's own handling
        typer.echo(f"error: {err}", err=True)
        sys.exit(2)


if __name__ == "__main__":
    main()
