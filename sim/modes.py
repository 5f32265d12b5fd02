"""Flight modes, shaped like PX4's navigator: one class per mode, hooks run every tick.

A mode turns the vehicle's situation into a `Setpoint` for the position controller. The
modes are the simulator's own; how a HEARTBEAT numbers them depends on the autopilot the
vehicle plays (`sim.personality`). The PX4 numbering is here: custom modes are
`(sub_mode << 24) | (main_mode << 16)` with PX4's main/sub mode numbers (px4_custom_mode.h).
"""

from __future__ import annotations

import enum
import math
from typing import TYPE_CHECKING

from sim.mav import mavlink
from sim.physics import Setpoint

if TYPE_CHECKING:
    from sim.mission_server import MissionItem
    from sim.vehicle import Vehicle

__all__ = ["MODES", "Mode", "custom_mode", "mode_from_px4"]

PX4_MAIN_AUTO, PX4_MAIN_OFFBOARD = 4, 6
PX4_SUB_TAKEOFF, PX4_SUB_LOITER, PX4_SUB_MISSION, PX4_SUB_RTL, PX4_SUB_LAND = 2, 3, 4, 5, 6

CMD_WAYPOINT = mavlink.MAV_CMD_NAV_WAYPOINT
CMD_LOITER_UNLIM = mavlink.MAV_CMD_NAV_LOITER_UNLIM
CMD_LOITER_TIME = mavlink.MAV_CMD_NAV_LOITER_TIME
CMD_RTL = mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH
CMD_LAND = mavlink.MAV_CMD_NAV_LAND
CMD_TAKEOFF = mavlink.MAV_CMD_NAV_TAKEOFF
CMD_CHANGE_SPEED = mavlink.MAV_CMD_DO_CHANGE_SPEED


class Mode(enum.Enum):
    """The flight modes the simulator flies."""

    TAKEOFF = enum.auto()
    HOLD = enum.auto()
    MISSION = enum.auto()
    RTL = enum.auto()
    LAND = enum.auto()
    OFFBOARD = enum.auto()
    GUIDED = enum.auto()
    """ArduCopter's GUIDED: hold, take off on NAV_TAKEOFF, fly to position targets."""


# PX4 (main, sub) of each mode; GUIDED is ArduPilot's and has no PX4 number of its own.
_PX4_MODES: dict[Mode, tuple[int, int]] = {
    Mode.TAKEOFF: (PX4_MAIN_AUTO, PX4_SUB_TAKEOFF),
    Mode.HOLD: (PX4_MAIN_AUTO, PX4_SUB_LOITER),
    Mode.MISSION: (PX4_MAIN_AUTO, PX4_SUB_MISSION),
    Mode.RTL: (PX4_MAIN_AUTO, PX4_SUB_RTL),
    Mode.LAND: (PX4_MAIN_AUTO, PX4_SUB_LAND),
    Mode.OFFBOARD: (PX4_MAIN_OFFBOARD, 0),
    Mode.GUIDED: (PX4_MAIN_OFFBOARD, 0),
}


def custom_mode(mode: Mode) -> int:
    """The PX4 HEARTBEAT.custom_mode of `mode`."""
    main, sub = _PX4_MODES[mode]
    return (sub << 24) | (main << 16)


def mode_from_px4(main: int, sub: int) -> Mode | None:
    """The mode for a PX4 (main, sub) pair, or None if the simulator does not fly it."""
    if main == PX4_MAIN_OFFBOARD:
        return Mode.OFFBOARD
    for m, pair in _PX4_MODES.items():
        if pair == (main, sub):
            return m
    return None


class FlightMode:
    """A navigator mode: `on_activation` when entered, `on_active` every tick while in it."""

    def on_activation(self, v: Vehicle) -> None:
        """Entered this mode."""

    def on_active(self, v: Vehicle, dt_s: float) -> None:
        """One tick in this mode: update `v.setpoint`."""


def _hold_here(v: Vehicle) -> Setpoint:
    b = v.body
    return Setpoint(b.east_m, b.north_m, b.alt_m, 0.0, land=False)


class Hold(FlightMode):
    """Hold position (PX4 Hold/Loiter); DO_REPOSITION moves the held point."""

    def on_activation(self, v: Vehicle) -> None:
        target = v.reposition_target
        v.reposition_target = None
        if target is not None and not v.body.on_ground:
            e, n, alt = target
            v.setpoint = Setpoint(
                e, n, alt, v.cruise_m_s, leg_start=(v.body.east_m, v.body.north_m)
            )
        else:
            v.setpoint = _hold_here(v)


class Takeoff(FlightMode):
    """Climb straight up to the takeoff altitude, then hold (PX4 Takeoff)."""

    def on_activation(self, v: Vehicle) -> None:
        b = v.body
        v.setpoint = Setpoint(b.east_m, b.north_m, v.takeoff_alt_m, 0.0)

    def on_active(self, v: Vehicle, dt_s: float) -> None:
        b = v.body
        if v.armed and abs(b.alt_m - v.takeoff_alt_m) <= v.params["NAV_MC_ALT_RAD"]:
            v.reposition_target = (b.east_m, b.north_m, v.takeoff_alt_m)  # hold the takeoff alt
            v.set_mode(Mode.HOLD)


class Land(FlightMode):
    """Descend where we are; disarm on touchdown (PX4 Land)."""

    def on_activation(self, v: Vehicle) -> None:
        b = v.body
        v.setpoint = Setpoint(b.east_m, b.north_m, 0.0, 0.0, land=True)

    def on_active(self, v: Vehicle, dt_s: float) -> None:
        if v.armed and v.body.on_ground:
            v.disarm("landed")


class ReturnPhase(enum.Enum):
    """The sub-phases of a return to launch."""

    CLIMB = enum.auto()
    RETURN = enum.auto()
    DESCEND = enum.auto()
    DONE = enum.auto()


class _Return:
    """Climb to the return altitude, fly home, land: RTL and a mission's RTL item."""

    def __init__(self, v: Vehicle) -> None:
        self.alt_m = max(v.body.alt_m, v.params["RTL_RETURN_ALT"])
        self.phase = ReturnPhase.DONE if v.body.on_ground else ReturnPhase.CLIMB
        b = v.body
        v.setpoint = Setpoint(b.east_m, b.north_m, self.alt_m, 0.0)

    def tick(self, v: Vehicle) -> bool:
        """Advance the phases; True once landed at home."""
        b = v.body
        if self.phase == ReturnPhase.CLIMB and b.alt_m >= self.alt_m - v.params["NAV_MC_ALT_RAD"]:
            self.phase = ReturnPhase.RETURN
            v.setpoint = Setpoint(
                0.0, 0.0, self.alt_m, v.cruise_m_s, leg_start=(b.east_m, b.north_m)
            )
        elif self.phase == ReturnPhase.RETURN and math.hypot(b.east_m, b.north_m) <= 0.5:
            self.phase = ReturnPhase.DESCEND
            v.setpoint = Setpoint(0.0, 0.0, 0.0, 0.0, land=True)
        elif self.phase == ReturnPhase.DESCEND and b.on_ground:
            self.phase = ReturnPhase.DONE
        return self.phase == ReturnPhase.DONE


class Rtl(FlightMode):
    """Return to launch and land (PX4 RTL)."""

    def on_activation(self, v: Vehicle) -> None:
        self._return = _Return(v)

    def on_active(self, v: Vehicle, dt_s: float) -> None:
        if self._return.tick(v) and v.armed:
            v.disarm("landed at home")


class Offboard(FlightMode):
    """Follow SET_POSITION_TARGET_GLOBAL_INT; hold if the targets stop (COM_OF_LOSS_T)."""

    def on_active(self, v: Vehicle, dt_s: float) -> None:
        target = v.offboard_target
        if target is None or v.link_time_s - v.offboard_target_link_s > v.params["COM_OF_LOSS_T"]:
            v.statustext(4, "Offboard setpoints lost: holding")
            v.set_mode(Mode.HOLD)
            return
        e, n, alt, yaw_rad = target
        v.setpoint = Setpoint(e, n, alt, v.cruise_m_s, yaw_rad=yaw_rad)


class Guided(FlightMode):
    """ArduCopter GUIDED: hold where entered; NAV_TAKEOFF climbs straight up (`takeoff`);
    in the air, the latest position target received since then is flown to and held.
    Unlike PX4's offboard there is no setpoint-loss failsafe: it holds the last target."""

    def on_activation(self, v: Vehicle) -> None:
        self._targets_seen = v.offboard_targets
        v.setpoint = _hold_here(v)

    def takeoff(self, v: Vehicle, alt_rel_m: float) -> None:
        """Climb to `alt_rel_m` above home here; targets sent before now are ignored."""
        b = v.body
        self._targets_seen = v.offboard_targets
        v.setpoint = Setpoint(b.east_m, b.north_m, alt_rel_m, 0.0)

    def on_active(self, v: Vehicle, dt_s: float) -> None:
        target = v.offboard_target
        if target is None or v.offboard_targets <= self._targets_seen or v.body.on_ground:
            return  # ArduCopter ignores position targets while landed
        e, n, alt, yaw_rad = target
        v.setpoint = Setpoint(e, n, alt, v.cruise_m_s, yaw_rad=yaw_rad)


class MissionRun(FlightMode):
    """Fly the stored mission: current item -> reached -> (hold time) -> advance.

    The mission starts at `v.first_mission_seq` (1 where seq 0 is home). ArduCopter armed
    on the ground does not start flying AUTO until MAV_CMD_MISSION_START (`auto_armed`).
    """

    def on_activation(self, v: Vehicle) -> None:
        v.mission_started = True
        self._begin(v)

    def _begin(self, v: Vehicle) -> None:
        self._hold_until_s: float | None = None
        self._return: _Return | None = None
        self._lifting = False
        self._waiting = False
        v.mission_seq = max(v.mission_seq, v.first_mission_seq)
        if v.mission_complete or v.mission_seq >= len(v.mission_items):
            v.setpoint = _hold_here(v)
            return
        if v.awaits_mission_start:
            self._waiting = True
            v.setpoint = _hold_here(v)
            return
        item = v.mission_items[v.mission_seq]
        b = v.body
        if item.command == CMD_CHANGE_SPEED:
            return
        if item.command == CMD_RTL:
            self._return = _Return(v)
            return
        if (
            item.command in (CMD_WAYPOINT, CMD_LOITER_TIME, CMD_LOITER_UNLIM, CMD_LAND)
            and b.on_ground
        ):
            # PX4 inserts a takeoff when a mission starts on the ground
            self._lifting = True
            alt = max(item.alt_rel_m(v.home_alt_amsl_m), v.params["MIS_TAKEOFF_ALT"])
            v.setpoint = Setpoint(b.east_m, b.north_m, alt, 0.0)
            return
        v.setpoint = self._item_setpoint(v, item)

    def _item_setpoint(self, v: Vehicle, item: MissionItem) -> Setpoint:
        b = v.body
        if item.command == CMD_TAKEOFF:
            return Setpoint(b.east_m, b.north_m, item.alt_rel_m(v.home_alt_amsl_m), 0.0)
        e, n = v.local_of(item.lat_deg, item.lon_deg) if item.x or item.y else (b.east_m, b.north_m)
        alt = item.alt_rel_m(v.home_alt_amsl_m) if item.command != CMD_LAND else b.alt_m
        return Setpoint(e, n, alt, v.cruise_m_s, leg_start=(b.east_m, b.north_m))

    def on_active(self, v: Vehicle, dt_s: float) -> None:
        if not v.armed or v.mission_complete or v.mission_seq >= len(v.mission_items):
            return
        if v.mission_paused_at_item:
            return
        if self._waiting:
            if not v.awaits_mission_start:
                self._begin(v)
            return
        item = v.mission_items[v.mission_seq]
        b, p = v.body, v.params
        cmd = item.command
        if cmd == CMD_CHANGE_SPEED:
            if item.param2 > 0:
                v.cruise_override_m_s = float(item.param2)
            self._advance(v, item)
            return
        if self._return is not None:
            if self._return.tick(v):
                v.disarm("landed at home")
                self._advance(v, item)
            return
        if self._lifting:
            if abs(b.alt_m - v.setpoint.alt_m) <= p["NAV_MC_ALT_RAD"]:
                self._lifting = False
                v.setpoint = self._item_setpoint(v, item)
            return
        sp = v.setpoint
        if cmd == CMD_TAKEOFF:
            if abs(b.alt_m - sp.alt_m) <= p["NAV_MC_ALT_RAD"]:
                self._advance(v, item)
            return
        if cmd == CMD_LAND:
            if not sp.land and math.hypot(sp.east_m - b.east_m, sp.north_m - b.north_m) <= 0.5:
                v.setpoint = Setpoint(sp.east_m, sp.north_m, 0.0, 0.0, land=True)
            elif sp.land and b.on_ground:
                v.disarm("landed")
                self._advance(v, item)
            return
        if cmd in (CMD_WAYPOINT, CMD_LOITER_TIME, CMD_LOITER_UNLIM):
            if self._hold_until_s is None:
                radius = (
                    item.param2 if cmd == CMD_WAYPOINT and item.param2 > 0 else p["NAV_ACC_RAD"]
                )
                near = math.hypot(sp.east_m - b.east_m, sp.north_m - b.north_m) <= radius
                if near and abs(sp.alt_m - b.alt_m) <= p["NAV_MC_ALT_RAD"]:
                    if cmd == CMD_LOITER_UNLIM:
                        self._hold_until_s = math.inf
                        return
                    hold = item.param1 if math.isfinite(item.param1) else 0.0
                    self._hold_until_s = v.sim_time_s + max(hold, 0.0)
                    # once there, hold the point itself rather than the leg end
                    v.setpoint = Setpoint(sp.east_m, sp.north_m, sp.alt_m, 0.0)
            if self._hold_until_s is not None and v.sim_time_s >= self._hold_until_s:
                self._advance(v, item)
            return
        self._advance(v, item)  # items we do not execute are passed over

    def _advance(self, v: Vehicle, item: MissionItem) -> None:
        v.mission_reached(item.seq)
        if item.autocontinue == 0 and v.mission_seq < len(v.mission_items):
            v.mission_paused_at_item = True
            v.setpoint = _hold_here(v)
            return
        self._begin(v)


MODES: dict[Mode, type[FlightMode]] = {
    Mode.TAKEOFF: Takeoff,
    Mode.HOLD: Hold,
    Mode.MISSION: MissionRun,
    Mode.RTL: Rtl,
    Mode.LAND: Land,
    Mode.OFFBOARD: Offboard,
    Mode.GUIDED: Guided,
}
