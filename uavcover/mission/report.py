"""The terminal comparison table of a planning run (rich)."""

from __future__ import annotations

from rich.console import Console
from rich.table import Table

from uavcover.mission.endurance import RESERVE_PCT
from uavcover.mission.plan import PlanResult


def _minutes(s: float) -> str:
    minutes, seconds = divmod(round(s), 60)
    return f"{minutes}:{seconds:02d}"


def comparison_table(result: PlanResult) -> Table:
    """One row per planner: steps to full coverage, coverage, km, times, waypoints."""
    m, g = result.mission, result.site.grid
    table = Table(
        title=f"{m.name}: {g.rows} x {g.cols} cells of {g.cell_m:g} m, {len(m.team)} vehicles "
        f"(k = {', '.join(str(k) for k in result.site.sensors)}), {m.speed_m_s:g} m/s",
    )
    table.caption = (
        "* flown; steps: to full coverage (> N: not reached in max_steps); km: team path"
    )
    searched = [r for r in result.runs.values() if r.rollouts > 1]
    if searched:
        if m.plan_objective == "last_landing":
            table.caption += (
                "; (best of N): of N rollouts of the policy (its greedy plan, the others "
                "drawn from it, some sending one vehicle to the far end first), the full "
                "coverage whose last vehicle is home first (plan_objective: last_landing)"
            )
        else:
            table.caption += (
                "; (best of N): of N rollouts of the policy (its greedy plan, N - 1 drawn "
                "from it), the first to cover the area (plan_objective: full_coverage)"
            )
    for col in ("planner", "steps", "coverage", "km", "time (min)", "longest (min)", "waypoints"):
        table.add_column(col, justify="left" if col == "planner" else "right", no_wrap=True)
    for i, run in enumerate(result.runs.values()):
        row = run.row()
        steps = row["steps_to_full_coverage"]
        table.add_row(
            run.name
            + (f" (best of {run.rollouts})" if run.rollouts > 1 else "")
            + (" *" if i == 0 else ""),
            str(steps) if steps is not None else f"> {row['steps']}",
            f"{row['coverage']:.3f}",
            f"{row['path_length_km']:.2f}",
            _minutes(row["mission_time_s"]),
            _minutes(row["longest_vehicle_time_s"]),
            str(row["waypoints"]),
        )
    return table


def print_report(result: PlanResult, console: Console | None = None) -> None:
    """Print the table, each plan's battery check (a warning per vehicle whose share does
    not fit its endurance above the reserve) and where the outputs are."""
    console = console or Console()
    console.print(comparison_table(result))
    for i, run in enumerate(result.runs.values()):
        if not run.endurance:
            continue
        short = run.warnings()
        if i == 0 or short:  # the flown plan always, the others when a share is short
            c = min(run.endurance, key=lambda x: x.usable_s - x.flight_s)
            console.print(
                f"battery ({run.name}): "
                + (f"{len(short)} of {len(run.endurance)} shares do not fit" if short
                   else "every share fits")
                + f"; tightest {c.vehicle_id} {c.flight_s:.0f} s of flight, {c.usable_s:.0f} s "
                f"usable (endurance {c.endurance_s:.0f} s"
                + (", the default: set team[].endurance_s" if c.assumed else "")
                + f", less the {RESERVE_PCT:g} % reserve)",
                highlight=False,
            )  # fmt: skip
        for warning in short:
            console.print(f"[yellow]warning[/yellow]: {run.name}: {warning}", highlight=False)
    console.print(
        f"wrote {len(result.files)} files to {result.out_dir}/ "
        f"(missions: *.plan, *.waypoints; map: plans.png; log: plan.mcap)"
    )
