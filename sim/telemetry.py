"""Telemetry: the messages a PX4 (or ArduCopter) vehicle streams, and their scheduler.

Streams run on simulated time (10 Hz telemetry at 50x speedup is 500 messages per wall
second). HEARTBEAT does too (so that a ground station sees arming and mode changes
promptly at any speedup) but is also never further apart than its interval in link time:
it says the link is alive, and MAVSDK drops a system after 3 wall seconds without one,
whatever the speedup.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

from sim.mav import mavlink

if TYPE_CHECKING:
    from sim.vehicle import Vehicle

__all__ = ["BUILDERS", "CAPABILITIES", "StreamScheduler", "default_intervals_s"]

M = mavlink
CAPABILITIES = (
    M.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    | M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | M.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
    | M.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
    | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
)
SENSORS = (
    M.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | M.MAV_SYS_STATUS_SENSOR_3D_MAG
    | M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | M.MAV_SYS_STATUS_SENSOR_GPS
    | M.MAV_SYS_STATUS_SENSOR_BATTERY
)
PREARM_OK = M.MAV_SYS_STATUS_PREARM_CHECK
_UINT16_MAX = 65535
_INT16_MAX = 32767


def default_intervals_s(telemetry_hz: float) -> dict[int, float]:
    """Message id -> interval of the default streams (PX4 'normal' mode, roughly)."""
    fast = 1.0 / telemetry_hz
    return {
        M.MAVLINK_MSG_ID_HEARTBEAT: 1.0,
        M.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
        M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: fast,
        M.MAVLINK_MSG_ID_ATTITUDE: fast,
        M.MAVLINK_MSG_ID_VFR_HUD: 0.25,
        M.MAVLINK_MSG_ID_GPS_RAW_INT: 0.5,
        M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 1.0,
        M.MAVLINK_MSG_ID_BATTERY_STATUS: 1.0,
        M.MAVLINK_MSG_ID_HOME_POSITION: 2.0,
        M.MAVLINK_MSG_ID_MISSION_CURRENT: 1.0,
    }


def _boot_ms(v: Vehicle) -> int:
    return int(v.sim_time_s * 1000) & 0xFFFFFFFF


def heartbeat(v: Vehicle) -> mavlink.MAVLink_message:
    """HEARTBEAT: a quadrotor of the vehicle's autopilot, armed flag, custom mode."""
    return v.encoder.heartbeat_encode(
        M.MAV_TYPE_QUADROTOR,
        v.personality.mav_autopilot,
        v.base_mode,
        v.custom_mode,
        M.MAV_STATE_ACTIVE if v.armed else M.MAV_STATE_STANDBY,
        3,
    )


def sys_status(v: Vehicle) -> mavlink.MAVLink_message:
    """SYS_STATUS: sensors present/healthy, the pre-arm flag, battery."""
    health = SENSORS | (PREARM_OK if v.prearm_failure() is None else 0)
    c = v.codec.counters
    drop_rate = int(1e4 * c.bad_data / c.datagrams) if c.datagrams else 0
    return v.encoder.sys_status_encode(
        SENSORS | PREARM_OK,
        SENSORS | PREARM_OK,
        health,
        200,
        int(v.battery.voltage_v * 1000),
        int(v.battery.current_a * 100),
        round(v.battery.frac * 100),
        min(drop_rate, 10000),
        min(c.bad_data, _UINT16_MAX),
        0,
        0,
        0,
        0,
    )


def global_position_int(v: Vehicle) -> mavlink.MAVLink_message:
    """GLOBAL_POSITION_INT: degE7, mm, cm/s NED, centidegrees."""
    b = v.body
    lat, lon = v.lat_lon_deg()
    hdg = int(math.degrees(b.yaw_rad) * 100) % 36000
    return v.encoder.global_position_int_encode(
        _boot_ms(v),
        round(lat * 1e7),
        round(lon * 1e7),
        int((v.home_alt_amsl_m + b.alt_m) * 1000),
        int(b.alt_m * 1000),
        int(b.ground_north_m_s * 100),
        int(b.ground_east_m_s * 100),
        int(-b.climb_m_s * 100),
        hdg,
    )


def attitude(v: Vehicle) -> mavlink.MAVLink_message:
    """ATTITUDE: radians, rad/s."""
    b = v.body
    return v.encoder.attitude_encode(
        _boot_ms(v), b.roll_rad, b.pitch_rad, b.yaw_rad, 0.0, 0.0, b.yaw_rate_rad_s
    )


def vfr_hud(v: Vehicle) -> mavlink.MAVLink_message:
    """VFR_HUD: speeds m/s, heading deg, throttle %, AMSL altitude m, climb m/s."""
    b = v.body
    throttle = 0 if not v.armed else (15 if b.on_ground else 50)
    return v.encoder.vfr_hud_encode(
        b.airspeed_m_s,
        b.groundspeed_m_s,
        int(math.degrees(b.yaw_rad)) % 360,
        throttle,
        v.home_alt_amsl_m + b.alt_m,
        b.climb_m_s,
    )


def gps_raw_int(v: Vehicle) -> mavlink.MAVLink_message:
    """GPS_RAW_INT: a healthy 3D fix."""
    b = v.body
    lat, lon = v.lat_lon_deg()
    cog = int(math.degrees(math.atan2(b.ground_east_m_s, b.ground_north_m_s)) * 100) % 36000
    return v.encoder.gps_raw_int_encode(
        int(v.sim_time_s * 1e6),
        M.GPS_FIX_TYPE_3D_FIX,
        round(lat * 1e7),
        round(lon * 1e7),
        int((v.home_alt_amsl_m + b.alt_m) * 1000),
        80,
        120,
        int(b.groundspeed_m_s * 100),
        cog,
        14,
    )


def extended_sys_state(v: Vehicle) -> mavlink.MAVLink_message:
    """EXTENDED_SYS_STATE: landed state (on ground, in air, takeoff, landing)."""
    return v.encoder.extended_sys_state_encode(M.MAV_VTOL_STATE_UNDEFINED, v.landed_state)


def battery_status(v: Vehicle) -> mavlink.MAVLink_message:
    """BATTERY_STATUS: a 4-cell LiPo."""
    cell_mv = int(v.battery.voltage_v * 1000 / 4)
    voltages = [cell_mv] * 4 + [_UINT16_MAX] * 6
    return v.encoder.battery_status_encode(
        0,
        M.MAV_BATTERY_FUNCTION_ALL,
        M.MAV_BATTERY_TYPE_LIPO,
        _INT16_MAX,
        voltages,
        int(v.battery.current_a * 100),
        int(v.battery.used_mah),
        -1,
        round(v.battery.frac * 100),
    )


def home_position(v: Vehicle) -> mavlink.MAVLink_message:
    """HOME_POSITION: the launch point."""
    return v.encoder.home_position_encode(
        round(v.home_lat_deg * 1e7),
        round(v.home_lon_deg * 1e7),
        int(v.home_alt_amsl_m * 1000),
        0.0,
        0.0,
        0.0,
        [1.0, 0.0, 0.0, 0.0],
        0.0,
        0.0,
        0.0,
        int(v.sim_time_s * 1e6),
    )


def mission_current(v: Vehicle) -> mavlink.MAVLink_message:
    """MISSION_CURRENT: current item, total (home at seq 0 excluded), state and mode."""
    total = len(v.mission_items) - v.first_mission_seq if v.has_mission else _UINT16_MAX
    return v.encoder.mission_current_encode(
        v.mission_seq, total, v.mission_state, v.mission_mode_flag
    )


def autopilot_version(v: Vehicle) -> mavlink.MAVLink_message:
    """AUTOPILOT_VERSION: the capability bits MAVSDK and QGC check."""
    return v.encoder.autopilot_version_encode(
        CAPABILITIES,
        v.personality.flight_sw_version,
        0,
        0,
        0,
        [0] * 8,
        [0] * 8,
        [0] * 8,
        0,
        0,
        0x5349_4D00 + v.system_id,
    )


BUILDERS: dict[int, Callable[[Vehicle], mavlink.MAVLink_message]] = {
    M.MAVLINK_MSG_ID_HEARTBEAT: heartbeat,
    M.MAVLINK_MSG_ID_SYS_STATUS: sys_status,
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: global_position_int,
    M.MAVLINK_MSG_ID_ATTITUDE: attitude,
    M.MAVLINK_MSG_ID_VFR_HUD: vfr_hud,
    M.MAVLINK_MSG_ID_GPS_RAW_INT: gps_raw_int,
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: extended_sys_state,
    M.MAVLINK_MSG_ID_BATTERY_STATUS: battery_status,
    M.MAVLINK_MSG_ID_HOME_POSITION: home_position,
    M.MAVLINK_MSG_ID_MISSION_CURRENT: mission_current,
    M.MAVLINK_MSG_ID_AUTOPILOT_VERSION: autopilot_version,
}


class StreamScheduler:
    """Which streams are due: message id -> interval and next due time."""

    def __init__(self, intervals_s: dict[int, float]) -> None:
        self._defaults = dict(intervals_s)
        self._interval_s = dict(intervals_s)
        self._due_s = dict.fromkeys(intervals_s, 0.0)
        self._heartbeat_link_due_s = 0.0

    def set_interval(self, msg_id: int, interval_us: float, now_s: float) -> bool:
        """SET_MESSAGE_INTERVAL semantics: -1 off, 0 default, else microseconds."""
        if msg_id not in BUILDERS:
            return False
        if msg_id == M.MAVLINK_MSG_ID_HEARTBEAT and not 0 <= interval_us <= 1_000_000:
            return False  # nothing received may slow the heartbeat below 1 Hz or stop it
        if interval_us < 0:
            self._interval_s.pop(msg_id, None)
            self._due_s.pop(msg_id, None)
            return True
        if interval_us == 0:
            if msg_id not in self._defaults:
                self._interval_s.pop(msg_id, None)
                self._due_s.pop(msg_id, None)
                return True
            interval_s = self._defaults[msg_id]
        else:
            interval_s = max(interval_us * 1e-6, 0.001)
        self._interval_s[msg_id] = interval_s
        self._due_s[msg_id] = now_s
        return True

    def due(self, sim_s: float, link_s: float) -> list[int]:
        """Message ids to send now; reschedules them."""
        out = []
        hb = M.MAVLINK_MSG_ID_HEARTBEAT
        for msg_id, due_s in self._due_s.items():
            if sim_s >= due_s or (msg_id == hb and link_s >= self._heartbeat_link_due_s):
                out.append(msg_id)
                interval = self._interval_s[msg_id]
                # keep the cadence, but never try to catch up on a backlog
                nxt = due_s + interval
                self._due_s[msg_id] = nxt if nxt > sim_s else sim_s + interval
                if msg_id == hb:
                    self._heartbeat_link_due_s = link_s + interval
        return out
