"""`uavcover fly`: upload and fly a planned mission over MAVLink, react, record.

This module is the driver: it picks the mode's class and runs it. Each mode lives in its
own module, in the manner of PX4's navigator modes, over one shared base
(`fly_base.Flight`: connections, clock, coverage, losses, landings, log):

- static (`fly_static.StaticFlight`): plan as `uavcover plan` does (with the flown
  planner), upload each vehicle's mission, verify it by downloading it back, arm, start,
  monitor; re-plan around losses;
- reactive (`fly_reactive.ReactiveFlight`): arm, take off, switch to offboard; then the
  planner decides each vehicle's next cell from the coverage actually flown, streamed as
  position targets.

Coverage is measured from telemetry (`coverage`). A vehicle is lost after
`loss_timeout_s` ground seconds without a heartbeat, or `stall_s` vehicle seconds without
moving while it should. Static mode then re-plans every uncovered cell among the
remaining vehicles and uploads their new missions (also when every mission is done and
cells are still uncovered); reactive mode simply plans without it from the next step.
The run ends when the area is covered, when no vehicle is left or at the time limit;
then every vehicle still flying is told to RTL and the ground waits for the landings.
Ctrl-C does the same without waiting for the landings.

Flight times are in the vehicles' clock (GLOBAL_POSITION_INT.time_boot_ms), which runs at
the simulator's speed-up, so they compare across speed-ups.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from uavcover.errors import MissionError
from uavcover.link.fly_base import (
    Flight,
    FlightResult,
    FlightVehicle,
    FlyOptions,
    StatusCallback,
)
from uavcover.link.fly_reactive import ReactiveFlight
from uavcover.link.fly_static import StaticFlight
from uavcover.mission.load import Mission

__all__ = [
    "MODES",
    "Flight",
    "FlightResult",
    "FlightVehicle",
    "FlyOptions",
    "ReactiveFlight",
    "StaticFlight",
    "StatusCallback",
    "fly",
    "make_flight",
]

#: The options `fly` uses when given none (FlyOptions is frozen, so one instance serves).
DEFAULT_OPTIONS = FlyOptions()
#: `FlyOptions.mode` -> the class that flies it.
MODES: dict[str, type[Flight]] = {"static": StaticFlight, "reactive": ReactiveFlight}


def make_flight(
    mission: Mission,
    urls: list[str],
    out_dir: str | Path,
    options: FlyOptions = DEFAULT_OPTIONS,
    meta: dict[str, str] | None = None,
    on_status: StatusCallback | None = None,
    on_tick: Callable[[float], None] | None = None,
) -> Flight:
    """The flight of `options.mode`, set up (planner chosen, log open) but not yet run."""
    mode = MODES.get(options.mode)
    if mode is None:
        raise MissionError(f"--mode: {options.mode!r} is not {' or '.join(MODES)}")
    return mode(mission, urls, Path(out_dir), options, meta, on_status, on_tick)


def fly(
    mission: Mission,
    urls: list[str],
    out_dir: str | Path,
    options: FlyOptions = DEFAULT_OPTIONS,
    meta: dict[str, str] | None = None,
    on_status: StatusCallback | None = None,
    on_tick: Callable[[float], None] | None = None,
) -> FlightResult:
    """Fly `mission` with the vehicles on `urls`; write out_dir/flight.mcap (see the module).

    on_status(rows, coverage, flight_s) twice a second (the display); on_tick(flight_s)
    every monitor tick (the CLI injects simulator faults at flight times with it).
    """
    return make_flight(mission, urls, out_dir, options, meta, on_status, on_tick).run()
