"""What the vehicles sense: OBSTACLE_DISTANCE turned into blocked cells of the mission grid.

A vehicle's distance sensor reports `OBSTACLE_DISTANCE` (the message PX4's collision
prevention and ArduPilot's proximity library consume): up to 72 sectors, each the distance
in cm to the nearest obstacle in it, `max_distance + 1` where there is none within range
and UINT16_MAX where the sector is not measured. Sector i points `angle_offset + i *
increment` degrees clockwise from the vehicle's front in MAV_FRAME_BODY_FRD, or from
north in the north-aligned frames (MAV_FRAME_GLOBAL, the default, and MAV_FRAME_LOCAL_NED).

`decode` turns one message plus the vehicle's position and heading at that moment into a
`Scan` (bearings from north, ranges in metres). `ObstacleMap.add` places each echo on the
grid: the points just behind the echo (`BEHIND_M` into the obstacle) across the sector's
width, and marks the cells holding them blocked. That is conservative on purpose -- a
cell is blocked when any part of it is an obstacle surface -- so a leg between the
centres of two free neighbour cells (no corner cutting, as in the env) never touches an
obstacle that was sensed. The echo points themselves (rounded to 1 m) are kept for the
re-plan's safety check and the log.

The ground never reads the simulator's world: what it knows of obstacles is what the
vehicles sent.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import numpy as np

from uavcover.geo import GridFrame
from uavcover.link.mav import mavlink

M = mavlink

__all__ = ["BEHIND_M", "NORTH_FRAMES", "ObstacleMap", "Scan", "decode"]

#: Frames whose sector 0 is north + angle_offset (the spec's default is MAV_FRAME_GLOBAL).
NORTH_FRAMES = frozenset({M.MAV_FRAME_GLOBAL, M.MAV_FRAME_LOCAL_NED, M.MAV_FRAME_GLOBAL_INT})
#: How far past an echo the obstacle is assumed to be, metres: the echo is its surface.
BEHIND_M = 0.5
_UNKNOWN = 65535


@dataclass(frozen=True)
class Scan:
    """One OBSTACLE_DISTANCE placed in the world.

    lat_deg, lon_deg, alt_rel_m: where the vehicle was (degrees, metres above home).
    bearings_deg: (S,) each measured sector's direction, clockwise from north.
    ranges_m:     (S,) distance to an obstacle, inf where none within max_range_m.
    half_width_deg: half a sector's width.
    """

    lat_deg: float
    lon_deg: float
    alt_rel_m: float
    bearings_deg: np.ndarray
    ranges_m: np.ndarray
    half_width_deg: float
    max_range_m: float

    @property
    def echoes(self) -> int:
        """How many sectors saw an obstacle."""
        return int(np.isfinite(self.ranges_m).sum())


def decode(
    msg: mavlink.MAVLink_message,
    lat_deg: float,
    lon_deg: float,
    alt_rel_m: float,
    heading_deg: float,
) -> Scan | None:
    """A Scan from one OBSTACLE_DISTANCE sent at (lat, lon, alt) with the vehicle heading
    `heading_deg` (clockwise from north); None if its frame is not one we can place or a
    body-frame scan comes without a heading."""
    inc = float(msg.increment_f) if msg.increment_f else float(msg.increment)
    if inc == 0.0 or not math.isfinite(inc):
        return None
    if msg.frame == M.MAV_FRAME_BODY_FRD:
        if not math.isfinite(heading_deg):
            return None
        zero = heading_deg + float(msg.angle_offset)
    elif msg.frame in NORTH_FRAMES:
        zero = float(msg.angle_offset)
    else:
        return None
    d = np.asarray(msg.distances, dtype=np.int64)
    n = min(len(d), round(360.0 / abs(inc)))
    d = d[:n]
    lo, hi = int(msg.min_distance), int(msg.max_distance)
    measured = (d != _UNKNOWN) & (d >= lo)
    ranges = np.where(d <= hi, d / 100.0, np.inf)
    bearings = (zero + inc * np.arange(n)) % 360.0
    return Scan(
        float(lat_deg),
        float(lon_deg),
        float(alt_rel_m),
        bearings[measured],
        ranges[measured],
        abs(inc) / 2.0,
        hi / 100.0,
    )


class ObstacleMap:
    """The obstacles the team has sensed, on the mission grid. Thread-safe.

    blocked: (H, W) bool grid cells holding an obstacle surface.
    """

    def __init__(self, grid: GridFrame) -> None:
        self.grid = grid
        self.blocked = np.zeros(grid.shape, dtype=bool)
        self._points: set[tuple[int, int]] = set()  # echo points, local metres, rounded
        self.scans = 0
        self.lock = threading.Lock()

    @property
    def points_local(self) -> np.ndarray:
        """(P, 2) east/north metres of the echo points seen so far (1 m resolution)."""
        with self.lock:
            return np.asarray(sorted(self._points), dtype=float).reshape(-1, 2)

    def add(self, scan: Scan) -> list[tuple[int, int]]:
        """Place a scan; returns the grid cells it newly blocks (row, col)."""
        e0, n0 = (float(x) for x in self.grid.frame.to_local(scan.lat_deg, scan.lon_deg))
        hit = np.isfinite(scan.ranges_m)
        with self.lock:
            self.scans += 1
        if not hit.any():
            return []
        r = scan.ranges_m[hit] + BEHIND_M
        b = scan.bearings_deg[hit]
        # across the sector: its centre and 0.8 of its half-width either side
        spread = np.array([-0.8, 0.0, 0.8]) * scan.half_width_deg
        ang = np.radians(b[:, None] + spread[None, :])
        e = e0 + r[:, None] * np.sin(ang)
        n = n0 + r[:, None] * np.cos(ang)
        row, col = self.grid.local_to_grid(e.ravel(), n.ravel())
        row, col = np.floor(row).astype(np.int64), np.floor(col).astype(np.int64)
        inside = (row >= 0) & (row < self.grid.rows) & (col >= 0) & (col < self.grid.cols)
        echo_e = e0 + (r - BEHIND_M) * np.sin(np.radians(b))
        echo_n = n0 + (r - BEHIND_M) * np.cos(np.radians(b))
        new: list[tuple[int, int]] = []
        with self.lock:
            for rr, cc in zip(row[inside], col[inside], strict=True):
                if not self.blocked[rr, cc]:
                    self.blocked[rr, cc] = True
                    new.append((int(rr), int(cc)))
            self._points.update(
                zip(
                    np.rint(echo_e).astype(int).tolist(),
                    np.rint(echo_n).astype(int).tolist(),
                    strict=True,
                )
            )
        return new

    def snapshot(self) -> np.ndarray:
        """A copy of `blocked`, taken under the lock."""
        with self.lock:
            return self.blocked.copy()
