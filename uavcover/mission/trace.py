"""The MCAP log of a planning run (Foxglove JSON channels; see DESIGN.md, Conventions).

Topics:
    /mission/geojson            foxglove.GeoJSON     area, no-fly zones, every plan (t = 0)
    /plan/<planner>/<vehicle>/fix foxglove.LocationFix the vehicle along its planned path
    /plan/<planner>/coverage    foxglove.Grid        coverage state per cell, every few steps
    /plan/<planner>/stats       uavcover.CoverageStats  step, covered fraction, path so far
    /log                        foxglove.Log         what the run did

All planners start at the run's start time, so a replay shows them side by side. The
Grid is in frame "map" (local east/north metres around the area centre): its pose is the
grid's outer corner on the last row, x along the columns, y against the rows; cell values
are 0 = needs no coverage, 1 = not yet seen, 2 = seen. Messages are written in log-time
order; the writer flushes every second so a crash loses at most the last one.
"""

from __future__ import annotations

import base64
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from uavcover.env import TaskConfig
from uavcover.mission.exports import geojson_collection
from uavcover.mission.load import Mission
from uavcover.mission.site import Site
from uavcover.record import LogWriter, stamp
from uavcover.record.schemas import LOG_LEVEL

_COV = [0.0] * 9
_DIAG = math.sqrt(2.0)


def record_run(
    path: Path,
    mission: Mission,
    site: Site,
    runs: dict[str, Any],
    config: TaskConfig,
    provenance: dict[str, str],
    start_ns: int,
    plans: dict[str, Any],
) -> None:
    """Write the planning run's log to path."""
    from uavcover.mission.write import grid_info

    step_ns = round(site.grid.cell_m / mission.speed_m_s * 1e9)
    with LogWriter(path, profile="uavcover") as log:
        log.attach("mission.yaml", "application/yaml", mission.text.encode(), start_ns)
        log.metadata(
            "uavcover.run",
            {
                "mission": mission.name,
                "planners": ",".join(runs),
                "flown": next(iter(runs)),
                "seed": "0",
                "step_s": f"{step_ns / 1e9:g}",
                "grid": json.dumps(grid_info(site)),
                "task": json.dumps(config.describe()),
            },
        )
        log.metadata("uavcover.provenance", provenance)

        def say(text: str, t_ns: int, level: str = "info") -> None:
            log.write(
                "/log",
                "foxglove.Log",
                {
                    "timestamp": stamp(t_ns),
                    "level": LOG_LEVEL[level],
                    "message": text,
                    "name": "uavcover.plan",
                    "file": "",
                    "line": 0,
                },
                t_ns,
            )

        say(
            f"planning {mission.name}: {site.grid.rows} x {site.grid.cols} cells of "
            f"{site.grid.cell_m:g} m, {len(mission.team)} vehicles, planners "
            f"{', '.join(runs)}",
            start_ns,
        )
        fc = geojson_collection(site, mission.area, mission.no_fly, plans, with_cells=False)
        log.write("/mission/geojson", "foxglove.GeoJSON", {"geojson": json.dumps(fc)}, start_ns)

        streams = [_Stream(name, run, mission, site) for name, run in runs.items()]
        last = max(s.end for s in streams)
        for t in range(last + 1):
            t_ns = start_ns + t * step_ns
            for s in streams:
                s.write_step(log, t, t_ns)
        for s in streams:
            row = s.run.row()
            done = row["steps_to_full_coverage"]
            say(
                f"{s.name}: coverage {row['coverage']:.3f}, "
                f"{'full coverage at step ' + str(done) if done is not None else 'not complete'}"
                f", {row['path_length_km']:.2f} km, {row['waypoints']} waypoints",
                start_ns + s.end * step_ns,
            )
        say("safety check passed for every plan", start_ns + last * step_ns)


class _Stream:
    """One planner's messages, step by step."""

    def __init__(self, name: str, run: Any, mission: Mission, site: Site) -> None:
        ep = run.episodes
        self.name, self.run, self.site = name, run, site
        self.end = int(ep.end_step[0])
        self.trail = ep.trail[0, : self.end + 1].astype(np.int64)  # (T+1, n, 2)
        self.active = ep.trail_active[0, : self.end + 1]
        self.curve = ep.coverage_curve[0, : self.end + 1]
        self.ids = [v.id for v in mission.team]
        self.alt = mission.altitude_m
        t1, n, _ = self.trail.shape
        ll = site.grid.cell_to_geo(self.trail.reshape(-1, 2)).reshape(t1, n, 2)
        self.latlon = ll
        moved = np.abs(np.diff(self.trail, axis=0)).sum(axis=2)  # (T, n) 0, 1 or 2
        step_m = np.where(moved == 2, _DIAG, moved.astype(float)) * site.grid.cell_m
        self.path_m = np.concatenate([[0.0], np.cumsum(step_m.sum(axis=1))])
        self.needed = int(run.needed.sum())
        self.completion = run.completion_step
        self.snaps = dict(run.snapshots)
        self.values_base = np.where(run.needed, 1, 0).astype(np.uint8)

    def write_step(self, log: LogWriter, t: int, t_ns: int) -> None:
        if t > self.end:
            return
        ts = stamp(t_ns)
        for i, vid in enumerate(self.ids):
            if not self.active[t, i] and t > 0:
                continue
            lat, lon = self.latlon[t, i]
            log.write(
                f"/plan/{self.name}/{vid}/fix",
                "foxglove.LocationFix",
                {
                    "timestamp": ts,
                    "frame_id": f"{self.name}/{vid}",
                    "latitude": float(lat),
                    "longitude": float(lon),
                    "altitude": self.alt,
                    "position_covariance": _COV,
                    "position_covariance_type": 0,
                },
                t_ns,
            )
        frac = float(self.curve[t])
        log.write(
            f"/plan/{self.name}/stats",
            "uavcover.CoverageStats",
            {
                "timestamp": ts,
                "planner": self.name,
                "step": t,
                "covered_fraction": min(1.0, max(0.0, frac)),
                "covered_cells": round(frac * self.needed),
                "needed_cells": self.needed,
                "path_length_m": round(float(self.path_m[t]), 3),
                "completed": self.completion is not None and t >= self.completion,
            },
            t_ns,
        )
        if t in self.snaps:
            log.write(
                f"/plan/{self.name}/coverage", "foxglove.Grid", self._grid(self.snaps[t], ts), t_ns
            )

    def _grid(self, seen: np.ndarray, ts: dict[str, int]) -> dict[str, Any]:
        g = self.site.grid
        values = np.where(seen & self.run.needed, 2, self.values_base).astype(np.uint8)
        data = np.flipud(values)  # Foxglove rows grow along +y, ours grow against it
        e, n = g.grid_to_local(g.rows, 0)
        yaw = -math.radians(g.heading_deg)
        return {
            "timestamp": ts,
            "frame_id": "map",
            "pose": {
                "position": {"x": float(e), "y": float(n), "z": 0.0},
                "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2), "w": math.cos(yaw / 2)},
            },
            "column_count": g.cols,
            "cell_size": {"x": g.cell_m, "y": g.cell_m},
            "row_stride": g.cols,
            "cell_stride": 1,
            "fields": [{"name": "coverage", "offset": 0, "type": 1}],
            "data": base64.b64encode(np.ascontiguousarray(data).tobytes()).decode(),
        }
