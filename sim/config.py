"""Settings of a simulator run, validated once here and passed inward frozen."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from sim.world import World

__all__ = ["FaultConfig", "PortPlan", "SimConfig", "WindConfig"]


@dataclass(frozen=True)
class WindConfig:
    """A steady wind plus seeded turbulence, the same for every vehicle's air mass."""

    speed_m_s: float = 0.0
    """Mean horizontal wind speed."""
    from_deg: float = 270.0
    """Direction the wind blows from, degrees clockwise from north (meteorological)."""
    turbulence: float = 0.0
    """Turbulence intensity: gust standard deviation as a fraction of the mean speed."""
    gust_time_constant_s: float = 2.0
    """Correlation time of the first-order Gauss-Markov gusts."""


@dataclass(frozen=True)
class FaultConfig:
    """Faults injected on demand (tests and demos)."""

    kill_at_s: dict[int, float] = field(default_factory=dict)
    """Vehicle index -> simulated time at which it dies (stops heartbeating and answering)."""
    link_loss_timeout_s: float | None = None
    """If set: no GCS heartbeat for this long (link time) while flying -> RTL (NAV_DLL_ACT)."""
    packet_loss: float = 0.0
    """Probability that any datagram, in either direction, is dropped."""


@dataclass(frozen=True)
class PortPlan:
    """Where vehicle i listens and sends; PX4 SITL's convention by default.

    A bind base of 0 binds ephemeral ports (tests); a remote of None sends only to peers
    that have talked to the vehicle ("it answers whoever talks to it").
    """

    offboard_bind_base: int = 14580
    """Vehicle i binds base+i for the API/offboard link."""
    offboard_remote_base: int | None = 14540
    """... and sends to 127.0.0.1:base+i there (MAVSDK `udpin://0.0.0.0:14540`)."""
    gcs_bind_base: int | None = 18570
    """Vehicle i binds base+i for the ground-station link; None: no second link."""
    gcs_remote_port: int | None = 14550
    """... and sends to 127.0.0.1:port there (QGroundControl's default)."""
    tcp_base: int | None = None
    """If set: vehicle i also listens for TCP connections on base+10*i (ArduPilot SITL's
    tcp:5760, 5770, ...) and speaks MAVLink on each as a byte stream; 0: ephemeral ports."""

    @classmethod
    def ephemeral(cls) -> PortPlan:
        """One link per vehicle on an ephemeral port, answering only who talks to it."""
        return cls(
            offboard_bind_base=0,
            offboard_remote_base=None,
            gcs_bind_base=None,
            gcs_remote_port=None,
        )


@dataclass(frozen=True)
class SimConfig:
    """A simulator run: N vehicles around a home point."""

    vehicles: int = 1
    home_lat_deg: float = 47.397742
    home_lon_deg: float = 8.545594
    home_alt_amsl_m: float = 488.0
    spacing_m: float = 5.0
    """Vehicle i starts i*spacing_m east of home."""
    speedup: float = 1.0
    """Simulated seconds per wall second in real-time mode."""
    lockstep: bool = False
    """If true, time advances only through `Simulator.advance` (deterministic tests)."""
    physics_dt_s: float = 0.05
    wind: WindConfig = WindConfig()
    faults: FaultConfig = FaultConfig()
    seed: int = 0
    signing_key: bytes | None = None
    bind_host: str = "127.0.0.1"
    remote_host: str = "127.0.0.1"
    ports: PortPlan = PortPlan()
    telemetry_hz: float = 10.0
    """Rate of the position and attitude streams (GLOBAL_POSITION_INT, ATTITUDE)."""
    autopilot: str = "px4"
    """Which autopilot the vehicles play: "px4" or "ardupilot" (ArduCopter; `sim.personality`)."""
    world: World | None = None
    """Obstacles the vehicles can hit and sense (`sim.world`); None: open sky, no sensor."""
    obstacle_range_m: float = 50.0
    """Range of each vehicle's 360-degree distance sensor (OBSTACLE_DISTANCE), metres. The
    default covers a vehicle's neighbour cells at 20 m cells (1.5 cells diagonal = 42 m)."""
    obstacle_hz: float = 5.0
    """Rate of OBSTACLE_DISTANCE (simulated time), sent after a GLOBAL_POSITION_INT of the
    same tick."""
    battery_hover_s: tuple[float | None, ...] = ()
    """Per vehicle (by index), its pack's hover time on a full charge (SIM_BAT_FLT_S, s);
    None or beyond the tuple: the parameter's default."""

    def __post_init__(self) -> None:
        problems = []
        if not 1 <= self.vehicles <= 250:
            problems.append(f"vehicles: {self.vehicles} is not in 1..250")
        if not -90 <= self.home_lat_deg <= 90 or not -180 <= self.home_lon_deg <= 180:
            problems.append("home: latitude must be in -90..90 and longitude in -180..180")
        if not (math.isfinite(self.speedup) and self.speedup > 0):
            problems.append(f"speedup: {self.speedup} must be a positive number")
        if not (self.wind.speed_m_s >= 0 and math.isfinite(self.wind.speed_m_s)):
            problems.append(f"wind speed: {self.wind.speed_m_s} must be >= 0 m/s")
        if not 0 <= self.wind.turbulence <= 2:
            problems.append(f"turbulence: {self.wind.turbulence} must be in 0..2")
        if not 0 <= self.faults.packet_loss < 1:
            problems.append(f"packet loss: {self.faults.packet_loss} must be in [0, 1)")
        if self.signing_key is not None and len(self.signing_key) != 32:
            problems.append("signing key: must be 32 bytes (64 hex digits)")
        if not 0 < self.physics_dt_s <= 0.2:
            problems.append(f"physics_dt_s: {self.physics_dt_s} must be in (0, 0.2]")
        if not 0 < self.telemetry_hz <= 100:
            problems.append(f"telemetry_hz: {self.telemetry_hz} must be in (0, 100]")
        if self.autopilot not in ("px4", "ardupilot"):
            problems.append(f"autopilot: {self.autopilot!r} is not px4 or ardupilot")
        if not (math.isfinite(self.obstacle_range_m) and 1.0 <= self.obstacle_range_m <= 600.0):
            problems.append(f"obstacle range: {self.obstacle_range_m} m must be in 1..600")
        if not 0 < self.obstacle_hz <= self.telemetry_hz:
            problems.append(f"obstacle_hz: {self.obstacle_hz} must be in (0, telemetry_hz]")
        if len(self.battery_hover_s) > self.vehicles or not all(
            h is None or (math.isfinite(h) and 10.0 <= h <= 36000.0) for h in self.battery_hover_s
        ):
            problems.append(
                f"battery: hover times {self.battery_hover_s} must be one per vehicle in "
                "10..36000 s (SIM_BAT_FLT_S)"
            )
        tcp = self.ports.tcp_base
        if tcp is not None and not (tcp == 0 or 1 <= tcp <= 65535 - 10 * (self.vehicles - 1)):
            problems.append(
                f"tcp port: {tcp} + 10 per vehicle must stay in 1..65535 (or 0: ephemeral)"
            )
        if problems:
            raise ValueError("; ".join(problems))
