"""The typer application every command registers on, its root options and the entry point."""

from __future__ import annotations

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


@app.callback(invoke_without_command=True)
def _root(
    version: Annotated[bool, typer.Option("--version", help="Print the version and exit.")] = False,
) -> None:
    if version:
        typer.echo(__version__)
        raise typer.Exit()


def main() -> None:
    """Console-script entry point."""
    try:
        app()
    except InputError as err:  # raised outside a command's own handling
        typer.echo(f"error: {err}", err=True)
        sys.exit(2)
