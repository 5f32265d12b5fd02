"""`uavcover replay`: serve a recorded plan or flight log live, for a crew to review together."""

from __future__ import annotations

import math
from typing import Annotated

import typer

from uavcover.cli.app import app
from uavcover.cli.common import fail
from uavcover.errors import InputError


@app.command("replay")
def replay(
    log: Annotated[str, typer.Argument(metavar="LOG.mcap", help="A plan or flight log.")],
    live: Annotated[
        str,
        typer.Option(
            metavar="[HOST:]PORT",
            help="Where to serve the Foxglove WebSocket (host default 127.0.0.1).",
        ),
    ] = "127.0.0.1:8765",
    speed: Annotated[float, typer.Option(help="Log seconds per wall second.")] = 1.0,
    loop: Annotated[bool, typer.Option(help="Start over at the end until Ctrl-C.")] = False,
    wait: Annotated[
        bool, typer.Option(help="Start playing when the first client subscribes.")
    ] = True,
) -> None:
    """Serve LOG.mcap over the Foxglove WebSocket protocol at --speed, every channel as
    recorded (open ws://localhost:PORT in Foxglove and import the layout.json beside it)."""
    from pathlib import Path

    from uavcover.errors import LogError
    from uavcover.record.live import LiveServer, open_log, parse_address
    from uavcover.record.live import replay as serve

    if not (math.isfinite(speed) and speed > 0):
        fail(f"--speed: {speed} must be a positive number (log seconds per wall second)")
    try:
        host, port = parse_address(live)
    except InputError as err:
        fail(str(err))
    path = Path(log)
    if not path.is_file():
        fail(f"{log}: no such log file")
    layout = path.with_name("layout.json")
    try:
        recorded = open_log(path)  # a bad log fails before anything is served
        with LiveServer(host, port) as server:
            typer.echo(
                f"serving {log} ({len(recorded.channels)} channels, {recorded.span_s:.1f} s) "
                f"on {server.url} at {speed:g}x",
                err=True,
            )
            typer.echo(
                f"layout: {layout if layout.is_file() else 'uavcover/record/layout.json'}"
                + ("; waiting for a Foxglove client (Ctrl-C to stop)" if wait else ""),
                err=True,
            )
            result = serve(recorded, server, speed=speed, loop=loop, wait_s=None if wait else 0.0)
    except (InputError, LogError) as err:
        fail(str(err))
    except KeyboardInterrupt:
        typer.echo("stopped", err=True)
        raise typer.Exit(code=130) from None
    typer.echo(
        f"served {result.messages} messages on {len(result.per_topic)} channels, "
        f"{result.log_span_s:.1f} s of log in {result.wall_s:.1f} s"
    )
