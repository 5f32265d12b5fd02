"""`uavcover plan`, `uavcover inspect` and `uavcover bench plan`: missions and their logs."""

from __future__ import annotations

import json
from typing import Annotated

import typer

from uavcover.cli.app import app, bench_app
from uavcover.cli.common import default_out_dir, fail, provenance
from uavcover.errors import InputError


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
    from pathlib import Path

    from uavcover.mission import load_mission
    from uavcover.mission.plan import plan_mission

    try:
        mission = load_mission(mission_file)
        out_dir = Path(out) if out else default_out_dir(mission.output, mission.name)
        result = plan_mission(mission, out_dir, planners=planner or None, provenance=provenance())
    except InputError as err:
        fail(str(err))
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
        fail(str(err))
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
        fail(str(err))
        return
    if as_json:
        typer.echo(json.dumps(report))
    else:
        print_bench(report)
