"""The MCAP log of a flight (same schemas as plan logs), written while it flies.

Topics:
    /mission/geojson        foxglove.GeoJSON       area, no-fly zones, the flown plans (again
                                                   after every re-plan)
    /fly/<vehicle>/fix      foxglove.LocationFix   every reported position (altitude above home)
    /fly/coverage           foxglove.Grid          coverage from telemetry, every second
    /fly/stats              uavcover.CoverageStats planner "flight", step = flight seconds
    /fly/obstacles          foxglove.GeoJSON       the obstacles the vehicles sensed: cells
                                                   and echo points, whenever they change
    /log                    foxglove.Log           uploads, arming, modes, losses, re-plans
    /mavlink/raw            uavcover.MavlinkFrame  every MAVLink frame, both directions

Log times are the ground's wall clock. The writer flushes every second (crash-safe up to
the last second); writes from the link threads are serialized. Sinks (`fly --live`'s
WebSocket server) get every channel and message as written.

`layout.json` beside the log is the Foxglove layout of it (`record.layout`): written at
the start for the topics the flight will have, so a crew watching live can import it,
and again at the end from the topics the log actually holds.
"""

from __future__ import annotations

import base64
import json
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from uavcover.link.coverage import CoverageTracker
from uavcover.mission.exports import geojson_collection
from uavcover.mission.items import VehicleMission
from uavcover.mission.load import Mission
from uavcover.mission.site import Site
from uavcover.mission.trace import coverage_grid, layout_view
from uavcover.record import LogSink, LogWriter, stamp
from uavcover.record.layout import FIX, FLIGHT_TOPICS, write_layout
from uavcover.record.messages import coverage_stats, location_fix, log_line


class FlightLog:
    """Records one flight; see the module docstring."""

    def __init__(
        self,
        path: Path,
        mission: Mission,
        site: Site,
        meta: dict[str, str],
        sinks: Sequence[LogSink] = (),
    ) -> None:
        self.mission, self.site = mission, site
        self.path = path
        self.layout_path = path.with_name("layout.json")
        self._view = layout_view(site)
        expected = {f"/fly/{v.id}/fix": FIX for v in mission.team} | FLIGHT_TOPICS
        write_layout(self.layout_path, expected, self._view)
        self._lock = threading.Lock()
        self.log = LogWriter(path, profile="uavcover", sinks=sinks)
        now = time.time_ns()
        self.log.attach("mission.yaml", "application/yaml", mission.text.encode(), now)
        self.log.metadata("uavcover.flight", meta)
        self.events: list[tuple[int, str, str]] = []
        self.plans({})

    def _write(self, topic: str, schema: str, msg: dict[str, Any], t_ns: int) -> None:
        with self._lock:
            if not self.log.closed:
                self.log.write(topic, schema, msg, t_ns)

    def say(self, text: str, level: str = "info") -> None:
        """An event on /log."""
        t = time.time_ns()
        self.events.append((t, level, text))
        self._write("/log", "foxglove.Log", log_line(text, t, "uavcover.fly", level), t)

    def plans(self, plans: dict[str, list[VehicleMission]]) -> None:
        """The area, no-fly zones and the plans being flown."""
        fc = geojson_collection(
            self.site, self.mission.area, self.mission.no_fly, plans, with_cells=False
        )
        t = time.time_ns()
        self._write("/mission/geojson", "foxglove.GeoJSON", {"geojson": json.dumps(fc)}, t)

    def obstacles(self, fc: dict[str, Any]) -> None:
        """The sensed obstacles (`Discovery.geojson`), drawn by Foxglove's Map panel."""
        t = time.time_ns()
        self._write("/fly/obstacles", "foxglove.GeoJSON", {"geojson": json.dumps(fc)}, t)

    def frame(self, link: str, direction: str, sysid: int, data: bytes, t_ns: int) -> None:
        """One raw MAVLink frame."""
        msg = {
            "timestamp": stamp(t_ns),
            "direction": direction,
            "system_id": sysid,
            "link": link,
            "data": base64.b64encode(data).decode(),
        }
        self._write("/mavlink/raw", "uavcover.MavlinkFrame", msg, t_ns)

    def fix(self, vehicle_id: str, lat: float, lon: float, alt_rel_m: float) -> None:
        """A reported position (degrees, metres above home) on /fly/<vehicle>/fix."""
        t = time.time_ns()
        msg = location_fix(vehicle_id, lat, lon, alt_rel_m, t)
        self._write(f"/fly/{vehicle_id}/fix", "foxglove.LocationFix", msg, t)

    def stats(self, tracker: CoverageTracker, flight_s: float) -> None:
        """The coverage so far on /fly/stats, step = whole flight seconds."""
        t = time.time_ns()
        msg = coverage_stats(
            "flight", max(0, int(flight_s)), tracker.fraction, tracker.covered_cells,
            tracker.needed_cells, sum(tracker.path_m.values()), tracker.complete, t,
        )  # fmt: skip
        self._write("/fly/stats", "uavcover.CoverageStats", msg, t)

    def coverage(self, tracker: CoverageTracker) -> None:
        t = time.time_ns()
        values = np.where(tracker.needed, np.where(tracker.covered, 2, 1), 0).astype(np.uint8)
        msg = coverage_grid(self.site.grid, values, stamp(t))
        self._write("/fly/coverage", "foxglove.Grid", msg, t)

    def finish(self, outcome: dict[str, Any]) -> None:
        """The outcome as metadata, then the summary and footer."""
        with self._lock:
            if self.log.closed:
                return
            self.log.metadata(
                "uavcover.flight_outcome",
                {k: v if isinstance(v, str) else json.dumps(v) for k, v in outcome.items()},
            )
            self.log.close()
            write_layout(self.layout_path, self.log.topics(), self._view)
