"""Commands with ACK handling and retries: arm, takeoff, modes, mission start, RTL, land, ...

Every command is a COMMAND_LONG, resent (confirmation field counting up) until a
COMMAND_ACK for it comes from the vehicle, at most `retries` times `timeout_s` apart
(MAVSDK's 0.5 s, 3 retries); MAV_RESULT_IN_PROGRESS extends the wait to 3 s. A refusal
raises `CommandError` carrying the result and the STATUSTEXT the vehicle sent with it.
Modes are set with MAV_CMD_DO_SET_MODE in the vehicle's own encoding (PX4 main/sub mode
or ArduPilot mode number, from its HEARTBEAT's autopilot field). On ArduPilot a mission
starts with AUTO plus MAV_CMD_MISSION_START (ArduCopter on the ground flies AUTO only
after it), and RTL and land are the RTL and LAND modes.
"""

from __future__ import annotations

import math
import time

from uavcover.errors import LinkError
from uavcover.link.connection import Link
from uavcover.link.mav import FORCE_ARM_MAGIC, encode_mode, mavlink, result_name

M = mavlink
_IN_PROGRESS_S = 3.0
_REASON_WAIT_S = 0.15  # a refusal's STATUSTEXT may arrive just after its ACK


class CommandError(LinkError):
    """A command the vehicle refused or never acknowledged."""

    def __init__(self, system_id: int, name: str, result: str, reason: str = "") -> None:
        self.system_id, self.name, self.result, self.reason = system_id, name, result, reason
        text = f"vehicle {system_id}: {name} {result.lower().replace('_', ' ')}"
        super().__init__(text + (f": {reason}" if reason else ""))


def _name(cmd: int) -> str:
    entry = M.enums["MAV_CMD"].get(cmd)
    return entry.name.removeprefix("MAV_CMD_") if entry else f"command {cmd}"


def command(
    link: Link,
    sysid: int,
    cmd: int,
    *params: float,
    timeout_s: float = 0.5,
    retries: int = 3,
    name: str | None = None,
) -> None:
    """Send COMMAND_LONG `cmd` (unset params NaN) until ACKed; CommandError unless accepted."""
    p = [float(x) for x in params] + [math.nan] * (7 - len(params))
    label = name or _name(cmd)

    def ack(m: mavlink.MAVLink_message) -> bool:
        return m.get_srcSystem() == sysid and m.get_type() == "COMMAND_ACK" and m.command == cmd

    state = link.vehicles.get(sysid)
    sent_at = time.monotonic()
    with link.subscribe(ack) as sub:
        for attempt in range(retries + 1):
            link.send(link.mav.command_long_encode(sysid, 1, cmd, min(attempt, 255), *p), sysid)
            wait = timeout_s
            while True:
                m = sub.get(wait)
                if m is None or m.result != M.MAV_RESULT_IN_PROGRESS:
                    break
                wait = _IN_PROGRESS_S
            if m is None:
                continue
            if m.result == M.MAV_RESULT_ACCEPTED:
                return
            time.sleep(_REASON_WAIT_S)
            reason = state.recent_text(sent_at) if state is not None else ""
            raise CommandError(sysid, label, result_name(m.result), reason)
    raise CommandError(sysid, label, "TIMEOUT", f"no COMMAND_ACK after {retries} retries")


def _autopilot(link: Link, sysid: int) -> int:
    state = link.vehicles.get(sysid)
    return state.autopilot if state is not None else M.MAV_AUTOPILOT_PX4


def _ardupilot(link: Link, sysid: int) -> bool:
    return _autopilot(link, sysid) == M.MAV_AUTOPILOT_ARDUPILOTMEGA


def set_mode(link: Link, sysid: int, mode: str) -> None:
    """Switch to a named mode (HOLD, MISSION, RTL, LAND, OFFBOARD, TAKEOFF, ...)."""
    try:
        base, main, sub = encode_mode(_autopilot(link, sysid), mode)
    except KeyError:
        raise CommandError(sysid, f"mode {mode}", "UNSUPPORTED", "no such mode") from None
    state = link.vehicles.get(sysid)
    if state is not None and state.armed:
        base |= M.MAV_MODE_FLAG_SAFETY_ARMED
    command(link, sysid, M.MAV_CMD_DO_SET_MODE, base, main, sub, name=f"mode {mode}")


def arm(link: Link, sysid: int, force: bool = False) -> None:
    """Arm (MAV_CMD_COMPONENT_ARM_DISARM 1)."""
    magic = FORCE_ARM_MAGIC if force else math.nan
    command(link, sysid, M.MAV_CMD_COMPONENT_ARM_DISARM, 1, magic, name="arm")


def disarm(link: Link, sysid: int, force: bool = False) -> None:
    """Disarm (refused in the air unless forced)."""
    magic = FORCE_ARM_MAGIC if force else math.nan
    command(link, sysid, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, magic, name="disarm")


def takeoff(link: Link, sysid: int, alt_rel_m: float) -> None:
    """Take off to `alt_rel_m` above home (param 7 AMSL, as QGC sends it to PX4).

    ArduPilot takes off in GUIDED with param 7 relative to home.
    """
    state = link.vehicles.get(sysid)
    if _autopilot(link, sysid) == M.MAV_AUTOPILOT_ARDUPILOTMEGA:
        set_mode(link, sysid, "OFFBOARD")
        command(
            link, sysid, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, alt_rel_m
        )
        return
    home = state.home_alt_amsl_m if state is not None else None
    if home is None:
        raise CommandError(sysid, "takeoff", "FAILED", "no position from the vehicle yet")
    command(
        link, sysid, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, home + alt_rel_m
    )


def start_mission(link: Link, sysid: int) -> None:
    """Fly the uploaded mission from its current item (mission mode, as MAVSDK does).

    ArduPilot: AUTO, then MAV_CMD_MISSION_START, without which ArduCopter armed on the
    ground stays put in AUTO (its `auto_armed`; no RC throttle is raised here).
    """
    set_mode(link, sysid, "MISSION")
    if _ardupilot(link, sysid):
        command(link, sysid, M.MAV_CMD_MISSION_START, 0, 0, name="mission start")


def rtl(link: Link, sysid: int) -> None:
    """Return to launch and land (ArduPilot: RTL mode)."""
    if _ardupilot(link, sysid):
        set_mode(link, sysid, "RTL")
        return
    command(link, sysid, M.MAV_CMD_NAV_RETURN_TO_LAUNCH, name="RTL")


def land(link: Link, sysid: int) -> None:
    """Land where it is (ArduPilot: LAND mode)."""
    if _ardupilot(link, sysid):
        set_mode(link, sysid, "LAND")
        return
    command(link, sysid, M.MAV_CMD_NAV_LAND, 0, 0, 0, math.nan, math.nan, math.nan, math.nan)


def arm_for_flight(link: Link, sysid: int) -> None:
    """Arm to fly: on ArduPilot first GUIDED, as ArduCopter arms only in some modes (not
    AUTO, RTL or LAND: "Mode not armable"); PX4 arms in any mode it is in."""
    if _ardupilot(link, sysid):
        set_mode(link, sysid, "OFFBOARD")  # GUIDED
    arm(link, sysid)


def change_speed(link: Link, sysid: int, speed_m_s: float) -> None:
    """Ground speed for legs and position targets."""
    command(link, sysid, M.MAV_CMD_DO_CHANGE_SPEED, 1, speed_m_s, -1, 0, name="change speed")


_POSITION_ONLY = 0x0DF8  # use lat/lon/alt; ignore velocity, acceleration, yaw, yaw rate


def position_target(
    link: Link, sysid: int, lat_deg: float, lon_deg: float, alt_rel_m: float
) -> None:
    """One SET_POSITION_TARGET_GLOBAL_INT (offboard/guided); stream it, it is not ACKed."""
    link.send(
        link.mav.set_position_target_global_int_encode(
            0,
            sysid,
            1,
            M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            _POSITION_ONLY,
            round(lat_deg * 1e7),
            round(lon_deg * 1e7),
            alt_rel_m,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
            0,
        ),
        sysid,
    )
