"""Write a planning run's outputs into a directory (called on a temporary one, then renamed).

Layout:
    <vehicle>.plan, <vehicle>.waypoints   the first planner's missions (the one flown)
    <planner>/<vehicle>.plan|.waypoints   every planner's missions
    mission.geojson                       area, no-fly zones, grid cells, every plan
    plans.png                             the plans side by side
    plan.mcap                             the log of the planning run
    mission.yaml                          a copy of the input
    summary.json                          the comparison table and the grid
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from uavcover.env import TaskConfig
from uavcover.mission.exports import geojson_collection, plan_document, waypoints_text
from uavcover.mission.figure import plot_plans
from uavcover.mission.load import Mission
from uavcover.mission.site import Site


def write_outputs(
    out: Path,
    mission: Mission,
    site: Site,
    runs: dict[str, Any],
    config: TaskConfig,
) -> list[str]:
    """Write every output file into out (the log is written by `trace.RunRecorder`)."""
    files: list[str] = []

    def put(rel: str, text: str) -> None:
        p = out / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text, encoding="utf-8")
        files.append(rel)

    flown = next(iter(runs))
    for name, run in runs.items():
        for m in run.missions:
            doc = plan_document(
                m, mission.area, mission.no_fly, mission.speed_m_s, mission.altitude_m,
                autopilot=mission.autopilot,
            )  # fmt: skip
            plan_text = json.dumps(doc, indent=2, allow_nan=False)
            wp_text = waypoints_text(m)
            put(f"{name}/{m.vehicle_id}.plan", plan_text)
            put(f"{name}/{m.vehicle_id}.waypoints", wp_text)
            if name == flown:
                put(f"{m.vehicle_id}.plan", plan_text)
                put(f"{m.vehicle_id}.waypoints", wp_text)
    plans = {name: run.missions for name, run in runs.items()}
    put(
        "mission.geojson", json.dumps(geojson_collection(site, mission.area, mission.no_fly, plans))
    )
    plot_plans(
        out / "plans.png",
        site,
        plans,
        f"{mission.name}: {site.grid.rows} x {site.grid.cols} cells of {site.grid.cell_m:g} m",
    )
    files.append("plans.png")
    put("mission.yaml", mission.text)
    summary = {
        "name": mission.name,
        "flown": flown,
        "grid": grid_info(site),
        "task": config.describe(),
        "planners": [run.row() for run in runs.values()],
    }
    put("summary.json", json.dumps(summary, indent=2))
    return files


def grid_info(site: Site) -> dict[str, Any]:
    """The grid frame in plain numbers (for summaries and the log's metadata)."""
    g = site.grid
    return {
        "rows": g.rows,
        "cols": g.cols,
        "cell_size_m": g.cell_m,
        "heading_deg": round(g.heading_deg, 6),
        "origin_lat_deg": site.frame.lat_deg,
        "origin_lon_deg": site.frame.lon_deg,
        "corner_east_m": g.corner_e_m,
        "corner_north_m": g.corner_n_m,
        "area_cells": int(site.area.sum()),
        "no_fly_cells": int(site.obstacles.sum()),
        "sensors_k": list(site.sensors),
        "launch_cells": site.starts.tolist(),
    }
