"""The `uavcover` command line: thin typer commands over library functions.

This is the only module that reads flags and the environment and chooses paths. Errors a
user caused (`InputError`) print one line and exit with code 2.
"""

from __future__ import annotations

import json
import sys
from typing import Annotated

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


def main() -> None:
    """Console-script entry point."""
    try:
        app()
    except InputError as err:  # raised outside a command's own handling
        typer.echo(f"error: {err}", err=True)
        sys.exit(2)


if __name__ == "__main__":
    main()
