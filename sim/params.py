"""The vehicle's parameters: a small PX4-named set a ground station can read and set.

On the wire, integer parameters travel byte-wise in PARAM_VALUE.param_value (the int32's
bytes reinterpreted as a float), as PX4 does and as AUTOPILOT_VERSION's
PARAM_ENCODE_BYTEWISE capability tells MAVSDK and QGroundControl.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

from sim.mav import mavlink

__all__ = ["DEFAULTS", "ParamTable", "from_wire", "to_wire"]

_REAL = mavlink.MAV_PARAM_TYPE_REAL32
_INT = mavlink.MAV_PARAM_TYPE_INT32

# name -> (default, type, min, max). Names and defaults follow PX4 where PX4 has one;
# SIM_* are this simulator's own.
DEFAULTS: dict[str, tuple[float, int, float, float]] = {
    "NAV_ACC_RAD": (2.0, _REAL, 0.05, 200.0),  # waypoint acceptance radius, m (PX4: 10)
    "NAV_MC_ALT_RAD": (0.8, _REAL, 0.05, 10.0),  # altitude acceptance, m
    "MPC_XY_CRUISE": (5.0, _REAL, 0.5, 20.0),  # cruise (air)speed in missions, m/s
    "MPC_ACC_HOR": (3.0, _REAL, 0.5, 15.0),  # horizontal acceleration limit, m/s^2
    "MPC_Z_VEL_MAX_UP": (3.0, _REAL, 0.5, 8.0),  # climb rate limit, m/s
    "MPC_Z_VEL_MAX_DN": (1.5, _REAL, 0.5, 4.0),  # descent rate limit, m/s
    "MPC_LAND_SPEED": (0.7, _REAL, 0.2, 3.0),  # final descent rate, m/s
    "MPC_YAWRAUTO_MAX": (90.0, _REAL, 5.0, 360.0),  # yaw rate limit, deg/s
    "MIS_TAKEOFF_ALT": (2.5, _REAL, 0.5, 100.0),  # takeoff altitude above home, m
    "RTL_RETURN_ALT": (30.0, _REAL, 0.0, 150.0),  # minimum altitude while returning, m
    "COM_DL_LOSS_T": (10.0, _REAL, 1.0, 300.0),  # GCS heartbeat loss time, s
    "NAV_DLL_ACT": (0, _INT, 0, 6),  # datalink-loss action: 0 off, 2 RTL (PX4 enum)
    "COM_OF_LOSS_T": (1.0, _REAL, 0.1, 60.0),  # offboard setpoint loss time, s
    "BAT_LOW_THR": (0.15, _REAL, 0.05, 0.5),  # low battery: RTL
    "BAT_CRIT_THR": (0.07, _REAL, 0.01, 0.5),  # critical battery: land
    "GF_ACTION": (3, _INT, 0, 5),  # breach: 0 none, 1 warn, 2 hold, 3 RTL, 4 terminate, 5 land
    "MPC_XY_VEL_MAX": (12.0, _REAL, 1.0, 25.0),  # horizontal airspeed limit, m/s
    "SIM_AIR_RESERVE": (1.5, _REAL, 1.0, 5.0),  # leg airspeed budget / cruise speed
    "SIM_BAT_FLT_S": (1500.0, _REAL, 10.0, 36000.0),  # flight time on a full battery, s
}


@dataclass
class _Param:
    value: float
    kind: int
    low: float
    high: float


class ParamTable:
    """Parameters by name, in a fixed order (their PARAM_VALUE index)."""

    def __init__(self) -> None:
        self._params = {name: _Param(d, k, lo, hi) for name, (d, k, lo, hi) in DEFAULTS.items()}
        self._names = list(self._params)

    def __getitem__(self, name: str) -> float:
        return self._params[name].value

    def __len__(self) -> int:
        return len(self._names)

    def names(self) -> list[str]:
        """All names in index order."""
        return list(self._names)

    def index_of(self, name: str) -> int:
        """The index of `name`, or -1."""
        try:
            return self._names.index(name)
        except ValueError:
            return -1

    def name_at(self, index: int) -> str | None:
        """The name at `index`, or None when out of range."""
        return self._names[index] if 0 <= index < len(self._names) else None

    def kind(self, name: str) -> int:
        """The MAV_PARAM_TYPE of `name`."""
        return self._params[name].kind

    def set(self, name: str, value: float) -> bool:
        """Set `name` to `value` clamped to its range; False for unknown names or NaN."""
        p = self._params.get(name)
        if p is None or value != value:
            return False
        value = min(max(float(value), p.low), p.high)
        p.value = float(round(value)) if p.kind == _INT else value
        return True


_INT_TYPES = {
    mavlink.MAV_PARAM_TYPE_INT8,
    mavlink.MAV_PARAM_TYPE_INT16,
    _INT,
    mavlink.MAV_PARAM_TYPE_UINT8,
    mavlink.MAV_PARAM_TYPE_UINT16,
    mavlink.MAV_PARAM_TYPE_UINT32,
}


def to_wire(value: float, kind: int) -> float:
    """PARAM_VALUE.param_value for a parameter of MAV_PARAM_TYPE `kind` (byte-wise ints)."""
    if kind in _INT_TYPES:
        return struct.unpack("<f", struct.pack("<i", int(value)))[0]
    return float(value)


def from_wire(param_value: float, param_type: int) -> float:
    """The value a PARAM_SET carries, given the type it says it is (byte-wise ints)."""
    if param_type in _INT_TYPES:
        raw = struct.unpack("<i", struct.pack("<f", param_value))[0]
        return float(raw)
    return float(param_value) if math.isfinite(param_value) else math.nan
