"""`uavcover bench plan`: time the phases of planning a mission, and the command end to end.

Phases (in process): load, rasterize, plan:<planner> for each planner, convert (missions
and safety check), write (files and the MCAP log). `wall_s` runs `uavcover plan` in a
fresh interpreter, so it includes start-up (imports) as a user sees it.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from uavcover.mission.load import load_mission
from uavcover.mission.plan import plan_mission

#: Wall-time goals including start-up, in seconds: planning the example must take no more
#: than 3 s (what a crew waits for at the vehicle), the large mission 15 s.
GOALS_S = {"example": 3.0, "large": 15.0}


def bench_plan(
    missions: list[Path], planners: list[str] | None = None, end_to_end: bool = True
) -> dict[str, Any]:
    """Per mission file: phase timings (s), total, and the end-to-end wall time."""
    results = []
    for path in missions:
        work = Path(tempfile.mkdtemp(prefix="uavcover-bench-"))
        try:
            phases: dict[str, float] = {}
            t0 = time.perf_counter()
            mission = load_mission(path)
            phases["load"] = time.perf_counter() - t0
            result = plan_mission(mission, work / "out", planners=planners)
            phases.update(result.timings_s)
            entry: dict[str, Any] = {
                "mission": str(path),
                "grid": list(result.site.grid.shape),
                "cells": int(result.site.area.sum()),
                "vehicles": len(mission.team),
                "planners": list(result.runs),
                "phases_s": {k: round(v, 4) for k, v in phases.items()},
                "in_process_s": round(sum(phases.values()), 4),
            }
            if end_to_end:
                cmd = [
                    sys.executable,
                    "-c",
                    "from uavcover.cli import main; main()",
                    "plan",
                    str(path),
                    "--out",
                    str(work / "e2e"),
                    "--quiet",
                ]
                if planners:
                    for p in planners:
                        cmd += ["--planner", p]
                t0 = time.perf_counter()
                proc = subprocess.run(cmd, capture_output=True, text=True)
                entry["wall_s"] = round(time.perf_counter() - t0, 3)
                entry["wall_rc"] = proc.returncode
                if proc.returncode != 0:
                    entry["wall_error"] = (proc.stderr or proc.stdout).strip()[-300:]
            goal = GOALS_S.get(Path(path).stem)
            if goal is not None:
                entry["goal_s"] = goal
            results.append(entry)
        finally:
            shutil.rmtree(work, ignore_errors=True)
    return {"benchmark": "plan", "results": results}


def print_bench(report: dict[str, Any]) -> None:
    """Human-readable phase table."""
    for r in report["results"]:
        grid = "x".join(str(v) for v in r["grid"])
        print(f"{r['mission']}: grid {grid}, {r['cells']} cells, {r['vehicles']} vehicles")
        for name, s in r["phases_s"].items():
            print(f"  {name:<20} {s:8.3f} s")
        print(f"  {'in process':<20} {r['in_process_s']:8.3f} s")
        if "wall_s" in r:
            goal = f" (goal < {r['goal_s']:g} s)" if "goal_s" in r else ""
            status = "" if r["wall_rc"] == 0 else f"  FAILED rc={r['wall_rc']}: {r['wall_error']}"
            print(f"  {'wall incl. start-up':<20} {r['wall_s']:8.3f} s{goal}{status}")
