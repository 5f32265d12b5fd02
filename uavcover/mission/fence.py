"""The geofence a mission carries: one inclusion polygon and the no-fly zones as exclusions.

The inclusion polygon is the convex hull of the area and every point a vehicle flies
through outside it (its launch point, the takeoff, the first and last waypoints), grown
by a margin. Convex on purpose: a straight leg between two points inside a convex polygon
stays inside it, so every transit (launch to area, area back to launch, a re-plan from
wherever a vehicle is, an RTL) is inside the fence without listing the legs. The margin
keeps a gust or a turn's overshoot near the edge from breaching it. PX4's mission
feasibility check refuses a mission with a waypoint outside the uploaded fence
("Geofence violation for waypoint 1"); this fence never does that to our missions.

Exclusions are the mission's no-fly zones (each polygon's exterior ring).

    fence = mission_fence(mission.area, mission.no_fly, [launch, home], margin_m=20)
    items = fence_items(fence)          # MISSION_ITEM_INT fields, mission_type FENCE
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import MultiPoint, Point, Polygon
from shapely.geometry.base import BaseGeometry

from uavcover.geo import LocalFrame
from uavcover.mission.items import MissionItem

__all__ = [
    "MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION",
    "MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION",
    "Fence",
    "fence_items",
    "mission_fence",
]

MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION = 5001
MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION = 5002
MAV_FRAME_GLOBAL = 0  # fence vertices carry lat/lon only (QGC's frame for them)
DEFAULT_MARGIN_M = 10.0

LatLon = tuple[float, float]


@dataclass(frozen=True)
class Fence:
    """inclusion: open ring of (lat_deg, lon_deg); exclusions: open rings of no-fly zones."""

    inclusion: tuple[LatLon, ...]
    exclusions: tuple[tuple[LatLon, ...], ...]

    def contains(self, lat_deg: float, lon_deg: float) -> bool:
        """Whether a point is allowed: inside the inclusion polygon and outside every zone
        (a point on an edge counts as inside, as the autopilots' checks treat it)."""
        p = Point(lon_deg, lat_deg)
        if not Polygon([(lo, la) for la, lo in self.inclusion]).covers(p):
            return False
        return not any(Polygon([(lo, la) for la, lo in z]).contains(p) for z in self.exclusions)


def mission_fence(
    area: BaseGeometry,
    no_fly: Sequence[BaseGeometry],
    points: Sequence[LatLon],
    margin_m: float = DEFAULT_MARGIN_M,
) -> Fence:
    """The fence of a mission over `area` (lon/lat geometry) whose vehicles also fly
    through `points` (lat, lon: launches, home, takeoffs), grown by `margin_m` metres."""
    c = area.centroid
    frame = LocalFrame(float(c.y), float(c.x))
    xy = [np.asarray(p.exterior.coords) for p in _polygons(area)]
    lonlat = np.concatenate(xy + ([np.array([(lo, la) for la, lo in points])] if points else []))
    e, n = frame.to_local(lonlat[:, 1], lonlat[:, 0])
    hull = MultiPoint(np.stack([e, n], axis=1)).convex_hull
    # mitre joins keep the hull's vertex count (a round buffer would add dozens of vertices)
    grown = hull.buffer(margin_m, join_style="mitre", mitre_limit=10.0)
    ring = np.asarray(grown.exterior.coords)[:-1]
    lat, lon = frame.to_geo(ring[:, 0], ring[:, 1])
    inclusion = tuple(
        (round(float(a), 9), round(float(b), 9)) for a, b in zip(lat, lon, strict=True)
    )
    exclusions = tuple(
        tuple((round(la, 9), round(lo, 9)) for lo, la in list(p.exterior.coords)[:-1])
        for zone in no_fly
        for p in _polygons(zone)
    )
    return Fence(inclusion, exclusions)


def fence_items(fence: Fence) -> list[MissionItem]:
    """The fence as mission items (upload with mission_type MAV_MISSION_TYPE_FENCE): one
    vertex per item, param1 = the polygon's vertex count, as PX4 and ArduPilot read them."""
    out: list[MissionItem] = []
    polygons = [(MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, fence.inclusion)] + [
        (MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION, z) for z in fence.exclusions
    ]
    for command, ring in polygons:
        for lat, lon in ring:
            out.append(
                MissionItem(
                    seq=len(out),
                    frame=MAV_FRAME_GLOBAL,
                    command=command,
                    current=0,
                    autocontinue=0,
                    param1=float(len(ring)),
                    param2=0.0,
                    param3=0.0,
                    param4=0.0,
                    x=round(lat * 1e7),
                    y=round(lon * 1e7),
                    z=0.0,
                )
            )
    return out


def _polygons(geom: BaseGeometry) -> list[Polygon]:
    if isinstance(geom, Polygon):
        return [geom]
    return [g for g in getattr(geom, "geoms", []) if isinstance(g, Polygon)] or [
        shapely.convex_hull(geom)
    ]
