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

# PX4 custom_mode = (sub_mode << 24) | (main_mode << 16) (px4_custom_mode.h), the
# (main, sub) pairs from pymavlink's table of them (mavutil.px4_map: name -> (base_mode,
# main, sub)); PX4's HOLD is its AUTO_LOITER. READY (AUTO_READY, 4 / 1) is missing there.
_PX4 = {name: (main, sub) for name, (_, main, sub) in mavutil.px4_map.items()}
PX4_MODES: dict[str, tuple[int, int]] = {
    "MANUAL": _PX4["MANUAL"],
    "ALTCTL": _PX4["ALTCTL"],
    "POSCTL": _PX4["POSCTL"],
    "READY": (4, 1),
    "TAKEOFF": _PX4["TAKEOFF"],
    "HOLD": _PX4["LOITER"],
    "MISSION": _PX4["MISSION"],
    "RTL": _PX4["RTL"],
    "LAND": _PX4["LAND"],
    "ACRO": _PX4["ACRO"],
    "OFFBOARD": _PX4["OFFBOARD"],
    "STABILIZED": _PX4["STABILIZED"],
}
# ArduCopter custom_mode is a plain number (pymavlink's mavutil.mode_mapping_acm names
# them); GUIDED plays the part of PX4's OFFBOARD, and takeoff is flown in GUIDED.
_ACM = {name: number for number, name in mavutil.mode_mapping_acm.items()}
ARDUPILOT_MODES: dict[str, int] = {
    "STABILIZE": _ACM["STABILIZE"],
    "ALT_HOLD": _ACM["ALT_HOLD"],
    "MISSION": _ACM["AUTO"],
    "OFFBOARD": _ACM["GUIDED"],
    "HOLD": _ACM["LOITER"],
    "RTL": _ACM["RTL"],
    "LAND": _ACM["LAND"],
    "TAKEOFF": _ACM["GUIDED"],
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
