"""Which autopilot a vehicle plays: how it names itself, numbers its modes and its mission.

- `px4` (the default): HEARTBEAT autopilot MAV_AUTOPILOT_PX4, custom_mode
  `(sub << 24) | (main << 16)`, the mission runs from seq 0.
- `ardupilot` (ArduCopter): MAV_AUTOPILOT_ARDUPILOTMEGA, custom_mode a plain number
  (STABILIZE 0, AUTO 3, GUIDED 4, LOITER 5, RTL 6, LAND 9), and seq 0 of the mission is
  home: the item uploaded there is stored as the vehicle's home, a download returns home
  there, execution starts at seq 1 (ArduPilot's AP_Mission: "index 0 is always home").

The flight behaviour that goes with ArduCopter (GUIDED instead of offboard, NAV_TAKEOFF
only in GUIDED, AUTO waiting for MISSION_START on the ground, modes one may arm in) is in
`sim.commands`, `sim.modes` and `sim.vehicle`, keyed on `Personality.ardupilot`.
"""

from __future__ import annotations

from dataclasses import dataclass

from sim.mav import mavlink
from sim.modes import Mode, custom_mode, mode_from_px4

__all__ = ["ARDUCOPTER_MODES", "AUTOPILOTS", "Personality", "personality"]

M = mavlink

# ArduCopter mode numbers (ArduCopter/mode.h; MAVSDK ardupilot_custom_mode.hpp).
ARDUCOPTER_STABILIZE, ARDUCOPTER_AUTO, ARDUCOPTER_GUIDED = 0, 3, 4
ARDUCOPTER_LOITER, ARDUCOPTER_RTL, ARDUCOPTER_LAND = 5, 6, 9

#: What each simulated mode reports as ArduCopter. The simulator's hold is LOITER; PX4's
#: takeoff and offboard do not exist there (ArduCopter takes off and follows targets in
#: GUIDED), so they report GUIDED should they ever be entered.
ARDUCOPTER_MODES: dict[Mode, int] = {
    Mode.HOLD: ARDUCOPTER_LOITER,
    Mode.MISSION: ARDUCOPTER_AUTO,
    Mode.GUIDED: ARDUCOPTER_GUIDED,
    Mode.RTL: ARDUCOPTER_RTL,
    Mode.LAND: ARDUCOPTER_LAND,
    Mode.TAKEOFF: ARDUCOPTER_GUIDED,
    Mode.OFFBOARD: ARDUCOPTER_GUIDED,
}
# The ArduCopter numbers a ground may ask for, and the mode each one selects.
_ARDUCOPTER_SELECTABLE: dict[int, Mode] = {
    ARDUCOPTER_AUTO: Mode.MISSION,
    ARDUCOPTER_GUIDED: Mode.GUIDED,
    ARDUCOPTER_LOITER: Mode.HOLD,
    ARDUCOPTER_RTL: Mode.RTL,
    ARDUCOPTER_LAND: Mode.LAND,
}

AUTOPILOTS = ("px4", "ardupilot")


@dataclass(frozen=True)
class Personality:
    """One autopilot's conventions on the wire."""

    name: str
    """"px4" or "ardupilot"."""
    mav_autopilot: int
    """HEARTBEAT.autopilot (MAV_AUTOPILOT_*)."""
    flight_sw_version: int
    """AUTOPILOT_VERSION.flight_sw_version (major<<24 | minor<<16 | patch<<8 | type)."""

    @property
    def ardupilot(self) -> bool:
        """Whether this is ArduPilot's behaviour (home at seq 0, GUIDED, AUTO start)."""
        return self.mav_autopilot == M.MAV_AUTOPILOT_ARDUPILOTMEGA

    @property
    def home_at_seq0(self) -> bool:
        """Whether mission seq 0 is the vehicle's home rather than a mission item."""
        return self.ardupilot

    def custom_mode(self, mode: Mode) -> int:
        """HEARTBEAT.custom_mode of `mode`."""
        return ARDUCOPTER_MODES[mode] if self.ardupilot else custom_mode(mode)

    def mode_from_command(self, main: int, sub: int) -> Mode | None:
        """The mode MAV_CMD_DO_SET_MODE params 2 and 3 select (None: not flown here)."""
        if self.ardupilot:
            return _ARDUCOPTER_SELECTABLE.get(main)
        return mode_from_px4(main, sub)

    def mode_from_custom_mode(self, value: int) -> Mode | None:
        """The mode a SET_MODE message's custom_mode selects (None: not flown here)."""
        if self.ardupilot:
            return _ARDUCOPTER_SELECTABLE.get(value)
        return mode_from_px4((value >> 16) & 0xFF, (value >> 24) & 0xFF)


_PERSONALITIES = {
    "px4": Personality("px4", M.MAV_AUTOPILOT_PX4, (1 << 24) | (15 << 16) | 255),  # 1.15.0
    "ardupilot": Personality(
        "ardupilot", M.MAV_AUTOPILOT_ARDUPILOTMEGA, (4 << 24) | (5 << 16) | 255
    ),  # ArduCopter 4.5.0
}


def personality(name: str) -> Personality:
    """The personality called `name` (one of AUTOPILOTS); ValueError otherwise."""
    try:
        return _PERSONALITIES[name]
    except KeyError:
        raise ValueError(f"autopilot: {name!r} is not one of {', '.join(AUTOPILOTS)}") from None
