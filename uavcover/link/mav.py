"""pymavlink set up once for the ground side, plus the protocol's numbers we use by name.

`MAVLINK20` must be in the environment before mavutil is imported: otherwise mavutil starts
in MAVLink 1 and, on the first v2 byte, recreates its parser and silently drops the
signing set-up (mavutil's `mavfile` switches `WIRE_PROTOCOL` and rebuilds `self.mav`).
"""

from __future__ import annotations

import os

os.environ["MAVLINK20"] = "1"

from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink

__all__ = [
    "ARDUPILOT_MODES",
    "FORCE_ARM_MAGIC",
    "PX4_MODES",
    "decode_mode",
    "encode_mode",
    "mavlink",
    "mavutil",
    "mission_result_name",
    "result_name",
]

M = mavlink

#: MAV_CMD_COMPONENT_ARM_DISARM param2 that forces arming or disarming (common.xml gives
#: the value only in the param's description; pymavlink has no constant for it).
FORCE_ARM_MAGIC = 21196

# PX4 custom_mode = (sub_mode << 24) | (main_mode << 16) (px4_custom_mode.h).
PX4_MODES: dict[str, tuple[int, int]] = {
    "MANUAL": (1, 0),
    "ALTCTL": (2, 0),
    "POSCTL": (3, 0),
    "READY": (4, 1),
    "TAKEOFF": (4, 2),
    "HOLD": (4, 3),
    "MISSION": (4, 4),
    "RTL": (4, 5),
    "LAND": (4, 6),
    "ACRO": (5, 0),
    "OFFBOARD": (6, 0),
    "STABILIZED": (7, 0),
}
# ArduCopter custom_mode is a plain number; GUIDED plays the part of PX4's OFFBOARD.
ARDUPILOT_MODES: dict[str, int] = {
    "STABILIZE": 0,
    "ALT_HOLD": 2,
    "MISSION": 3,  # AUTO
    "OFFBOARD": 4,  # GUIDED
    "HOLD": 5,  # LOITER
    "RTL": 6,
    "LAND": 9,
    "TAKEOFF": 4,  # takeoff is flown in GUIDED
}


def encode_mode(autopilot: int, name: str) -> tuple[int, int, int]:
    """(base_mode, custom_mode main, custom_mode sub) for MAV_CMD_DO_SET_MODE params 1-3.

    PX4: params 2/3 are the main and sub mode; ArduPilot: param 2 is the mode number.
    KeyError if the autopilot has no such mode.
    """
    base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    if autopilot == M.MAV_AUTOPILOT_ARDUPILOTMEGA:
        return base, ARDUPILOT_MODES[name], 0
    main, sub = PX4_MODES[name]
    return base, main, sub


def decode_mode(autopilot: int, base_mode: int, custom_mode: int) -> str:
    """A mode name from HEARTBEAT fields ("UNKNOWN" when not in custom mode)."""
    if not base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        return "UNKNOWN"
    if autopilot == M.MAV_AUTOPILOT_ARDUPILOTMEGA:
        for name, number in ARDUPILOT_MODES.items():
            if number == custom_mode and name != "TAKEOFF":
                return name
        return f"MODE_{custom_mode}"
    main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
    for name, (m, s) in PX4_MODES.items():
        if m == main and (s == sub or (s == 0 and main != 4)):
            return name
    return f"PX4_{main}.{sub}"


def result_name(result: int) -> str:
    """MAV_RESULT name without the prefix (e.g. "DENIED")."""
    entry = M.enums["MAV_RESULT"].get(result)
    return entry.name.removeprefix("MAV_RESULT_") if entry else str(result)


def mission_result_name(result: int) -> str:
    """MAV_MISSION_RESULT name (e.g. "MAV_MISSION_INVALID_PARAM5_X")."""
    entry = M.enums["MAV_MISSION_RESULT"].get(result)
    return entry.name if entry else f"MAV_MISSION_RESULT({result})"
