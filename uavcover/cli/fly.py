"""`uavcover fly`: fly a mission over MAVLink (or on the built-in simulator)."""

from __future__ import annotations

import json
import math
import sys
from typing import TYPE_CHECKING, Annotated

import typer

from uavcover.cli.app import app
from uavcover.cli.common import default_out_dir, fail, read_signing_key
from uavcover.errors import InputError

if TYPE_CHECKING:
    import contextlib
    from pathlib import Path

    from uavcover.link.fly import FlightResult
    from uavcover.record.live import LiveServer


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
            fail(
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
    live: Annotated[
        str | None,
        typer.Option(
            metavar="[HOST:]PORT",
            help="Serve the flight live to Foxglove over WebSocket, e.g. 8765 (host 127.0.0.1).",
        ),
    ] = None,
    world: Annotated[
        str | None,
        typer.Option(
            metavar="WORLD.geojson",
            help="--sim: obstacles the planner does not know, which the vehicles hit and sense.",
        ),
    ] = None,
    obstacle_range: Annotated[
        float | None,
        typer.Option(metavar="M", help="--world: the distance sensor's range (2.5 cells)."),
    ] = None,
    ignore_obstacles: Annotated[
        bool,
        typer.Option(help="Fly blind to the vehicles' OBSTACLE_DISTANCE (to compare)."),
    ] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Upload and fly the mission over MAVLink (or on the simulator), react, record to MCAP."""
    import contextlib
    import dataclasses
    from pathlib import Path

    from uavcover.errors import LinkError
    from uavcover.link.fly import FlyOptions, fly
    from uavcover.mission import load_mission
    from uavcover.mission.outdir import require_empty_dir
    from uavcover.record.live import parse_address

    if (world is not None or obstacle_range is not None) and not sim:
        fail("--world: the world is the simulator's (the ground never reads it); add --sim")
    _check_flags(mode, sim, connect, kill, sim_autopilot, speedup, time_limit, loss_timeout)
    try:
        address = None if live is None else parse_address(live)
        mission = load_mission(mission_file)
        if policy is not None:
            mission = dataclasses.replace(mission, policy=policy)
        key = read_signing_key(signing_key_file)
        faults = _kill_faults(kill or [], [v.id for v in mission.team])
        out_dir = Path(out) if out else default_out_dir(mission.output, f"{mission.name}-fly")
        require_empty_dir(out_dir)
    except InputError as err:
        fail(str(err))
    options = FlyOptions(
        mode=mode,
        planner=planner,
        time_limit_s=time_limit,
        loss_timeout_s=loss_timeout,
        signing_key=key,
        land_timeout_s=max(60.0, 3600.0 / speedup) if sim else 600.0,
        sense_obstacles=not ignore_obstacles,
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

            try:  # a bad world file is one line and exit 2, before anything is written
                config = flight_sim_config(
                    len(mission.team), mission.home[0], mission.home[1], speedup,
                    mission.wind_speed_m_s, mission.wind_from_deg, mission.turbulence,
                    signing_key=key, autopilot=sim_autopilot, world=world,
                    obstacle_range_m=obstacle_range, cell_m=mission.cell_size_m,
                    endurance_s=tuple(v.endurance_s for v in mission.team),
                    cruise_m_s=mission.speed_m_s,
                )  # fmt: skip
            except ValueError as err:
                fail(str(err))
            simulator = stack.enter_context(Simulator(config))
            urls = [e.url for e in simulator.endpoints]
            on_tick = FlightFaults(simulator, faults)
        if address is not None:
            options = dataclasses.replace(options, sinks=(_serve(stack, address, out_dir),))

        display = None
        if not as_json and sys.stdout.isatty():
            from uavcover.link.display import LiveDisplay

            display = stack.enter_context(LiveDisplay(mission.name))
        try:
            on_status = display.update if display else None
            result = fly(mission, urls, out_dir, options, meta, on_status, on_tick)
        except InputError as err:
            fail(str(err))
            return
        except LinkError as err:
            typer.echo(f"error: {err}", err=True)
            raise typer.Exit(code=1) from None
        # the simulator's own account of what it lost, beside what the ground concluded
        sim_lost = (
            {mission.team[v.index].id: v.lost_reason for v in simulator.vehicles if not v.alive}
            if sim
            else None
        )
    if as_json:
        extra = {} if sim_lost is None else {"sim_lost": sim_lost}
        typer.echo(json.dumps({"log": str(result.log_path), **result.outcome(), **extra}))
    else:
        _print_outcome(mission.name, result)
        for vid, why in (sim_lost or {}).items():
            typer.echo(f"  simulator: {vid} {why}")
    if result.interrupted:
        raise typer.Exit(code=130)


def _serve(stack: contextlib.ExitStack, address: tuple[str, int], out_dir: Path) -> LiveServer:
    """Start the live server (closed with the stack) and say where to point Foxglove."""
    from uavcover.record.live import LiveServer

    try:
        server = stack.enter_context(LiveServer(*address))
    except InputError as err:
        fail(str(err))
    typer.echo(
        f"live: {server.url} (Foxglove: Open connection > Foxglove WebSocket; "
        f"layout: {out_dir / 'layout.json'})",
        err=True,
    )
    return server


def _check_flags(
    mode: str,
    sim: bool,
    connect: list[str] | None,
    kill: list[str] | None,
    sim_autopilot: str,
    speedup: float,
    time_limit: float,
    loss_timeout: float,
) -> None:
    """Fail (exit 2) on a flag that is wrong alone or with the others."""
    if mode not in ("static", "reactive"):
        fail(f"--mode: {mode!r} is not static or reactive")
    if sim == bool(connect):
        fail("give --sim or --connect URL (one per vehicle), not both and not neither")
    if kill and not sim:
        fail("--kill: faults are injected by the simulator; use it with --sim")
    if sim_autopilot not in ("px4", "ardupilot"):
        fail(f"--sim-autopilot: {sim_autopilot!r} is not px4 or ardupilot")
    if sim_autopilot != "px4" and not sim:
        fail("--sim-autopilot: the autopilot is the simulator's; use it with --sim")
    if not (math.isfinite(speedup) and 0 < speedup <= 200):
        fail(f"--speedup: {speedup} is not in (0, 200]")
    if not (math.isfinite(time_limit) and time_limit > 0):
        fail(f"--time-limit: {time_limit} must be a positive number of seconds")
    if not (math.isfinite(loss_timeout) and loss_timeout > 0):
        fail(f"--loss-timeout: {loss_timeout} must be a positive number of seconds")


def _print_outcome(name: str, result: FlightResult) -> None:
    """The flight's outcome in a few lines: how it ended, coverage, losses, the log."""
    o = result.outcome()
    done = f"full coverage after {o['completion_s']:.1f} s" if o["completed"] else "not complete"
    typer.echo(
        f"{name}: {o['mode']} flight ({result.planner}) ended: {o['end_reason']}; "
        f"coverage {o['covered_fraction']:.3f}, {done}; flight {o['flight_s']:.1f} s; "
        f"{len(o['losses'])} lost, {o['replans']} re-plans"
    )
    for loss in o["lost"]:
        typer.echo(f"  lost {loss['vehicle']} at {loss['at_s']} s: {loss['why']}")
    obs = o["obstacles"]
    if obs.get("scans"):
        first = "" if obs["first_s"] is None else f", the first at {obs['first_s']} s"
        typer.echo(f"  obstacles: {obs['cells']} cells sensed{first}")
    typer.echo(f"log: {result.log_path}")
