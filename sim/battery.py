"""A 4-cell LiPo drained by flight: hover power dominates, fast flight costs a little more."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Battery", "hover_s_for"]

_CELLS = 4
_CAPACITY_MAH = 5000.0
_SAG_V_PER_A = 0.01
_GROUND_LOAD = 0.2  # armed on the ground (motors idling), as a fraction of hover power


@dataclass
class Battery:
    """State of charge and the load on it."""

    frac: float = 1.0
    """Remaining charge, 0..1."""
    current_a: float = 0.0

    @property
    def voltage_v(self) -> float:
        """Pack voltage: 3.5..4.2 V per cell with the charge, sagging under load."""
        return _CELLS * (3.5 + 0.7 * self.frac) - _SAG_V_PER_A * self.current_a

    @property
    def used_mah(self) -> float:
        """Charge drawn so far."""
        return (1.0 - self.frac) * _CAPACITY_MAH

    def drain(
        self, dt_s: float, armed: bool, on_ground: bool, airspeed_m_s: float, flight_time_s: float
    ) -> None:
        """Draw `dt_s` seconds of power; a full pack lasts `flight_time_s` of hover."""
        if not armed:
            self.current_a = 0.0
            return
        load = _GROUND_LOAD if on_ground else _flight_load(airspeed_m_s)
        rate_per_s = load / flight_time_s
        self.frac = max(self.frac - rate_per_s * dt_s, 0.0)
        self.current_a = rate_per_s * 3600.0 * _CAPACITY_MAH / 1000.0


def _flight_load(airspeed_m_s: float) -> float:
    """Power in the air as a multiple of hover power: fast flight costs a little more."""
    return 1.0 + 0.3 * (airspeed_m_s / 12.0) ** 2


def hover_s_for(cruise_s: float, airspeed_m_s: float) -> float:
    """The hover time on a full pack (SIM_BAT_FLT_S, s) of a pack that lasts `cruise_s`
    seconds of flight at `airspeed_m_s` (m/s): what a mission's `endurance_s` means."""
    return cruise_s * _flight_load(airspeed_m_s)
