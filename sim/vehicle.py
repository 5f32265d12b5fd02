"""One simulated multicopter (PX4 or ArduCopter): state, message dispatch, failsafes, tick.

Transport-free: `receive(datagram)` takes bytes, `outbox` collects bytes to send;
`sim.server` moves them over UDP. Two clocks: simulated time (flight, telemetry) and link
time (protocol timers, heartbeat, link-loss), which are the same in lockstep mode and
wall-clock seconds otherwise.

Over 400 lines on purpose: the dispatch of every message a vehicle answers reads the
one vehicle state; the modes, physics, mission and telemetry already live apart.
"""

from __future__ import annotations

import math
import random

import numpy as np

from sim.battery import Battery
from sim.commands import handle_command, handle_set_mode
from sim.config import SimConfig
from sim.failsafes import check_failsafes
from sim.fence import Geofence
from sim.mav import RELATIVE_FRAMES, Codec, mavlink
from sim.mission_server import FENCE, MISSION, MissionItem, MissionServer
from sim.modes import CMD_TAKEOFF, MODES, FlightMode, Guided, Mode
from sim.params import ParamTable, from_wire, to_wire
from sim.personality import personality
from sim.physics import Body, Limits, Setpoint, step_body
from sim.telemetry import BUILDERS, StreamScheduler, default_intervals_s
from sim.wind import Wind
from sim.world import SECTORS
from uavcover.geo import LocalFrame

__all__ = ["Vehicle"]

M = mavlink
_OUR_COMPONENTS = (0, M.MAV_COMP_ID_AUTOPILOT1)
_MISSION_COMPONENTS = (0, M.MAV_COMP_ID_AUTOPILOT1, M.MAV_COMP_ID_MISSIONPLANNER)
_MISSION_MESSAGES = frozenset(
    {
        "MISSION_COUNT",
        "MISSION_ITEM_INT",
        "MISSION_ITEM",
        "MISSION_REQUEST_LIST",
        "MISSION_REQUEST_INT",
        "MISSION_REQUEST",
        "MISSION_ACK",
        "MISSION_CLEAR_ALL",
    }
)
_POSITION_IGNORED = 0b111  # SET_POSITION_TARGET type_mask bits: ignore lat, lon, alt
_YAW_IGNORED = 1 << 10
# ArduPilot's is_nav_cmd: ids up to MAV_CMD_NAV_LAST (95), and NAV_SET_YAW_SPEED.
_AP_NAV_LAST, _AP_NAV_SET_YAW_SPEED = 95, 213
# The modes ArduCopter lets one arm in (allows_arming) among those simulated.
_AP_ARMABLE = (Mode.HOLD, Mode.GUIDED)
_OBSTACLE_MIN_CM = 10  # the distance sensor's minimum range


class Vehicle:
    """A simulated vehicle with system id `index + 1`."""

    def __init__(self, index: int, config: SimConfig) -> None:
        self.index = index
        self.system_id = index + 1
        self.config = config
        origin = LocalFrame(config.home_lat_deg, config.home_lon_deg)
        lat, lon = origin.to_geo(index * config.spacing_m, 0.0)
        self.home_lat_deg, self.home_lon_deg = float(lat), float(lon)
        self.home_alt_amsl_m = config.home_alt_amsl_m
        self.frame = LocalFrame(self.home_lat_deg, self.home_lon_deg)

        self.personality = personality(config.autopilot)
        self.codec = Codec(self.system_id, signing_key=config.signing_key)
        self.encoder = self.codec.encoder
        self.outbox: list[bytes] = []
        self.params = ParamTable()
        hover = config.battery_hover_s[index] if index < len(config.battery_hover_s) else None
        if hover is not None:
            self.params.set("SIM_BAT_FLT_S", hover)
        if config.faults.link_loss_timeout_s is not None:
            self.params.set("NAV_DLL_ACT", 2)
            self.params.set("COM_DL_LOSS_T", config.faults.link_loss_timeout_s)
        self.streams = StreamScheduler(default_intervals_s(config.telemetry_hz))
        self.mission = MissionServer(
            self.encoder,
            self.send,
            self._plan_replaced,
            home_item=self._home_item if self.personality.home_at_seq0 else None,
        )
        self.wind = Wind(config.wind, np.random.default_rng([config.seed, index]))
        self._loss_rng = random.Random(config.seed * 1_000_003 + index)
        self._kill_at_s = config.faults.kill_at_s.get(index)
        # the world in this vehicle's frame: what it can hit and what its sensor sees
        self.world = None if config.world is None else config.world.local(self.frame)
        self._obstacle_due_s = 0.0
        self.lost_reason: str | None = None  # why it died: "killed", "collision with ...", ...

        self.body = Body()
        self.limits = Limits()
        self.setpoint: Setpoint | None = None
        self.sim_time_s = 0.0
        self.link_time_s = 0.0
        self.alive = True
        self.internal_errors = 0  # exceptions caught in the tick (should stay 0)
        self.armed = False
        self.takeoff_alt_m = self.params["MIS_TAKEOFF_ALT"]
        self.cruise_override_m_s: float | None = None
        self.reposition_target: tuple[float, float, float] | None = None
        self.offboard_target: tuple[float, float, float, float | None] | None = None
        self.offboard_target_link_s = -math.inf
        self.offboard_targets = 0  # position targets received so far
        self.auto_armed = False  # ArduCopter: MISSION_START (or a takeoff) lets AUTO fly
        self.battery = Battery()
        self.last_gcs_heartbeat_link_s: float | None = None
        self.fence = Geofence()
        self.failsafe_latched: set[str] = set()
        self._latlon_cache: tuple[float, float, float] = (-1.0, 0.0, 0.0)

        self.mission_items: list[MissionItem] = []
        self.mission_seq = 0
        self.mission_started = False
        self.mission_complete = False
        self.mission_paused_at_item = False
        self.reached: list[int] = []

        self.mode = Mode.HOLD
        self._mode_impl: FlightMode = MODES[Mode.HOLD]()
        self._mode_impl.on_activation(self)

    # -- geometry ----------------------------------------------------------------------

    def local_of(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        """(east_m, north_m) of a point relative to this vehicle's home."""
        e, n = self.frame.to_local(lat_deg, lon_deg)
        return float(e), float(n)

    def lat_lon_deg(self) -> tuple[float, float]:
        """The vehicle's current (lat_deg, lon_deg)."""
        t, lat, lon = self._latlon_cache
        if t != self.sim_time_s:
            la, lo = self.frame.to_geo(self.body.east_m, self.body.north_m)
            lat, lon = float(la), float(lo)
            self._latlon_cache = (self.sim_time_s, lat, lon)
        return lat, lon

    # -- what the telemetry reports ----------------------------------------------------

    @property
    def cruise_m_s(self) -> float:
        """The speed legs are flown at: DO_CHANGE_SPEED's, else MPC_XY_CRUISE."""
        return self.cruise_override_m_s or self.params["MPC_XY_CRUISE"]

    @property
    def base_mode(self) -> int:
        """HEARTBEAT.base_mode: custom mode, auto/guided/stabilized, armed flag."""
        flags = (
            M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            | M.MAV_MODE_FLAG_AUTO_ENABLED
            | M.MAV_MODE_FLAG_GUIDED_ENABLED
            | M.MAV_MODE_FLAG_STABILIZE_ENABLED
        )
        return flags | (M.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)

    @property
    def custom_mode(self) -> int:
        """HEARTBEAT.custom_mode in the autopilot's encoding."""
        return self.personality.custom_mode(self.mode)

    @property
    def first_mission_seq(self) -> int:
        """The first item a mission flies: 1 where seq 0 is home (ArduPilot), else 0."""
        return 1 if self.personality.home_at_seq0 else 0

    @property
    def has_mission(self) -> bool:
        """Whether there is an item to fly (home alone is no mission)."""
        return len(self.mission_items) > self.first_mission_seq

    @property
    def awaits_mission_start(self) -> bool:
        """ArduCopter armed on the ground in AUTO waits for MAV_CMD_MISSION_START."""
        return (
            self.personality.ardupilot
            and self.armed
            and self.body.on_ground
            and not self.auto_armed
        )

    @property
    def landed_state(self) -> int:
        """MAV_LANDED_STATE for EXTENDED_SYS_STATE."""
        b = self.body
        if b.on_ground:
            return M.MAV_LANDED_STATE_ON_GROUND
        if self.setpoint is not None and self.setpoint.land:
            return M.MAV_LANDED_STATE_LANDING
        if b.climb_m_s > 0.3 and b.alt_m < 2.0:
            return M.MAV_LANDED_STATE_TAKEOFF
        return M.MAV_LANDED_STATE_IN_AIR

    @property
    def mission_state(self) -> int:
        """MISSION_STATE for MISSION_CURRENT."""
        if not self.has_mission:
            return M.MISSION_STATE_NO_MISSION
        if self.mission_complete:
            return M.MISSION_STATE_COMPLETE
        if self.mode == Mode.MISSION:
            return M.MISSION_STATE_ACTIVE
        return M.MISSION_STATE_PAUSED if self.mission_started else M.MISSION_STATE_NOT_STARTED

    @property
    def mission_mode_flag(self) -> int:
        """MISSION_CURRENT.mission_mode: 1 in mission mode, 2 suspended."""
        return 1 if self.mode == Mode.MISSION else 2

    def prearm_failure(self) -> str | None:
        """Why arming would be refused now, or None."""
        if self.battery.frac <= self.params["BAT_LOW_THR"]:
            return "battery low"
        if not self.fence.empty and not self.fence.contains(self.body.east_m, self.body.north_m):
            return "vehicle outside geofence"
        return None

    # -- sending -----------------------------------------------------------------------

    def send(self, msg: mavlink.MAVLink_message) -> None:
        """Queue a message for every peer (injected packet loss applies)."""
        loss = self.config.faults.packet_loss
        buf = self.codec.pack(msg)
        if loss > 0.0 and self._loss_rng.random() < loss:
            self.codec.counters.dropped_by_fault += 1
            return
        self.outbox.append(buf)

    def statustext(self, severity: int, text: str) -> None:
        """STATUSTEXT (MAV_SEVERITY, at most 50 characters)."""
        self.send(self.encoder.statustext_encode(severity, text[:50].encode()))

    def can_send_message(self, msg_id: int) -> bool:
        """Whether REQUEST_MESSAGE for `msg_id` can be honoured."""
        return msg_id in BUILDERS

    def send_message_now(self, msg_id: int) -> None:
        """Send one message of a streamable kind now."""
        if msg_id in BUILDERS:
            self.send(BUILDERS[msg_id](self))

    # -- state changes -----------------------------------------------------------------

    def set_mode(self, mode: Mode, force_reactivate: bool = False) -> bool:
        """Switch flight mode; False (with a STATUSTEXT) where the autopilot would refuse."""
        if mode == Mode.MISSION and not self.has_mission:
            self.statustext(M.MAV_SEVERITY_CRITICAL, "Mission rejected: no mission")
            return False
        if (
            mode == Mode.MISSION
            and self.personality.ardupilot
            and self.armed
            and self.body.on_ground
            and not self._starts_with_takeoff()
        ):
            self.statustext(M.MAV_SEVERITY_CRITICAL, "Auto: Missing Takeoff Cmd")
            return False
        if mode == Mode.OFFBOARD and (
            self.offboard_target is None
            or self.link_time_s - self.offboard_target_link_s > self.params["COM_OF_LOSS_T"]
        ):
            self.statustext(M.MAV_SEVERITY_CRITICAL, "Offboard rejected: no setpoints")
            return False
        if mode == self.mode and not force_reactivate:
            return True
        self.mode = mode
        self._mode_impl = MODES[mode]()
        self._mode_impl.on_activation(self)
        return True

    def _starts_with_takeoff(self) -> bool:
        """ArduCopter's check before AUTO on the ground: the next nav command is a takeoff."""
        for item in self.mission_items[max(self.mission_seq, self.first_mission_seq) :]:
            if item.command <= _AP_NAV_LAST or item.command == _AP_NAV_SET_YAW_SPEED:
                return item.command == CMD_TAKEOFF
        return False

    def arm(self, force: bool = False) -> bool:
        """Arm, unless a pre-arm check fails (reason sent as STATUSTEXT)."""
        if self.armed:
            return True
        reason = self.prearm_failure()
        if reason is not None and not force:
            self.statustext(M.MAV_SEVERITY_CRITICAL, f"Preflight Fail: {reason}")
            return False
        if self.personality.ardupilot and self.mode not in _AP_ARMABLE and not force:
            self.statustext(M.MAV_SEVERITY_CRITICAL, "Arm: Mode not armable")
            return False
        if self.mode in (Mode.LAND, Mode.RTL) and self.body.on_ground:
            self.set_mode(Mode.HOLD)  # a landed vehicle re-armed starts from hold
        self.armed = True
        self.statustext(M.MAV_SEVERITY_INFO, "Armed by external command")
        return True

    def disarm(self, reason: str, force: bool = False) -> bool:
        """Disarm; refused in the air unless forced."""
        if not self.armed:
            return True
        if reason == "commanded" and not self.body.on_ground and not force:
            self.statustext(M.MAV_SEVERITY_CRITICAL, "Disarming denied: not landed")
            return False
        self.armed = False
        self.auto_armed = False
        self.statustext(M.MAV_SEVERITY_INFO, f"Disarmed ({reason})")
        return True

    def guided_takeoff(self, alt_rel_m: float) -> bool:
        """ArduCopter's NAV_TAKEOFF: only in GUIDED, armed, on the ground (STATUSTEXT if not)."""
        if self.mode != Mode.GUIDED or not self.armed or not self.body.on_ground:
            why = "not in GUIDED" if self.mode != Mode.GUIDED else "not armed or flying"
            self.statustext(M.MAV_SEVERITY_CRITICAL, f"Takeoff refused: {why}")
            return False
        assert isinstance(self._mode_impl, Guided)
        self.auto_armed = True
        self._mode_impl.takeoff(self, alt_rel_m)
        return True

    def refresh_setpoint_speed(self) -> None:
        """Apply a new cruise speed to the leg being flown."""
        sp = self.setpoint
        if sp is not None and sp.speed_m_s > 0:
            sp.speed_m_s = self.cruise_m_s

    def set_mission_current(self, seq: int) -> bool:
        """Make `seq` the current item; broadcasts MISSION_CURRENT.

        Where seq 0 is home, 0 means the first item (ArduPilot restarts the mission).
        """
        if seq == 0 and self.personality.home_at_seq0 and self.has_mission:
            seq = 1
        if not self.first_mission_seq <= seq < len(self.mission_items):
            self.statustext(M.MAV_SEVERITY_WARNING, f"Mission item {seq} out of range")
            return False
        self.mission_seq = seq
        self.mission_complete = False
        self.mission_paused_at_item = False
        if self.mode == Mode.MISSION:
            self.set_mode(Mode.MISSION, force_reactivate=True)
        self.send_message_now(M.MAVLINK_MSG_ID_MISSION_CURRENT)
        return True

    def mission_reached(self, seq: int) -> None:
        """An item is done: MISSION_ITEM_REACHED, then the next item (or COMPLETE)."""
        self.reached.append(seq)
        self.send(self.encoder.mission_item_reached_encode(seq))
        if seq + 1 < len(self.mission_items):
            self.mission_seq = seq + 1
        else:
            self.mission_complete = True
        self.send_message_now(M.MAVLINK_MSG_ID_MISSION_CURRENT)

    def _plan_replaced(self, mission_type: int) -> None:
        plan = self.mission.plans[mission_type]
        if mission_type == FENCE:
            self.fence = Geofence.from_items(plan.items, self.local_of)
            self.failsafe_latched.discard("fence")
            return
        if mission_type != MISSION:
            return
        self.mission_items = plan.items
        self.mission_seq = 0
        self.mission_started = False
        self.mission_complete = False
        self.mission_paused_at_item = False
        if self.mode == Mode.MISSION:
            if self.has_mission:
                self.set_mode(Mode.MISSION, force_reactivate=True)
            else:
                self.set_mode(Mode.HOLD)
        self.send_message_now(M.MAVLINK_MSG_ID_MISSION_CURRENT)

    # -- receiving ---------------------------------------------------------------------

    def receive(self, datagram: bytes) -> None:
        """Handle one UDP datagram; nothing in it can stop the vehicle."""
        if not self.alive:
            return
        loss = self.config.faults.packet_loss
        if loss > 0.0 and self._loss_rng.random() < loss:
            self.codec.counters.dropped_by_fault += 1
            return
        for msg in self.codec.parse(datagram):
            try:
                self._dispatch(msg)
            except Exception:  # a message whose contents we cannot use must not stop us
                self.codec.counters.handler_errors += 1

    def _for_us(self, msg: mavlink.MAVLink_message, components: tuple[int, ...]) -> bool:
        return msg.target_system in (0, self.system_id) and msg.target_component in components

    def _dispatch(self, msg: mavlink.MAVLink_message) -> None:
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            if msg.type == M.MAV_TYPE_GCS:
                self.last_gcs_heartbeat_link_s = self.link_time_s
                self.failsafe_latched.discard("link")
        elif kind in ("COMMAND_LONG", "COMMAND_INT"):
            if self._for_us(msg, _OUR_COMPONENTS):
                handle_command(self, msg)
        elif kind in _MISSION_MESSAGES:
            if msg.target_system == self.system_id and msg.target_component in _MISSION_COMPONENTS:
                self.mission.handle(msg, self.link_time_s)
        elif kind == "MISSION_SET_CURRENT":
            if msg.target_system == self.system_id:
                self.set_mission_current(msg.seq)
        elif kind == "SET_MODE":
            if msg.target_system == self.system_id:
                handle_set_mode(self, msg)
        elif kind == "SET_POSITION_TARGET_GLOBAL_INT":
            if self._for_us(msg, _OUR_COMPONENTS):
                self._offboard_setpoint(msg)
        elif kind == "PARAM_REQUEST_LIST":
            if self._for_us(msg, _OUR_COMPONENTS):
                for i in range(len(self.params)):
                    self._send_param(self.params.name_at(i))
        elif kind == "PARAM_REQUEST_READ":
            if self._for_us(msg, _OUR_COMPONENTS):
                name = (
                    self.params.name_at(msg.param_index)
                    if msg.param_index >= 0
                    else _param_name(msg.param_id)
                )
                if name is not None and self.params.index_of(name) >= 0:
                    self._send_param(name)
        elif kind == "PARAM_SET" and self._for_us(msg, _OUR_COMPONENTS):
            name = _param_name(msg.param_id)
            if self.params.set(name, from_wire(msg.param_value, msg.param_type)):
                self._send_param(name)

    def _send_param(self, name: str | None) -> None:
        if name is None:
            return
        self.send(
            self.encoder.param_value_encode(
                name.encode(),
                to_wire(self.params[name], self.params.kind(name)),
                self.params.kind(name),
                len(self.params),
                self.params.index_of(name),
            )
        )

    def _offboard_setpoint(self, msg: mavlink.MAVLink_message) -> None:
        if msg.type_mask & _POSITION_IGNORED:
            return  # velocity/acceleration-only setpoints are not simulated
        e, n = self.local_of(msg.lat_int * 1e-7, msg.lon_int * 1e-7)
        alt = (
            msg.alt if msg.coordinate_frame in RELATIVE_FRAMES else msg.alt - self.home_alt_amsl_m
        )
        yaw = None if msg.type_mask & _YAW_IGNORED or not math.isfinite(msg.yaw) else float(msg.yaw)
        if not all(math.isfinite(x) for x in (e, n, alt)):
            return
        self.offboard_target = (e, n, alt, yaw)
        self.offboard_target_link_s = self.link_time_s
        self.offboard_targets += 1

    def _home_item(self) -> MissionItem:
        """Home as ArduPilot returns it at mission seq 0: a waypoint, AMSL (MAV_FRAME_GLOBAL)."""
        return MissionItem(
            0,
            M.MAV_FRAME_GLOBAL,
            M.MAV_CMD_NAV_WAYPOINT,
            0,
            1,
            0.0,
            0.0,
            0.0,
            0.0,
            round(self.home_lat_deg * 1e7),
            round(self.home_lon_deg * 1e7),
            float(self.home_alt_amsl_m),
            MISSION,
        )

    # -- the tick ----------------------------------------------------------------------

    def step(self, dt_s: float, sim_time_s: float, link_time_s: float) -> None:
        """Advance by `dt_s` simulated seconds to `sim_time_s`; emit due telemetry."""
        if not self.alive:
            return
        self.sim_time_s = sim_time_s
        self.link_time_s = link_time_s
        if self._kill_at_s is not None and sim_time_s >= self._kill_at_s:
            self.kill()
            return
        try:
            self._fly(dt_s)
            self.mission.tick(link_time_s)
        except Exception:  # a bug must not take the heartbeat down with it
            self.internal_errors += 1
        if not self.alive:  # crashed in this tick: nothing more leaves it
            return
        due = self.streams.due(sim_time_s, link_time_s)
        for msg_id in due:
            try:
                self.send(BUILDERS[msg_id](self))
            except Exception:
                self.internal_errors += 1
        # The distance sensor goes out right after a GLOBAL_POSITION_INT of the same tick
        # (position and heading), so that a ground placing the body-frame sectors at the
        # last position and heading it heard uses this tick's. (ATTITUDE would do as well,
        # but a ground may turn that stream off.)
        if (
            self.world is not None
            and M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT in due
            and sim_time_s + 1e-9 >= self._obstacle_due_s
        ):
            self._obstacle_due_s = sim_time_s + 1.0 / self.config.obstacle_hz - 1e-6
            try:
                self.send(self.obstacle_distance())
            except Exception:
                self.internal_errors += 1

    def _fly(self, dt_s: float) -> None:
        check_failsafes(self)
        if not self.alive:  # a breach whose action is flight termination
            return
        self._mode_impl.on_active(self, dt_s)
        self._update_limits()
        wind_e, wind_n = self.wind.step(dt_s, airborne=not self.body.on_ground)
        step_body(
            self.body, self.setpoint if self.armed else None, self.limits, wind_e, wind_n, dt_s
        )
        self.battery.drain(
            dt_s,
            self.armed,
            self.body.on_ground,
            self.body.airspeed_m_s,
            self.params["SIM_BAT_FLT_S"],
        )
        b = self.body
        if (
            self.world is not None
            and not b.on_ground
            and self.world.blocks(b.east_m, b.north_m, b.alt_m)
        ):
            # A multicopter that flies into a building does not fly on: it falls and its
            # link goes silent, as a lost vehicle's does (the ground sees only silence).
            self.kill(f"collision with an obstacle at {b.alt_m:.0f} m")

    def kill(self, reason: str = "killed") -> None:
        """Agent loss: the vehicle stops flying, heartbeating and answering."""
        self.alive = False
        self.armed = False
        self.lost_reason = reason
        self.outbox.clear()

    def obstacle_distance(self) -> mavlink.MAVLink_message:
        """OBSTACLE_DISTANCE: 72 sectors of 5 degrees in MAV_FRAME_BODY_FRD (sector 0 is the
        vehicle's front, clockwise), cm; max_distance + 1 where nothing is within range.
        Only footprints at least as tall as the vehicle's altitude are in its scan plane."""
        b, max_cm = self.body, round(self.config.obstacle_range_m * 100)
        assert self.world is not None
        r = self.world.ranges(b.east_m, b.north_m, b.alt_m, b.yaw_rad, self.config.obstacle_range_m)
        dist = [min(round(x * 100), max_cm) if math.isfinite(x) else max_cm + 1 for x in r]
        assert len(dist) == SECTORS
        return self.encoder.obstacle_distance_encode(
            int(self.sim_time_s * 1e6),
            M.MAV_DISTANCE_SENSOR_LASER,
            dist,
            360 // SECTORS,
            _OBSTACLE_MIN_CM,
            max_cm,
            360.0 / SECTORS,
            0.0,
            M.MAV_FRAME_BODY_FRD,
        )

    def _update_limits(self) -> None:
        p, lim = self.params, self.limits
        lim.cruise_m_s = self.cruise_m_s
        lim.max_air_m_s = p["MPC_XY_VEL_MAX"]
        lim.air_reserve = p["SIM_AIR_RESERVE"]
        lim.acc_hor_m_s2 = p["MPC_ACC_HOR"]
        lim.climb_m_s = p["MPC_Z_VEL_MAX_UP"]
        lim.descend_m_s = p["MPC_Z_VEL_MAX_DN"]
        lim.land_m_s = p["MPC_LAND_SPEED"]
        lim.yaw_rate_rad_s = math.radians(p["MPC_YAWRAUTO_MAX"])


def _param_name(raw: bytes | str) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return raw.rstrip("\x00")
