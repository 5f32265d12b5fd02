"""Wind: a steady vector plus first-order Gauss-Markov gusts (seeded, per vehicle).

The gust on each horizontal axis follows dg = -g/tau dt + sigma sqrt(2 dt/tau) dW, whose
stationary standard deviation is sigma = turbulence * mean speed (turbulence intensity, as
in the Dryden low-altitude model's sigma/W20). Like ArduPilot SITL, gusts act only off the
ground.
"""

from __future__ import annotations

import math

import numpy as np

from sim.config import WindConfig

__all__ = ["Wind", "wind_vector_m_s"]

_NORMALS_PER_DRAW = 4096  # numpy scalar draws are slow; draw in blocks


def wind_vector_m_s(speed_m_s: float, from_deg: float) -> tuple[float, float]:
    """(east, north) velocity of the air for a wind of `speed_m_s` blowing from `from_deg`."""
    to_rad = math.radians(from_deg + 180.0)
    return speed_m_s * math.sin(to_rad), speed_m_s * math.cos(to_rad)


class Wind:
    """The air velocity one vehicle meets, advanced with `step`."""

    def __init__(self, config: WindConfig, rng: np.random.Generator) -> None:
        self.mean_east_m_s, self.mean_north_m_s = wind_vector_m_s(config.speed_m_s, config.from_deg)
        self._sigma_m_s = config.turbulence * config.speed_m_s
        self._tau_s = config.gust_time_constant_s
        self._rng = rng
        self._normals = np.empty(0)
        self._next = 0
        self.gust_east_m_s = 0.0
        self.gust_north_m_s = 0.0

    def _normal(self) -> float:
        if self._next >= len(self._normals):
            self._normals = self._rng.standard_normal(_NORMALS_PER_DRAW)
            self._next = 0
        value = self._normals[self._next]
        self._next += 1
        return float(value)

    def step(self, dt_s: float, airborne: bool) -> tuple[float, float]:
        """Advance the gusts by `dt_s`; the (east, north) air velocity in m/s now."""
        if self._sigma_m_s > 0.0:
            decay = dt_s / self._tau_s
            kick = self._sigma_m_s * math.sqrt(2.0 * decay)
            self.gust_east_m_s += -self.gust_east_m_s * decay + kick * self._normal()
            self.gust_north_m_s += -self.gust_north_m_s * decay + kick * self._normal()
        if not airborne:
            return 0.0, 0.0
        return (self.mean_east_m_s + self.gust_east_m_s, self.mean_north_m_s + self.gust_north_m_s)
