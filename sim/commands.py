"""COMMAND_LONG / COMMAND_INT handling: every command gets a COMMAND_ACK.

COMMAND_INT carries positions as degE7 in x/y and a frame for z; COMMAND_LONG as float
degrees in param5/6 with z AMSL (PX4's reading). Unset params are NaN (MAVSDK sends NaN).

As ArduCopter (`v.personality.ardupilot`): DO_SET_MODE and SET_MODE take ArduCopter mode
numbers; NAV_TAKEOFF is accepted only in GUIDED, armed on the ground, with param 7 the
altitude above home; MISSION_START switches to AUTO and lets it fly from the ground
(`auto_armed`), from seq 1; DO_SET_MISSION_CURRENT 0 means seq 1; SET_MODE is ACKed with
the message's own id as the command (ArduPilot's GCS_MAVLINK::handle_set_mode does so).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from sim.mav import FORCE_ARM_MAGIC, RELATIVE_FRAMES, mavlink
from sim.modes import Mode

if TYPE_CHECKING:
    from sim.vehicle import Vehicle

__all__ = ["handle_command"]

M = mavlink
ACCEPTED, DENIED, UNSUPPORTED, FAILED = (
    M.MAV_RESULT_ACCEPTED,
    M.MAV_RESULT_DENIED,
    M.MAV_RESULT_UNSUPPORTED,
    M.MAV_RESULT_FAILED,
)


def _finite(value: float) -> bool:
    return value is not None and math.isfinite(value)


def _position(v: Vehicle, msg: mavlink.MAVLink_message) -> tuple[float, float, float] | None:
    """(east_m, north_m, alt_rel_m) named by a command's param5..7, or None if unset."""
    if msg.get_type() == "COMMAND_INT":
        if msg.x == 0 and msg.y == 0:
            return None
        lat, lon, z = msg.x * 1e-7, msg.y * 1e-7, msg.z
        alt = z if msg.frame in RELATIVE_FRAMES else z - v.home_alt_amsl_m
    else:
        if not (_finite(msg.param5) and _finite(msg.param6)):
            return None
        lat, lon = msg.param5, msg.param6
        alt = msg.param7 - v.home_alt_amsl_m if _finite(msg.param7) else v.body.alt_m
    if not _finite(alt):
        alt = v.body.alt_m
    if not (_finite(lat) and _finite(lon) and -90 <= lat <= 90 and -180 <= lon <= 180):
        return None
    e, n = v.local_of(lat, lon)
    if not (math.isfinite(e) and math.isfinite(n)):
        return None
    return e, n, alt


def handle_command(v: Vehicle, msg: mavlink.MAVLink_message) -> None:
    """Execute one command addressed to `v` and send its COMMAND_ACK."""
    cmd = msg.command
    result = _execute(v, msg)
    src = (msg.get_srcSystem(), msg.get_srcComponent())
    v.send(v.encoder.command_ack_encode(cmd, result, 0, 0, src[0], src[1]))
    if result == ACCEPTED and cmd == M.MAV_CMD_REQUEST_MESSAGE:
        v.send_message_now(int(msg.param1))  # after the ACK, as PX4 does
    elif result == ACCEPTED and cmd == M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
        v.send_message_now(M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)


def _execute(v: Vehicle, msg: mavlink.MAVLink_message) -> int:
    cmd = msg.command
    p1, p2 = msg.param1, msg.param2
    if cmd == M.MAV_CMD_COMPONENT_ARM_DISARM:
        force = _finite(p2) and int(p2) == FORCE_ARM_MAGIC
        if _finite(p1) and p1 >= 0.5:
            return ACCEPTED if v.arm(force=force) else DENIED
        return ACCEPTED if v.disarm("commanded", force=force) else DENIED
    if cmd == M.MAV_CMD_NAV_TAKEOFF and v.personality.ardupilot:
        alt = msg.param7 if msg.get_type() == "COMMAND_LONG" else msg.z
        if not _finite(alt) or alt < 1.0:
            v.statustext(4, "Takeoff refused: altitude below 1 m")
            return FAILED
        return ACCEPTED if v.guided_takeoff(float(alt)) else FAILED
    if cmd == M.MAV_CMD_NAV_TAKEOFF:
        alt = msg.param7 if msg.get_type() == "COMMAND_LONG" else msg.z
        alt_rel = (alt - v.home_alt_amsl_m) if _finite(alt) else math.nan
        if msg.get_type() == "COMMAND_INT" and msg.frame in RELATIVE_FRAMES and _finite(alt):
            alt_rel = alt
        if not _finite(alt_rel) or alt_rel < 1.0:
            alt_rel = v.params["MIS_TAKEOFF_ALT"]
        v.takeoff_alt_m = alt_rel
        return ACCEPTED if v.set_mode(Mode.TAKEOFF) else DENIED
    if cmd == M.MAV_CMD_NAV_LAND:
        return ACCEPTED if v.set_mode(Mode.LAND) else DENIED
    if cmd == M.MAV_CMD_NAV_RETURN_TO_LAUNCH:
        return ACCEPTED if v.set_mode(Mode.RTL) else DENIED
    if cmd == M.MAV_CMD_NAV_LOITER_UNLIM:
        return ACCEPTED if v.set_mode(Mode.HOLD) else DENIED
    if cmd == M.MAV_CMD_DO_SET_MODE:
        if not _finite(p1) or not int(p1) & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            v.statustext(4, "Only custom modes are supported")
            return DENIED
        sub = int(msg.param3) if _finite(msg.param3) else 0
        return _set_mode(v, int(p2) if _finite(p2) else -1, sub)
    if cmd == M.MAV_CMD_MISSION_START and v.personality.ardupilot:
        if v.mission_complete and v.has_mission:
            v.set_mission_current(1)  # a finished mission starts again from the top
        if not v.set_mode(Mode.MISSION):
            return FAILED
        v.auto_armed = True
        return ACCEPTED
    if cmd == M.MAV_CMD_MISSION_START:
        first = int(p1) if _finite(p1) and 0 <= p1 < len(v.mission_items) else None
        if first is None and v.mission_complete and v.mission_items:
            first = 0  # a finished mission starts again from the top
        if first is not None and (first > 0 or v.mission_complete):
            v.set_mission_current(first)
        return ACCEPTED if v.set_mode(Mode.MISSION) else DENIED
    if cmd == M.MAV_CMD_DO_SET_MISSION_CURRENT:
        seq = int(p1) if _finite(p1) else -1
        if seq == -1:
            return ACCEPTED
        return ACCEPTED if v.set_mission_current(seq) else FAILED
    if cmd == M.MAV_CMD_DO_REPOSITION:
        target = _position(v, msg)
        if target is None or v.body.on_ground:
            return DENIED
        if _finite(p1) and p1 > 0:
            v.cruise_override_m_s = float(p1)
        v.reposition_target = target
        return ACCEPTED if v.set_mode(Mode.HOLD, force_reactivate=True) else DENIED
    if cmd == M.MAV_CMD_DO_CHANGE_SPEED:
        if not _finite(p2) or p2 <= 0:
            return DENIED
        v.cruise_override_m_s = float(p2)
        v.refresh_setpoint_speed()
        return ACCEPTED
    if cmd == M.MAV_CMD_REQUEST_MESSAGE:
        return ACCEPTED if v.can_send_message(int(p1) if _finite(p1) else -1) else DENIED
    if cmd == M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
        return ACCEPTED
    if cmd == M.MAV_CMD_SET_MESSAGE_INTERVAL:
        if not (_finite(p1) and _finite(p2)):
            return DENIED
        ok = v.streams.set_interval(int(p1), p2, v.sim_time_s)
        return ACCEPTED if ok else DENIED
    return UNSUPPORTED


def _switch(v: Vehicle, mode: Mode | None, label: str) -> int:
    if mode is None:
        v.statustext(4, f"Mode {label} is not available in the simulator")
        return DENIED
    return ACCEPTED if v.set_mode(mode) else DENIED


def _set_mode(v: Vehicle, main: int, sub: int) -> int:
    label = str(main) if v.personality.ardupilot else f"{main}.{sub}"
    return _switch(v, v.personality.mode_from_command(main, sub), label)


def handle_set_mode(v: Vehicle, msg: mavlink.MAVLink_message) -> None:
    """The legacy SET_MODE message (QGC uses it): custom_mode in the autopilot's encoding.

    PX4 turns it into a DO_SET_MODE command and ACKs that, so we do too; ArduPilot ACKs
    it with the SET_MODE message id in the command field.
    """
    if not msg.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        result = DENIED
    else:
        mode = v.personality.mode_from_custom_mode(msg.custom_mode)
        result = _switch(v, mode, str(msg.custom_mode))
    acked = M.MAVLINK_MSG_ID_SET_MODE if v.personality.ardupilot else M.MAV_CMD_DO_SET_MODE
    src = (msg.get_srcSystem(), msg.get_srcComponent())
    v.send(v.encoder.command_ack_encode(acked, result, 0, 0, src[0], src[1]))
