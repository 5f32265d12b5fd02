"""The MCAP log of a planning run (Foxglove JSON channels; docs/mission.md, the log).

Topics:
    /mission/geojson            foxglove.GeoJSON     area, no-fly zones, every plan (t = 0)
    /plan/<planner>/<vehicle>/fix foxglove.LocationFix the vehicle along its planned path
    /plan/<planner>/coverage    foxglove.Grid        coverage state per cell, every few steps
    /plan/<planner>/stats       uavcover.CoverageStats  step, covered fraction, path so far
    /log                        foxglove.Log         what the run did

All planners start at the run's start time, so a replay shows them side by side. The
Grid is in frame "map" (local east/north metres around the area centre): its pose is the
grid's outer corner on the last row, x along the columns, y against the rows; cell values
are 0 = needs no coverage, 1 = not yet seen, 2 = seen. Each planner is written as soon as
its rollout ends and the writer flushes every second, so a crash loses at most the last
second; /mission/geojson is published at t = 0 without, then again with, the plans.

`finish` writes `layout.json` beside the log (`record.layout`): the flown planner's
vehicles and coverage shown, the other planners' listed but hidden, every planner's
covered fraction plotted.
"""

from __future__ import annotations

import base64
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from uavcover.env import TaskConfig
from uavcover.geo.grid import GridFrame
from uavcover.mission.exports import geojson_collection
from uavcover.mission.load import Mission
from uavcover.mission.site import Site
from uavcover.record import LogWriter, stamp
from uavcover.record.layout import View, write_layout
from uavcover.record.messages import coverage_stats, location_fix, log_line

_DIAG = math.sqrt(2.0)


class RunRecorder:
    """Records a planning run as it happens: open, one planner at a time, then finish.

    The log is written while planners run (and flushed every second), so a run killed
    half-way leaves a log `uavcover inspect` recovers.
    """

    def __init__(
        self,
        path: Path,
        mission: Mission,
        site: Site,
        planners: list[str],
        config: TaskConfig,
        provenance: dict[str, str],
        start_ns: int,
    ) -> None:
        from uavcover.mission.write import grid_info

        self.mission, self.site, self.start_ns = mission, site, start_ns
        self.path, self.planners = path, list(planners)
        self.step_ns = round(site.grid.cell_m / mission.speed_m_s * 1e9)
        self.last_ns = start_ns
        self.log = LogWriter(path, profile="uavcover")
        self.log.attach("mission.yaml", "application/yaml", mission.text.encode(), start_ns)
        self.log.metadata(
            "uavcover.run",
            {
                "mission": mission.name,
                "planners": ",".join(planners),
                "flown": planners[0],
                "seed": "0",
                "step_s": f"{self.step_ns / 1e9:g}",
                "grid": json.dumps(grid_info(site)),
                "task": json.dumps(config.describe()),
            },
        )
        self.log.metadata("uavcover.provenance", provenance)
        g = site.grid
        self.say(
            f"planning {mission.name}: {g.rows} x {g.cols} cells of {g.cell_m:g} m, "
            f"{len(mission.team)} vehicles, planners {', '.join(planners)}",
            start_ns,
        )
        self._geojson({})

    def say(self, text: str, t_ns: int, level: str = "info") -> None:
        """A foxglove.Log line on /log."""
        self.log.write("/log", "foxglove.Log", log_line(text, t_ns, "uavcover.plan", level), t_ns)

    def _geojson(self, plans: dict[str, Any]) -> None:
        fc = geojson_collection(
            self.site, self.mission.area, self.mission.no_fly, plans, with_cells=False
        )
        self.log.write(
            "/mission/geojson", "foxglove.GeoJSON", {"geojson": json.dumps(fc)}, self.start_ns
        )

    def planner(self, run: Any) -> None:
        """Write one planner's rollout, step by step, from the run's start time."""
        s = _Stream(run.name, run, self.mission, self.site)
        for t in range(s.end + 1):
            s.write_step(self.log, t, self.start_ns + t * self.step_ns)
        end_ns = self.start_ns + s.end * self.step_ns
        self.last_ns = max(self.last_ns, end_ns)
        done = run.completion_step
        self.say(
            f"{run.name}: coverage {run.coverage:.3f}, "
            + (f"full coverage at step {done}" if done is not None else "not complete"),
            end_ns,
        )

    def finish(self, runs: dict[str, Any]) -> None:
        """Publish the plans (GeoJSON, republished at t = 0), the outcome, and close."""
        self._geojson({name: run.missions for name, run in runs.items()})
        for run in runs.values():
            row = run.row()
            self.say(
                f"{run.name}: {row['path_length_km']:.2f} km, {row['waypoints']} waypoints, "
                f"longest vehicle {row['longest_vehicle_time_s'] / 60:.1f} min",
                self.last_ns,
            )
            for warning in row["warnings"]:
                self.say(f"{run.name}: battery: {warning}", self.last_ns, "warning")
        self.say("safety check passed for every plan", self.last_ns)
        self.close()
        topics = self.log.topics()
        others = tuple(f"/plan/{p}/" for p in self.planners[1:])
        hidden = [t for t in topics if t.startswith(others) and not t.endswith("/stats")]
        write_layout(self.path.with_name("layout.json"), topics, layout_view(self.site), hidden)

    def close(self) -> None:
        self.log.close()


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
            fix = location_fix(f"{self.name}/{vid}", lat, lon, self.alt, t_ns)
            log.write(f"/plan/{self.name}/{vid}/fix", "foxglove.LocationFix", fix, t_ns)
        frac = float(self.curve[t])
        stats = coverage_stats(
            self.name, t, frac, round(frac * self.needed), self.needed, float(self.path_m[t]),
            self.completion is not None and t >= self.completion, t_ns,
        )  # fmt: skip
        log.write(f"/plan/{self.name}/stats", "uavcover.CoverageStats", stats, t_ns)
        if t in self.snaps:
            log.write(
                f"/plan/{self.name}/coverage", "foxglove.Grid", self._grid(self.snaps[t], ts), t_ns
            )

    def _grid(self, seen: np.ndarray, ts: dict[str, int]) -> dict[str, Any]:
        values = np.where(seen & self.run.needed, 2, self.values_base).astype(np.uint8)
        return coverage_grid(self.site.grid, values, ts)


def layout_view(site: Site) -> View:
    """Where a log's Foxglove panels look: the area's centre (frame `map`'s origin) and
    the grid's longer side."""
    g = site.grid
    return View(site.frame.lat_deg, site.frame.lon_deg, max(g.rows, g.cols) * g.cell_m)


def coverage_grid(grid: GridFrame, values: np.ndarray, timestamp: dict[str, int]) -> dict[str, Any]:
    """A foxglove.Grid of per-cell coverage codes (H, W) uint8 (0 no need, 1 not seen,
    2 seen) on the mission grid, in the "map" frame (local east/north metres)."""
    data = np.flipud(values)  # Foxglove rows grow along +y, ours grow against it
    e, n = grid.grid_to_local(grid.rows, 0)
    yaw = -math.radians(grid.heading_deg)
    return {
        "timestamp": timestamp,
        "frame_id": "map",
        "pose": {
            "position": {"x": float(e), "y": float(n), "z": 0.0},
            "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2), "w": math.cos(yaw / 2)},
        },
        "column_count": grid.cols,
        "cell_size": {"x": grid.cell_m, "y": grid.cell_m},
        "row_stride": grid.cols,
        "cell_stride": 1,
        "fields": [{"name": "coverage", "offset": 0, "type": 1}],
        "data": base64.b64encode(np.ascontiguousarray(data).tobytes()).decode(),
    }
