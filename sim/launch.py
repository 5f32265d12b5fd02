"""What `uavcover sim` needs beyond the server: option parsing and running until Ctrl-C."""

from __future__ import annotations

import dataclasses
import math
import signal
import threading
import time
from collections.abc import Callable

from sim.battery import hover_s_for
from sim.config import FaultConfig, PortPlan, SimConfig, WindConfig
from sim.personality import AUTOPILOTS
from sim.server import Simulator
from sim.world import World

#: The default sensor range of `fly --sim --world`, in the mission's cells: beyond the
#: neighbour cells' 1.5-cell diagonal (2.12 cells), so a vehicle senses every cell it
#: could move to next before it moves, with half a cell to spare.
SENSE_CELLS = 2.5

__all__ = [
    "FlightFaults",
    "config_from_options",
    "flight_sim_config",
    "parse_home",
    "parse_kill",
    "run_until_interrupted",
]


def parse_home(text: str) -> tuple[float, float, float]:
    """'LAT,LON[,ALT]' -> (lat_deg, lon_deg, alt_amsl_m); ValueError names what is wrong."""
    parts = [p.strip() for p in text.split(",")]
    if len(parts) not in (2, 3):
        raise ValueError(
            f"--home: {text!r} is not LAT,LON or LAT,LON,ALT (e.g. 47.3977,8.5456,488)"
        )
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise ValueError(f"--home: {text!r} has a part that is not a number") from None
    if not all(math.isfinite(x) for x in values):
        raise ValueError(f"--home: {text!r} must be finite numbers")
    lat, lon = values[0], values[1]
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise ValueError(f"--home: latitude {lat} / longitude {lon} out of range")
    return lat, lon, values[2] if len(values) == 3 else 0.0


def parse_kill(texts: list[str], vehicles: int) -> dict[int, float]:
    """['SYSID@SECONDS', ...] -> {vehicle index: simulated time it dies}."""
    out: dict[int, float] = {}
    for text in texts:
        sysid, sep, at = text.partition("@")
        try:
            index, t_s = int(sysid) - 1, float(at)
        except ValueError:
            raise ValueError(f"--kill: {text!r} is not SYSID@SECONDS (e.g. 2@30)") from None
        if not sep or not 0 <= index < vehicles or not (math.isfinite(t_s) and t_s >= 0):
            raise ValueError(
                f"--kill: {text!r} needs a system id in 1..{vehicles} and a time >= 0 s (e.g. 2@30)"
            )
        out[index] = t_s
    return out


def config_from_options(
    vehicles: int = 1,
    home: str | None = None,
    spacing_m: float = 5.0,
    speedup: float = 1.0,
    wind_speed_m_s: float = 0.0,
    wind_from_deg: float = 270.0,
    turbulence: float = 0.0,
    seed: int = 0,
    signing_key: bytes | None = None,
    bind: str = "127.0.0.1",
    link_loss_s: float | None = None,
    packet_loss: float = 0.0,
    kill: list[str] | None = None,
    autopilot: str = "px4",
    tcp_port: int | None = None,
    world: str | None = None,
    obstacle_range_m: float | None = None,
) -> SimConfig:
    """A validated `SimConfig` from command-line values; ValueError with a one-line reason.

    signing_key: the 32-byte key, already read (from a key file or the environment: a key
    given on the command line would be visible to every user of the machine).
    """
    kwargs = {}
    if autopilot not in AUTOPILOTS:
        raise ValueError(f"--autopilot: {autopilot!r} is not one of {', '.join(AUTOPILOTS)}")
    if tcp_port is not None:
        last = tcp_port + 10 * (vehicles - 1)
        if not (tcp_port == 0 or (tcp_port >= 1 and last <= 65535)):
            raise ValueError(
                f"--tcp: {tcp_port} is not a port (vehicle i listens on PORT+10*i, up to 65535)"
            )
        kwargs["ports"] = dataclasses.replace(PortPlan(), tcp_base=tcp_port)
    if home is not None:
        lat, lon, alt = parse_home(home)
        kwargs.update(home_lat_deg=lat, home_lon_deg=lon, home_alt_amsl_m=alt)
    if not math.isfinite(spacing_m) or spacing_m < 0:
        raise ValueError(f"--spacing-m: {spacing_m} must be >= 0")
    if not math.isfinite(wind_from_deg):
        raise ValueError(f"--wind-from: {wind_from_deg} is not a direction in degrees")
    if link_loss_s is not None and not (math.isfinite(link_loss_s) and link_loss_s > 0):
        raise ValueError(f"--link-loss-s: {link_loss_s} must be a positive number of seconds")
    if obstacle_range_m is not None and world is None:
        raise ValueError("--obstacle-range: the distance sensor comes with a world; add --world")
    if obstacle_range_m is not None:
        if not (math.isfinite(obstacle_range_m) and 1.0 <= obstacle_range_m <= 600.0):
            raise ValueError(f"--obstacle-range: {obstacle_range_m} m is not in 1..600")
        kwargs["obstacle_range_m"] = obstacle_range_m
    if world is not None:
        kwargs["world"] = World.load(world)  # WorldError is a ValueError: one line
    return SimConfig(
        vehicles=vehicles,
        spacing_m=spacing_m,
        speedup=speedup,
        seed=seed,
        bind_host=bind,
        wind=WindConfig(speed_m_s=wind_speed_m_s, from_deg=wind_from_deg, turbulence=turbulence),
        faults=FaultConfig(
            link_loss_timeout_s=link_loss_s,
            packet_loss=packet_loss,
            kill_at_s=parse_kill(kill or [], vehicles),
        ),
        signing_key=signing_key,
        autopilot=autopilot,
        **kwargs,
    )


def run_until_interrupted(
    config: SimConfig, echo: Callable[[str], None] = print, duration_s: float | None = None
) -> None:
    """Start the vehicles, print one line each, run until Ctrl-C (or `duration_s` wall s).

    OSError (a port already in use) propagates before anything runs. SIGTERM stops it
    like Ctrl-C does, so that service managers and scripts end it cleanly.
    """
    stop = threading.Event()
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, lambda signum, frame: stop.set())
    with Simulator(config) as sim:
        for endpoint in sim.endpoints:
            echo(endpoint.describe())
        if config.world is not None:
            echo(
                f"{config.world.describe()}; each vehicle senses {config.obstacle_range_m:g} m"
                " around it (OBSTACLE_DISTANCE)"
            )
        echo(f"running as {config.autopilot} at {config.speedup:g}x real time; Ctrl-C stops")
        t_end = None if duration_s is None else time.monotonic() + duration_s
        told: set[int] = set()
        try:
            while not stop.is_set() and (t_end is None or time.monotonic() < t_end):
                stop.wait(0.2)
                for v in sim.vehicles:
                    if not v.alive and v.system_id not in told:
                        told.add(v.system_id)
                        echo(
                            f"vehicle sysid {v.system_id} lost at {v.sim_time_s:.1f} s: "
                            f"{v.lost_reason}"
                        )
        except KeyboardInterrupt:
            pass


def flight_sim_config(
    vehicles: int,
    home_lat_deg: float,
    home_lon_deg: float,
    speedup: float,
    wind_speed_m_s: float = 0.0,
    wind_from_deg: float = 270.0,
    turbulence: float = 0.0,
    signing_key: bytes | None = None,
    autopilot: str = "px4",
    world: str | None = None,
    obstacle_range_m: float | None = None,
    cell_m: float | None = None,
    endurance_s: tuple[float | None, ...] = (),
    cruise_m_s: float | None = None,
) -> SimConfig:
    """The simulator `uavcover fly --sim` flies on: one vehicle per team member at the
    mission's home, its wind, ephemeral ports (so runs side by side never collide).

    endurance_s: per vehicle, the flight time at `cruise_m_s` (m/s) on a full pack that
    its mission gives (`team[].endurance_s`, s); the simulated pack is sized to last that
    long at that speed in still air (None: the simulator's default pack).

    world: a world file (`sim.world`; WorldError, a ValueError, if unusable) the vehicles
    hit and sense; obstacle_range_m: their sensor's range, default `SENSE_CELLS` of the
    mission's cells (`cell_m`), at least the neighbour cells' 1.5 cells diagonal.
    """
    extra: dict = {}
    if obstacle_range_m is not None and world is None:
        raise ValueError("--obstacle-range: the distance sensor comes with a world; add --world")
    if world is not None:
        extra["world"] = World.load(world)
        if obstacle_range_m is None:
            obstacle_range_m = max(50.0, SENSE_CELLS * cell_m) if cell_m else 50.0
        if not (math.isfinite(obstacle_range_m) and 1.0 <= obstacle_range_m <= 600.0):
            raise ValueError(f"--obstacle-range: {obstacle_range_m} m is not in 1..600")
        extra["obstacle_range_m"] = obstacle_range_m
    if any(e is not None for e in endurance_s):
        if cruise_m_s is None:
            raise ValueError("endurance_s: the simulated packs need the cruise speed")
        extra["battery_hover_s"] = tuple(
            None if e is None else hover_s_for(e, cruise_m_s) for e in endurance_s
        )
    return SimConfig(
        **extra,
        vehicles=vehicles,
        home_lat_deg=home_lat_deg,
        home_lon_deg=home_lon_deg,
        speedup=speedup,
        wind=WindConfig(wind_speed_m_s, wind_from_deg, turbulence),
        signing_key=signing_key,
        ports=PortPlan.ephemeral(),
        autopilot=autopilot,
    )


class FlightFaults:
    """Kills simulated vehicles at flight times: call it with the flight's seconds.

    Flight time is the ground's clock of the run (from after planning, in the vehicles'
    clock), not the simulator's, which starts before planning; so `fly --kill` hits the
    same moment of the mission whatever the planning took.
    """

    def __init__(self, simulator: Simulator, kill_at_flight_s: dict[int, float]) -> None:
        self._simulator = simulator
        self._pending = dict(kill_at_flight_s)

    def __call__(self, flight_s: float) -> None:
        for index, at_s in list(self._pending.items()):
            if flight_s >= at_s:
                del self._pending[index]
                self._simulator.kill(index)
