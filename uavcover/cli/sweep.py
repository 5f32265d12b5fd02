"""`uavcover sweep`: a hyperparameter search of training runs, here or on a Ray cluster."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from uavcover.cli.app import app
from uavcover.cli.common import fail
from uavcover.cli.research import RayOption, WorkersOption
from uavcover.errors import InputError


@app.command("sweep")
def sweep_(
    file: Annotated[str, typer.Argument(metavar="SWEEP.yaml", help="The sweep file.")],
    out: Annotated[
        str | None,
        typer.Option(help="Output folder (default logs/sweep-NAME); running again resumes."),
    ] = None,
    ray: RayOption = None,
    workers: WorkersOption = None,
    quiet: Annotated[bool, typer.Option(help="No progress bar.")] = False,
) -> None:
    """Grid or random search over training settings: N seeds per point, ranked by the mean
    completion time on held-out seeds; writes results.csv, results.md, results.png and
    best.pt (docs/cluster.md)."""
    from uavcover.learn.cluster import executor
    from uavcover.learn.sweep import load_sweep
    from uavcover.learn.sweep_run import run_sweep

    folder = Path(out) if out else Path("logs") / f"sweep-{Path(file).stem}"
    try:
        sweep = load_sweep(file)
        with executor(ray, workers) as ex:
            summary = run_sweep(sweep, folder, ex, progress=not quiet)
    except InputError as err:
        fail(str(err))
        return
    best = summary["best"]
    values = ", ".join(f"{k}={v}" for k, v in best["values"].items())
    typer.echo(
        f"sweep: {summary['trials']} trials ({len(summary['ran'])} run, "
        f"{len(summary['reused'])} reused) in {summary['wall_s']:.1f} s; best {values} "
        f"(seed {best['seed']}): {best['completion_mean']:.2f} steps"
    )
    typer.echo((folder / "results.md").read_text())
    typer.echo(f"results: {folder / 'results.csv'}  best checkpoint: {folder / 'best.pt'}")
