"""The geofence from an uploaded fence plan: inclusion/exclusion polygons and circles.

A position is inside the fence when it is inside at least one inclusion zone (if there
are any) and outside every exclusion zone.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from sim.mission_server import MissionItem

__all__ = ["Geofence"]

_POLY_IN, _POLY_OUT, _CIRCLE_IN, _CIRCLE_OUT = 5001, 5002, 5003, 5004

Point = tuple[float, float]


def _inside_polygon(e: float, n: float, poly: Sequence[Point]) -> bool:
    inside = False
    j = len(poly) - 1
    for i in range(len(poly)):
        ei, ni = poly[i]
        ej, nj = poly[j]
        if (ni > n) != (nj > n) and e < (ej - ei) * (n - ni) / (nj - ni) + ei:
            inside = not inside
        j = i
    return inside


@dataclass
class Geofence:
    """Zones in the vehicle's local frame (east_m, north_m)."""

    inclusion_polygons: list[list[Point]] = field(default_factory=list)
    exclusion_polygons: list[list[Point]] = field(default_factory=list)
    inclusion_circles: list[tuple[Point, float]] = field(default_factory=list)
    exclusion_circles: list[tuple[Point, float]] = field(default_factory=list)

    @classmethod
    def from_items(
        cls, items: Sequence[MissionItem], to_local: Callable[[float, float], Point]
    ) -> Geofence:
        """Build from fence items; a polygon's vertices share param1 = vertex count."""
        fence = cls()
        i = 0
        while i < len(items):
            it = items[i]
            if it.command in (_POLY_IN, _POLY_OUT):
                count = max(int(it.param1), 3)
                vertices = [
                    to_local(v.lat_deg, v.lon_deg)
                    for v in items[i : i + count]
                    if v.command == it.command
                ]
                target = (
                    fence.inclusion_polygons if it.command == _POLY_IN else fence.exclusion_polygons
                )
                if len(vertices) >= 3:
                    target.append(vertices)
                i += count
                continue
            if it.command in (_CIRCLE_IN, _CIRCLE_OUT):
                circle = (to_local(it.lat_deg, it.lon_deg), float(it.param1))
                (
                    fence.inclusion_circles if it.command == _CIRCLE_IN else fence.exclusion_circles
                ).append(circle)
            i += 1
        return fence

    @property
    def empty(self) -> bool:
        """No zones at all."""
        return not (
            self.inclusion_polygons
            or self.exclusion_polygons
            or self.inclusion_circles
            or self.exclusion_circles
        )

    def contains(self, east_m: float, north_m: float) -> bool:
        """Whether the point is allowed by the fence."""
        for poly in self.exclusion_polygons:
            if _inside_polygon(east_m, north_m, poly):
                return False
        for (ce, cn), r in self.exclusion_circles:
            if math.hypot(east_m - ce, north_m - cn) <= r:
                return False
        if not (self.inclusion_polygons or self.inclusion_circles):
            return True
        if any(_inside_polygon(east_m, north_m, p) for p in self.inclusion_polygons):
            return True
        return any(
            math.hypot(east_m - ce, north_m - cn) <= r for (ce, cn), r in self.inclusion_circles
        )
