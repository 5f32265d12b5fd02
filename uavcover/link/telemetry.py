"""What the ground knows about each vehicle, updated from the messages it sends.

One `VehicleState` per system id: position, mode, armed, mission progress, battery and
link health. Times are the ground's `time.monotonic()` seconds (`*_mono_s`) or the
vehicle's own boot clock (`boot_ms`, from GLOBAL_POSITION_INT), which runs at the
simulator's speed-up and is what flight times are measured in.
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from dataclasses import dataclass, field

from uavcover.link.mav import decode_mode, mavlink
from uavcover.link.obstacles import Scan, decode

M = mavlink


@dataclass(frozen=True)
class Fix:
    """One GLOBAL_POSITION_INT: degrees, metres above home, the vehicle's boot clock."""

    boot_ms: int
    lat_deg: float
    lon_deg: float
    alt_rel_m: float
    alt_amsl_m: float


@dataclass
class VehicleState:
    """Telemetry of one vehicle (sysid). Read it under `lock` for a consistent picture."""

    system_id: int
    autopilot: int = M.MAV_AUTOPILOT_GENERIC
    vehicle_type: int = 0
    base_mode: int = 0
    custom_mode: int = 0
    mode: str = "UNKNOWN"
    armed: bool = False
    system_status: int = 0
    fix: Fix | None = None
    heading_deg: float = math.nan
    ground_speed_m_s: float = 0.0
    landed_state: int = M.MAV_LANDED_STATE_UNDEFINED
    battery_pct: float = math.nan
    voltage_v: float = math.nan
    mission_seq: int = -1
    mission_total: int = 0
    mission_state: int = 0
    last_reached: int = -1
    home_alt_amsl_m: float | None = None
    first_heartbeat_mono_s: float | None = None
    last_heartbeat_mono_s: float | None = None
    last_message_mono_s: float = 0.0
    messages: int = 0
    seq_gaps: int = 0
    _last_seq: int | None = None
    statustexts: deque = field(default_factory=lambda: deque(maxlen=50))
    track: deque = field(default_factory=lambda: deque(maxlen=100_000))
    """Fixes not yet consumed by the coverage tracker (`take_track`)."""
    scans: deque = field(default_factory=lambda: deque(maxlen=10_000))
    """OBSTACLE_DISTANCE scans, placed at the fix and heading of their moment, not yet
    consumed by the obstacle map (`take_scans`)."""
    scans_unplaced: int = 0
    """OBSTACLE_DISTANCE messages that could not be placed (no fix yet, unknown frame)."""
    lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    # -- derived -------------------------------------------------------------------------

    @property
    def heartbeat_age_s(self) -> float:
        """Ground seconds since the last HEARTBEAT (inf before the first)."""
        if self.last_heartbeat_mono_s is None:
            return math.inf
        return time.monotonic() - self.last_heartbeat_mono_s

    @property
    def link_quality(self) -> float:
        """Fraction of frames received, from gaps in the sender's sequence numbers."""
        total = self.messages + self.seq_gaps
        return self.messages / total if total else 0.0

    @property
    def on_ground(self) -> bool:
        """Landed (EXTENDED_SYS_STATE), or disarmed near the ground if that is not sent."""
        if self.landed_state == M.MAV_LANDED_STATE_ON_GROUND:
            return True
        if self.landed_state == M.MAV_LANDED_STATE_UNDEFINED:
            return not self.armed and (self.fix is None or self.fix.alt_rel_m < 1.0)
        return False

    def recent_text(self, since_mono_s: float) -> str:
        """The latest STATUSTEXT received after `since_mono_s`, or ""."""
        for t, text in reversed(self.statustexts):
            if t >= since_mono_s:
                return text
        return ""

    def take_track(self) -> list[Fix]:
        """The fixes received since the last call, oldest first."""
        with self.lock:
            out = list(self.track)
            self.track.clear()
        return out

    def take_scans(self) -> list[Scan]:
        """The obstacle scans received since the last call, oldest first."""
        with self.lock:
            out = list(self.scans)
            self.scans.clear()
        return out

    # -- update --------------------------------------------------------------------------

    def update(self, msg: mavlink.MAVLink_message, now_mono_s: float) -> None:
        """Fold one message from this system into the state."""
        with self.lock:
            self.messages += 1
            self.last_message_mono_s = now_mono_s
            seq = msg.get_seq()
            if self._last_seq is not None:
                gap = (seq - self._last_seq - 1) % 256
                if gap < 128:  # larger ones are reordering or a restart, not loss
                    self.seq_gaps += gap
            self._last_seq = seq
            kind = msg.get_type()
            if kind == "HEARTBEAT":
                if msg.get_srcComponent() != M.MAV_COMP_ID_AUTOPILOT1:
                    return
                self.autopilot, self.vehicle_type = msg.autopilot, msg.type
                self.base_mode, self.custom_mode = msg.base_mode, msg.custom_mode
                self.mode = decode_mode(msg.autopilot, msg.base_mode, msg.custom_mode)
                self.armed = bool(msg.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
                self.system_status = msg.system_status
                if self.first_heartbeat_mono_s is None:
                    self.first_heartbeat_mono_s = now_mono_s
                self.last_heartbeat_mono_s = now_mono_s
            elif kind == "GLOBAL_POSITION_INT":
                fix = Fix(
                    msg.time_boot_ms,
                    msg.lat * 1e-7,
                    msg.lon * 1e-7,
                    msg.relative_alt * 1e-3,
                    msg.alt * 1e-3,
                )
                self.fix = fix
                self.track.append(fix)
                self.home_alt_amsl_m = fix.alt_amsl_m - fix.alt_rel_m
                if msg.hdg != 65535:
                    self.heading_deg = msg.hdg / 100.0
                self.ground_speed_m_s = math.hypot(msg.vx, msg.vy) / 100.0
            elif kind == "OBSTACLE_DISTANCE":
                # placed at the latest fix and heading: a vehicle sends it right after the
                # GLOBAL_POSITION_INT of the same moment (the simulator does)
                f = self.fix
                scan = (
                    None
                    if f is None
                    else decode(msg, f.lat_deg, f.lon_deg, f.alt_rel_m, self.heading_deg)
                )
                if scan is None:
                    self.scans_unplaced += 1
                else:
                    self.scans.append(scan)
            elif kind == "EXTENDED_SYS_STATE":
                self.landed_state = msg.landed_state
            elif kind == "SYS_STATUS":
                if msg.battery_remaining >= 0:
                    self.battery_pct = float(msg.battery_remaining)
                if msg.voltage_battery != 65535:
                    self.voltage_v = msg.voltage_battery / 1000.0
            elif kind == "BATTERY_STATUS":
                if msg.battery_remaining >= 0:
                    self.battery_pct = float(msg.battery_remaining)
            elif kind == "MISSION_CURRENT":
                self.mission_seq = msg.seq
                self.mission_total = msg.total
                self.mission_state = getattr(msg, "mission_state", 0)
            elif kind == "MISSION_ITEM_REACHED":
                self.last_reached = msg.seq
            elif kind == "HOME_POSITION":
                self.home_alt_amsl_m = msg.altitude / 1000.0
            elif kind == "STATUSTEXT":
                text = (
                    msg.text if isinstance(msg.text, str) else msg.text.decode("ascii", "replace")
                )
                self.statustexts.append((now_mono_s, text.rstrip("\x00")))

    def snapshot(self) -> dict[str, object]:
        """A plain dict for the display and the log."""
        with self.lock:
            f = self.fix
            return {
                "system_id": self.system_id,
                "mode": self.mode,
                "armed": self.armed,
                "lat_deg": f.lat_deg if f else None,
                "lon_deg": f.lon_deg if f else None,
                "alt_rel_m": f.alt_rel_m if f else None,
                "battery_pct": self.battery_pct,
                "mission_seq": self.mission_seq,
                "mission_total": self.mission_total,
                "heartbeat_age_s": self.heartbeat_age_s,
                "link_quality": self.link_quality,
            }
