"""Cell paths -> MAVLink mission items (MISSION_ITEM_INT semantics).

Each vehicle's mission: NAV_TAKEOFF at its launch point, DO_CHANGE_SPEED, one NAV_WAYPOINT
per corner of its cell path (straight runs merged into one leg: no waypoint where the
direction does not change), then NAV_RETURN_TO_LAUNCH. Positional items use frame
MAV_FRAME_GLOBAL_RELATIVE_ALT_INT (x, y = degE7, z = metres above home); the others use
MAV_FRAME_MISSION. The acceptance radius is half a cell.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import common as _mav

from uavcover.geo import GridFrame

# The MAVLink numbers missions use, by their names in pymavlink's generated enums.
MAV_FRAME_MISSION = _mav.MAV_FRAME_MISSION
MAV_FRAME_GLOBAL_RELATIVE_ALT = _mav.MAV_FRAME_GLOBAL_RELATIVE_ALT
MAV_FRAME_GLOBAL_RELATIVE_ALT_INT = _mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
MAV_CMD_NAV_WAYPOINT = _mav.MAV_CMD_NAV_WAYPOINT
MAV_CMD_NAV_RETURN_TO_LAUNCH = _mav.MAV_CMD_NAV_RETURN_TO_LAUNCH
MAV_CMD_NAV_TAKEOFF = _mav.MAV_CMD_NAV_TAKEOFF
MAV_CMD_DO_CHANGE_SPEED = _mav.MAV_CMD_DO_CHANGE_SPEED
SPEED_TYPE_GROUND = _mav.SPEED_TYPE_GROUNDSPEED

#: A global frame's "_INT" twin -> the frame itself: the same frame, named once for
#: MISSION_ITEM_INT (coordinates as degE7) and once for the float messages. Files (.plan,
#: .waypoints) write the plain one; a vehicle that stores a compact form reports either.
PLAIN_FRAME_OF = {
    _mav.MAV_FRAME_GLOBAL_INT: _mav.MAV_FRAME_GLOBAL,
    _mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT: _mav.MAV_FRAME_GLOBAL_RELATIVE_ALT,
    _mav.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT: _mav.MAV_FRAME_GLOBAL_TERRAIN_ALT,
}


@dataclass(frozen=True)
class MissionItem:
    """One MISSION_ITEM_INT: x/y in degE7 for global frames, z in metres, NaN = default."""

    seq: int
    frame: int
    command: int
    current: int
    autocontinue: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: int
    y: int
    z: float

    @property
    def lat_deg(self) -> float:
        return self.x / 1e7

    @property
    def lon_deg(self) -> float:
        return self.y / 1e7

    @property
    def is_positional(self) -> bool:
        return self.frame in (MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, MAV_FRAME_GLOBAL_RELATIVE_ALT)


@dataclass(frozen=True)
class VehicleMission:
    """A vehicle's mission: items, plus what produced them (for checks and exports).

    cells:   (N, 2) int the corner cells its waypoints sit on, in flying order.
    home:    (lat, lon) launch and return point.
    start:   (lat, lon) where the vehicle is when it starts the mission, if not at home
             (a re-plan for a vehicle in the air); None = home.
    """

    vehicle_id: str
    sysid: int
    items: tuple[MissionItem, ...]
    cells: np.ndarray
    home: tuple[float, float]
    start: tuple[float, float] | None = None


def corner_cells(path: np.ndarray) -> np.ndarray:
    """(M, 2) the cells of a (T, 2) path where the direction changes, with both ends kept."""
    path = np.asarray(path, dtype=np.int64)
    if len(path) <= 2:
        return path.copy()
    d = np.diff(path, axis=0)
    turn = np.any(d[1:] != d[:-1], axis=1)
    keep = np.concatenate([[True], turn, [True]])
    return path[keep]


def _deg_e7(v: float) -> int:
    return round(v * 1e7)


def build_items(
    path: np.ndarray,
    grid: GridFrame,
    home: tuple[float, float],
    altitude_m: float,
    speed_m_s: float,
) -> tuple[tuple[MissionItem, ...], np.ndarray]:
    """Mission items for one (T, 2) cell path; returns (items, corner cells)."""
    cells = corner_cells(path)
    latlon = grid.cell_to_geo(cells) if len(cells) else np.zeros((0, 2))
    nan = math.nan
    radius = 0.5 * grid.cell_m
    rel = MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    items = [
        MissionItem(
            0,
            rel,
            MAV_CMD_NAV_TAKEOFF,
            1,
            1,
            0.0,
            0.0,
            0.0,
            nan,
            _deg_e7(home[0]),
            _deg_e7(home[1]),
            float(altitude_m),
        ),
        MissionItem(
            1,
            MAV_FRAME_MISSION,
            MAV_CMD_DO_CHANGE_SPEED,
            0,
            1,
            float(SPEED_TYPE_GROUND),
            float(speed_m_s),
            -1.0,
            0.0,
            0,
            0,
            0.0,
        ),
    ]
    for lat, lon in latlon:
        items.append(
            MissionItem(
                len(items),
                rel,
                MAV_CMD_NAV_WAYPOINT,
                0,
                1,
                0.0,
                radius,
                0.0,
                nan,
                _deg_e7(lat),
                _deg_e7(lon),
                float(altitude_m),
            )
        )
    items.append(
        MissionItem(
            len(items),
            MAV_FRAME_MISSION,
            MAV_CMD_NAV_RETURN_TO_LAUNCH,
            0,
            1,
            0.0,
            0.0,
            0.0,
            0.0,
            0,
            0,
            0.0,
        )
    )
    return tuple(items), cells


def waypoint_track(m: VehicleMission) -> np.ndarray:
    """(P, 2) lat/lon of the flown track: home (or the start), each waypoint, home again."""
    pts = (
        [m.start or m.home]
        + [(it.lat_deg, it.lon_deg) for it in m.items if it.command == MAV_CMD_NAV_WAYPOINT]
        + [m.home]
    )
    return np.asarray(pts, dtype=np.float64)
