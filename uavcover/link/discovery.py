"""What a flight has learned of the area: sensed obstacles, the site as now known, the log's view.

`Discovery` drains each vehicle's OBSTACLE_DISTANCE scans into an `ObstacleMap` and keeps
what the planners and the safety check need:

- `known_site()`: the mission's site with every sensed in-area cell added to its
  obstacles (the env's blocked map, so planners -- the learned policy included -- plan
  around them, as the paper's agents do with what they discover) and the sensed obstacle
  surfaces (echo points grown by `SURFACE_M`) added as zones, so that the safety check
  of a re-plan refuses a leg that passes through one, as it refuses a leg through a
  no-fly zone;
- `crosses(path)`: whether a vehicle's remaining route passes a sensed cell;
- `geojson()`: the sensed cells and echo points for the log's Map topic;
- `near_obstacle_m(lat, lon)`: how far a point is from the nearest echo (a vehicle whose
  last fix was that close to a sensed obstacle when its heartbeat stopped most likely
  hit it);
- `outcome()`: the summary for the flight's outcome and `uavcover inspect`.

Obstacle cells still need to be seen (a camera sees a roof from beside it); they are not
entered.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import threading
from collections.abc import Iterable
from typing import Any

import numpy as np
import shapely

from uavcover.link.obstacles import ObstacleMap
from uavcover.link.telemetry import VehicleState
from uavcover.mission.site import Site

__all__ = ["SURFACE_M", "Discovery"]

#: The radius an echo point is grown by to stand for the obstacle surface in the safety
#: check (metres): more than the 1 m the echo points are rounded to.
SURFACE_M = 1.5


class Discovery:
    """The obstacles sensed during one flight, on `site`'s grid. Thread-safe."""

    def __init__(self, site: Site) -> None:
        self.site = site
        self.map = ObstacleMap(site.grid)
        self.version = 0
        """Bumped whenever a cell is newly blocked (a mode re-plans on a change)."""
        self.first_cells: dict[tuple[int, int], tuple[float, str]] = {}
        """cell -> (flight seconds, vehicle id) of the scan that first blocked it."""
        self._known: tuple[int, Site] = (0, site)
        self._lock = threading.Lock()

    def take(self, vehicle_id: str, state: VehicleState, flight_s: float) -> list[tuple[int, int]]:
        """Fold in the scans `state` received since the last call; the cells newly blocked."""
        new: list[tuple[int, int]] = []
        for scan in state.take_scans():
            new += self.map.add(scan)
        if new:
            with self._lock:
                for cell in new:
                    self.first_cells.setdefault(cell, (flight_s, vehicle_id))
                self.version += 1
        return new

    @property
    def blocked(self) -> np.ndarray:
        """(H, W) bool sensed cells inside the area."""
        return self.map.snapshot() & self.site.area

    def known_site(self) -> Site:
        """The site with what was sensed: in-area sensed cells are obstacles, sensed
        surfaces are zones (see the module). The same object until something new is sensed."""
        with self._lock:
            version, known = self._known
            if version == self.version:
                return known
            version = self.version
        blocked = self.blocked
        pts = self.map.points_local
        zones = self.site.no_fly_local
        if len(pts):
            surface = shapely.union_all(shapely.buffer(shapely.points(pts), SURFACE_M, quad_segs=4))
            zones = (*zones, surface)
        known = dataclasses.replace(
            self.site, obstacles=self.site.obstacles | blocked, no_fly_local=zones
        )
        with self._lock:
            self._known = (version, known)
        return known

    def crosses(self, rc: np.ndarray) -> bool:
        """Whether a route through (T, 2) continuous grid positions (row, col; a cell's
        centre is its index + 0.5), joined by straight legs, enters a sensed cell. Legs are
        sampled every tenth of a cell; positions off the grid are not checked."""
        rc = np.asarray(rc, dtype=float).reshape(-1, 2)
        if len(rc) == 0:
            return False
        blocked = self.map.snapshot()
        pts = [rc[:1]]
        for a, b in itertools.pairwise(rc):
            n = max(2, int(np.abs(b - a).max() * 10) + 1)
            t = np.linspace(0.0, 1.0, n)[:, None]
            pts.append(a + t * (b - a))
        p = np.floor(np.concatenate(pts)).astype(np.int64)
        h, w = blocked.shape
        ok = (p[:, 0] >= 0) & (p[:, 0] < h) & (p[:, 1] >= 0) & (p[:, 1] < w)
        p = p[ok]
        return bool(blocked[p[:, 0], p[:, 1]].any())

    def near_obstacle_m(self, lat_deg: float, lon_deg: float) -> float:
        """Metres from (lat, lon) to the nearest echo point (inf if none)."""
        pts = self.map.points_local
        if not len(pts):
            return math.inf
        e, n = (float(x) for x in self.site.grid.frame.to_local(lat_deg, lon_deg))
        return float(np.min(np.hypot(pts[:, 0] - e, pts[:, 1] - n)))

    def geojson(self) -> dict[str, Any]:
        """FeatureCollection (lon, lat) of the sensed cells and echo points, styled for
        Foxglove's Map panel."""
        feats: list[dict[str, Any]] = []
        cells = np.argwhere(self.map.snapshot())
        if len(cells):
            rings = np.round(self.site.grid.cell_polygons_geo(cells)[..., ::-1], 8)
            feats.append(
                _feature(
                    {"type": "MultiPolygon", "coordinates": rings[:, None].tolist()},
                    name=f"sensed obstacle cells ({len(cells)})",
                    kind="sensed_cells",
                    style={"color": "#ff7f0e", "weight": 1, "fillOpacity": 0.45},
                )
            )
        pts = self.map.points_local
        if len(pts):
            lat, lon = self.site.grid.frame.to_geo(pts[:, 0], pts[:, 1])
            coords = np.round(np.stack([lon, lat], axis=1), 8).tolist()
            feats.append(
                _feature(
                    {"type": "MultiPoint", "coordinates": coords},
                    name=f"echoes ({len(pts)})",
                    kind="echoes",
                    style={"color": "#000000", "radius": 1},
                )
            )
        return {"type": "FeatureCollection", "features": feats}

    def outcome(self) -> dict[str, Any]:
        """Sensed cells (in the area and all), echo points, scans, and when the first came."""
        with self._lock:
            first = min((t for t, _ in self.first_cells.values()), default=None)
            by = sorted({who for _, who in self.first_cells.values()})
        return {
            "cells": int(self.blocked.sum()),
            "cells_all": int(self.map.snapshot().sum()),
            "echo_points": len(self.map.points_local),
            "scans": self.map.scans,
            "first_s": None if first is None else round(first, 1),
            "sensed_by": by,
        }


def _feature(geometry: dict[str, Any], **props: Any) -> dict[str, Any]:
    return {"type": "Feature", "geometry": geometry, "properties": props}


def cells_of(cells: Iterable[tuple[int, int]]) -> str:
    """A short text of a few cells for the log: '(3, 4), (3, 5) and 7 more'."""
    cells = list(cells)
    head = ", ".join(f"({r}, {c})" for r, c in cells[:3])
    return head + (f" and {len(cells) - 3} more" if len(cells) > 3 else "")
