"""The world the planner does not know: building footprints with heights, for the simulator only.

A world file is a GeoJSON FeatureCollection (RFC 7946: lon, lat) of Polygon or MultiPolygon
features, each with its height above the home ground in metres. A footprint is an
obstacle for a vehicle when it is at least as tall as the vehicle's altitude above home
(a vehicle at 60 m passes over a 25 m building and hits a 60 m one). Heights are read from
`height_m`, else OSM's `height` ("25", "25 m", 25), else `building:levels` x 3 m, so a
building extract in the OSM style (Overpass turbo's GeoJSON export) loads as it is.
Point and LineString features (OSM nodes and ways that are not footprints) are skipped.

Only the simulator reads the world: the ground learns it from `OBSTACLE_DISTANCE`.

    world = World.load("missions/worlds/example-world.geojson")
    local = world.local(vehicle.frame)        # in one vehicle's east/north metres
    local.blocks(e, n, alt_m)                 # inside an obstacle at that altitude?
    local.ranges(e, n, alt_m, yaw_rad, 50.0)  # (72,) metres to the nearest obstacle
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uavcover.geo import LocalFrame

__all__ = ["LEVEL_HEIGHT_M", "SECTORS", "Building", "LocalWorld", "World", "WorldError"]

SECTORS = 72
"""OBSTACLE_DISTANCE's 72 sectors of 5 degrees."""
LEVEL_HEIGHT_M = 3.0
"""Height of one `building:levels` storey, when a footprint has no height."""
_SUB_RAYS = (-2.0, 0.0, 2.0)  # degrees around a sector's centre: a thin corner is not missed
_HEIGHT_RE = re.compile(r"^\s*([0-9]+(?:\.[0-9]+)?)\s*(m|meters|metres)?\s*$")


class WorldError(ValueError):
    """A world file that cannot be used; the message is one line naming file and feature."""


@dataclass(frozen=True)
class Building:
    """One footprint: rings of (lat_deg, lon_deg) (exterior first, then holes), a height."""

    rings: tuple[tuple[tuple[float, float], ...], ...]
    height_m: float
    """Height above the home ground, metres."""
    name: str
    """What the file calls it (its id or name), for messages."""


@dataclass(frozen=True)
class World:
    """Every footprint of a world file, in WGS84."""

    buildings: tuple[Building, ...]
    source: str = ""

    @classmethod
    def load(cls, path: str | Path) -> World:
        """Read and validate a world file; WorldError (one line) if it cannot be used."""
        p = Path(path)
        try:
            doc = json.loads(p.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise WorldError(f"{p}: no such world file") from None
        except (OSError, UnicodeDecodeError) as e:
            raise WorldError(f"{p}: cannot read the world file ({e.__class__.__name__})") from None
        except json.JSONDecodeError as e:
            raise WorldError(f"{p}:{e.lineno}: not JSON ({e.msg})") from None
        return cls.from_geojson(doc, str(p))

    @classmethod
    def from_geojson(cls, doc: Any, source: str = "world") -> World:
        """Build from a parsed GeoJSON FeatureCollection; WorldError if it cannot be used."""
        if not isinstance(doc, dict) or doc.get("type") != "FeatureCollection":
            raise WorldError(f"{source}: a world is a GeoJSON FeatureCollection")
        features = doc.get("features")
        if not isinstance(features, list):
            raise WorldError(f"{source}: 'features' must be a list")
        out: list[Building] = []
        for i, f in enumerate(features):
            where = f"{source} features[{i}]"
            if not isinstance(f, dict) or not isinstance(f.get("geometry"), dict):
                raise WorldError(f"{where}: not a Feature with a geometry")
            geom = f["geometry"]
            kind = geom.get("type")
            if kind in ("Point", "MultiPoint", "LineString", "MultiLineString"):
                continue  # an OSM node or way that is not a footprint
            if kind not in ("Polygon", "MultiPolygon"):
                raise WorldError(f"{where}: geometry {kind!r} is not a Polygon or MultiPolygon")
            props = f.get("properties") or {}
            if not isinstance(props, dict):
                raise WorldError(f"{where}: properties must be an object")
            name = str(f.get("id") or props.get("name") or props.get("@id") or f"features[{i}]")
            height = _height_of(props, where)
            polys = [geom.get("coordinates")] if kind == "Polygon" else geom.get("coordinates")
            if not isinstance(polys, list) or not polys:
                raise WorldError(f"{where}: {kind} has no coordinates")
            for poly in polys:
                out.append(Building(_rings_of(poly, where), height, name))
        return cls(tuple(out), source)

    def obstacles_at(self, alt_m: float) -> list[Building]:
        """The footprints that are obstacles at `alt_m` metres above home."""
        return [b for b in self.buildings if b.height_m >= alt_m]

    def local(self, frame: LocalFrame) -> LocalWorld:
        """This world in `frame`'s east/north metres (one vehicle's home frame)."""
        edges, owner, heights, boxes = [], [], [], []
        for k, b in enumerate(self.buildings):
            lo = np.inf * np.ones(2)
            hi = -lo
            for ring in b.rings:
                lat = np.array([p[0] for p in ring])
                lon = np.array([p[1] for p in ring])
                e, n = frame.to_local(lat, lon)
                xy = np.stack([np.asarray(e, float), np.asarray(n, float)], axis=1)
                edges.append(np.concatenate([xy[:-1], xy[1:]], axis=1))
                owner.append(np.full(len(xy) - 1, k))
                lo, hi = np.minimum(lo, xy.min(axis=0)), np.maximum(hi, xy.max(axis=0))
            heights.append(b.height_m)
            boxes.append(np.concatenate([lo, hi]))
        if not edges:
            return LocalWorld(np.zeros((0, 4)), np.zeros(0, int), np.zeros(0), np.zeros((0, 4)))
        return LocalWorld(
            np.concatenate(edges), np.concatenate(owner), np.asarray(heights), np.asarray(boxes)
        )

    def describe(self, flight_alt_m: float | None = None) -> str:
        """One line: how many footprints, how tall, and how many are obstacles at an altitude."""
        if not self.buildings:
            return f"world {self.source}: no footprints"
        hs = [b.height_m for b in self.buildings]
        line = f"world {self.source}: {len(hs)} footprints, {min(hs):g} to {max(hs):g} m tall"
        if flight_alt_m is not None:
            line += f", {len(self.obstacles_at(flight_alt_m))} obstacles at {flight_alt_m:g} m"
        return line


@dataclass(frozen=True)
class LocalWorld:
    """A world in one vehicle's local frame, as arrays for fast queries.

    edges:   (S, 4) every ring edge as (e0, n0, e1, n1), metres.
    owner:   (S,) index of the footprint each edge belongs to.
    heights: (B,) height above home of each footprint, metres.
    boxes:   (B, 4) bounding box (e_min, n_min, e_max, n_max) of each footprint, metres.
    """

    edges: np.ndarray
    owner: np.ndarray
    heights: np.ndarray
    boxes: np.ndarray

    def _near(self, e: float, n: float, alt_m: float, reach_m: float) -> np.ndarray:
        """Indices of the edges of footprints that are obstacles at alt_m and whose bounding
        box comes within reach_m of (e, n)."""
        b = self.boxes
        near = (
            (self.heights >= alt_m)
            & (b[:, 0] <= e + reach_m)
            & (b[:, 2] >= e - reach_m)
            & (b[:, 1] <= n + reach_m)
            & (b[:, 3] >= n - reach_m)
        )
        if not near.any():
            return np.zeros(0, dtype=np.int64)
        return np.nonzero(near[self.owner])[0]

    def blocks(self, e: float, n: float, alt_m: float) -> bool:
        """Whether (e, n) at alt_m metres above home lies inside an obstacle. Even-odd rule
        per footprint, so a footprint's holes (courtyards) are free."""
        idx = self._near(e, n, alt_m, 0.0)
        if len(idx) == 0:
            return False
        e0, n0, e1, n1 = self.edges[idx].T
        dn = np.where(n1 == n0, 1.0, n1 - n0)
        crosses = ((n0 > n) != (n1 > n)) & (e < (e1 - e0) * (n - n0) / dn + e0)
        counts = np.bincount(self.owner[idx][crosses], minlength=len(self.heights))
        return bool((counts % 2 == 1).any())

    def ranges(
        self, e: float, n: float, alt_m: float, yaw_rad: float, max_range_m: float
    ) -> np.ndarray:
        """(72,) metres to the nearest obstacle in each 5-degree sector, inf where none within
        max_range_m. Sector i is centred on yaw + 5 i degrees clockwise (body frame: 0 is
        the vehicle's front, as OBSTACLE_DISTANCE in MAV_FRAME_BODY_FRD with offset 0); each
        sector is the nearest of three rays across it."""
        out = np.full(SECTORS, np.inf)
        idx = self._near(e, n, alt_m, max_range_m)
        if len(idx) == 0:
            return out
        seg = self.edges[idx]
        centre = np.arange(SECTORS) * (360.0 / SECTORS)
        ang = np.radians(centre[:, None] + np.asarray(_SUB_RAYS)[None, :]) + yaw_rad  # (72, 3)
        dx, dy = np.sin(ang).ravel(), np.cos(ang).ravel()  # east, north of each ray
        ax, ay = seg[:, 0] - e, seg[:, 1] - n
        sx, sy = seg[:, 2] - seg[:, 0], seg[:, 3] - seg[:, 1]
        # ray p = t * d, segment q = a + u * s: t = (a x s) / (d x s), u = (a x d) / (d x s)
        den = dx[:, None] * sy[None, :] - dy[:, None] * sx[None, :]
        ok = np.abs(den) > 1e-12
        den = np.where(ok, den, 1.0)
        t = (ax[None, :] * sy[None, :] - ay[None, :] * sx[None, :]) / den
        u = (ax[None, :] * dy[:, None] - ay[None, :] * dx[:, None]) / den
        hit = ok & (t >= 0.0) & (u >= 0.0) & (u <= 1.0) & (t <= max_range_m)
        t = np.where(hit, t, np.inf).min(axis=1).reshape(SECTORS, len(_SUB_RAYS))
        return t.min(axis=1)


def _height_of(props: dict[str, Any], where: str) -> float:
    """height_m, else OSM height, else building:levels x LEVEL_HEIGHT_M; WorldError if none."""
    for key in ("height_m", "height"):
        if key in props and props[key] is not None:
            h = _number(props[key])
            if h is None or not math.isfinite(h) or h < 0:
                raise WorldError(f"{where}: {key} {props[key]!r} is not a height >= 0 m")
            return h
    levels = props.get("building:levels")
    if levels is not None:
        n = _number(levels)
        if n is None or n < 0:
            raise WorldError(f"{where}: building:levels {levels!r} is not a number >= 0")
        return n * LEVEL_HEIGHT_M
    raise WorldError(f"{where}: no height (give height_m in metres above home)")


def _number(v: Any) -> float | None:
    if isinstance(v, bool):
        return None
    if isinstance(v, int | float):
        return float(v)
    if isinstance(v, str):
        m = _HEIGHT_RE.match(v)
        return float(m.group(1)) if m else None
    return None


def _rings_of(poly: Any, where: str) -> tuple[tuple[tuple[float, float], ...], ...]:
    """A GeoJSON polygon's rings as closed (lat, lon) tuples; WorldError if malformed."""
    if not isinstance(poly, list) or not poly:
        raise WorldError(f"{where}: a polygon is a list of rings")
    rings = []
    for ring in poly:
        if not isinstance(ring, list) or len(ring) < 3:
            raise WorldError(f"{where}: a ring needs at least 3 positions")
        pts = []
        for pos in ring:
            if (
                not isinstance(pos, list | tuple)
                or len(pos) < 2
                or not all(isinstance(x, int | float) and not isinstance(x, bool) for x in pos[:2])
            ):
                raise WorldError(f"{where}: position {pos!r} is not [lon, lat]")
            lon, lat = float(pos[0]), float(pos[1])
            if not (-180 <= lon <= 180 and -90 <= lat <= 90):
                raise WorldError(f"{where}: position {pos!r} is out of range (GeoJSON is lon, lat)")
            pts.append((lat, lon))
        if pts[0] != pts[-1]:
            pts.append(pts[0])
        if len(pts) < 4:
            raise WorldError(f"{where}: a ring needs at least 3 distinct positions")
        rings.append(tuple(pts))
    return tuple(rings)
