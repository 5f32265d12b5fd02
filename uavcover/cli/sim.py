"""`uavcover sim` and `uavcover bench sim`: the built-in MAVLink vehicle simulator."""

from __future__ import annotations

import json
from typing import Annotated

import typer

from uavcover.cli.app import app, bench_app
from uavcover.cli.common import fail, read_signing_key
from uavcover.errors import InputError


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
    signing_key_file: Annotated[
        str | None,
        typer.Option(help="Signing key file (else $UAVCOVER_SIGNING_KEY; 64 hex digits)."),
    ] = None,
    signing_key: Annotated[
        str | None,
        typer.Option(metavar="HEX", hidden=True, help="Refused: use --signing-key-file."),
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
    from uavcover.link.signing import KEY_ENV

    if signing_key is not None:
        # the old flag, refused with its replacement: a key in argv is readable by every
        # user of the machine (`ps`, /proc/PID/cmdline) and lands in shell histories
        fail(
            "--signing-key: a key on the command line is visible to every user (ps); put it "
            f"in a file for --signing-key-file, or in ${KEY_ENV}"
        )
    try:
        key = read_signing_key(signing_key_file)
    except InputError as err:
        fail(str(err))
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
            signing_key=key,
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
        fail(str(err))
    except OSError as err:
        fail(f"--bind/ports: cannot open the vehicles' ports on {bind} ({err.strerror})")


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
        fail(f"--vehicles: {vehicles} is not in 1..250")
    if not 1.0 <= seconds <= 36000.0:
        fail(f"--seconds: {seconds} is not in 1..36000")
    try:
        result = run(vehicles=vehicles, sim_seconds=seconds, telemetry_hz=telemetry_hz)
    except ValueError as err:
        fail(str(err))
        return
    if as_json:
        typer.echo(json.dumps(result))
    else:
        print_report(result)
