"""A kinematic multicopter and the position controller that flies it along legs.

State is in a local east/north/up frame around the vehicle's home, metres. The model:
the controller asks for a ground velocity along the leg (aiming at a look-ahead point on
the leg, so it returns to the leg after a gust pushes it off), subtracts its *estimate* of
the wind (a low-passed copy of the true wind, as an EKF wind estimate lags) to get an air
velocity command, and the vehicle's air velocity follows that command under an
acceleration limit. Ground velocity = air velocity + true wind.

The horizontal airspeed is capped at a reserve above the cruise speed (`air_reserve` x
cruise, the power a multicopter cruising at that speed has left), but never below the
wind speed plus a margin, so the vehicle can always hold station and make headway. That
is the power-limited behaviour which makes wind cost time: a strong headwind leg is
slower than cruise, a tailwind leg is not faster.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["Body", "Limits", "Setpoint", "step_body"]

_G_M_S2 = 9.81
_HEADWAY_MARGIN_M_S = 1.0  # airspeed kept above the wind speed to hold station
_WIND_ESTIMATE_TAU_S = 1.5
_ALT_GAIN_PER_S = 1.0  # vertical position error -> climb rate
_Z_ACC_M_S2 = 3.0
_DRAG_PER_S = 0.35  # linear drag per unit mass; sets the tilt needed for a speed
_LOOKAHEAD_S = 1.5  # look-ahead distance along the leg, in seconds at the current speed
_LOOKAHEAD_MIN_M = 2.0


@dataclass
class Limits:
    """Speed, acceleration and rate limits (from the parameters), SI units."""

    cruise_m_s: float = 5.0
    max_air_m_s: float = 12.0
    air_reserve: float = 1.5
    """Airspeed available on a leg, as a multiple of the leg's speed."""
    acc_hor_m_s2: float = 3.0
    climb_m_s: float = 3.0
    descend_m_s: float = 1.5
    land_m_s: float = 0.7
    yaw_rate_rad_s: float = math.radians(90.0)


@dataclass
class Setpoint:
    """Where the flight mode wants the vehicle: a leg end point, or a landing."""

    east_m: float
    north_m: float
    alt_m: float
    """Altitude above home."""
    speed_m_s: float
    """Horizontal speed wanted along the leg (the cruise speed; 0 = hold)."""
    leg_start: tuple[float, float] | None = None
    """(east_m, north_m) where the leg began; None: fly straight to the point."""
    land: bool = False
    """Descend to the ground at (east_m, north_m) instead of holding alt_m."""
    yaw_rad: float | None = None
    """Heading to hold (radians from north, clockwise); None: face the direction of travel."""


@dataclass
class Body:
    """The vehicle's kinematic state (local ENU around home)."""

    east_m: float = 0.0
    north_m: float = 0.0
    alt_m: float = 0.0
    air_east_m_s: float = 0.0
    air_north_m_s: float = 0.0
    climb_m_s: float = 0.0
    ground_east_m_s: float = 0.0
    ground_north_m_s: float = 0.0
    yaw_rad: float = 0.0
    roll_rad: float = 0.0
    pitch_rad: float = 0.0
    yaw_rate_rad_s: float = 0.0
    wind_est_east_m_s: float = 0.0
    wind_est_north_m_s: float = 0.0
    on_ground: bool = True

    @property
    def airspeed_m_s(self) -> float:
        """Horizontal speed through the air."""
        return math.hypot(self.air_east_m_s, self.air_north_m_s)

    @property
    def groundspeed_m_s(self) -> float:
        """Horizontal speed over the ground."""
        return math.hypot(self.ground_east_m_s, self.ground_north_m_s)


def _aim_point(body: Body, sp: Setpoint, lookahead_m: float) -> tuple[float, float]:
    """The point the controller steers to: on the leg, `lookahead_m` past the vehicle."""
    if sp.leg_start is None:
        return sp.east_m, sp.north_m
    se, sn = sp.leg_start
    le, ln = sp.east_m - se, sp.north_m - sn
    leg_m = math.hypot(le, ln)
    if leg_m < 1e-6:
        return sp.east_m, sp.north_m
    ue, un = le / leg_m, ln / leg_m
    along_m = (body.east_m - se) * ue + (body.north_m - sn) * un
    ahead_m = min(max(along_m, 0.0) + lookahead_m, leg_m)
    return se + ue * ahead_m, sn + un * ahead_m


def step_body(
    body: Body,
    sp: Setpoint | None,
    limits: Limits,
    wind_east_m_s: float,
    wind_north_m_s: float,
    dt_s: float,
) -> None:
    """Advance `body` by `dt_s` seconds towards `sp` in the given wind (m/s); in place.

    `sp` None means motors off: the vehicle sits (or falls, if in the air) where it is.
    """
    b = body
    if sp is None:
        b.air_east_m_s = b.air_north_m_s = 0.0
        b.climb_m_s = 0.0 if b.on_ground else max(b.climb_m_s - _G_M_S2 * dt_s, -10.0)
        _integrate(b, 0.0, 0.0, dt_s)
        return

    # wind estimate: what the controller believes, lagging the truth
    k = min(dt_s / _WIND_ESTIMATE_TAU_S, 1.0)
    b.wind_est_east_m_s += (wind_east_m_s - b.wind_est_east_m_s) * k
    b.wind_est_north_m_s += (wind_north_m_s - b.wind_est_north_m_s) * k
    we, wn = b.wind_est_east_m_s, b.wind_est_north_m_s

    # horizontal: the ground velocity wanted along the leg, within the airspeed budget
    lookahead_m = max(_LOOKAHEAD_MIN_M, b.groundspeed_m_s * _LOOKAHEAD_S)
    ae, an = _aim_point(b, sp, lookahead_m)
    de, dn = ae - b.east_m, an - b.north_m
    aim_m = math.hypot(de, dn)
    to_end_m = math.hypot(sp.east_m - b.east_m, sp.north_m - b.north_m)
    wind_m_s = math.hypot(we, wn)
    budget_m_s = min(
        max(sp.speed_m_s * limits.air_reserve, wind_m_s + _HEADWAY_MARGIN_M_S), limits.max_air_m_s
    )
    climbing_off_ground = b.on_ground or (sp.land is False and b.alt_m < 0.5 and sp.alt_m > 0.5)
    if aim_m > 1e-3 and not climbing_off_ground:
        ue, un = de / aim_m, dn / aim_m
        # stop at the end point: v^2 = 2 a d, with some margin on the acceleration
        wanted_m_s = min(
            sp.speed_m_s if sp.speed_m_s > 0 else 2.0,
            math.sqrt(2.0 * 0.6 * limits.acc_hor_m_s2 * to_end_m),
            to_end_m / max(dt_s, 1e-3),
        )
        along_wind = we * ue + wn * un
        disc = budget_m_s * budget_m_s - wind_m_s * wind_m_s + along_wind * along_wind
        reachable_m_s = along_wind + math.sqrt(disc) if disc > 0 else 0.0
        ground_m_s = max(min(wanted_m_s, reachable_m_s), 0.0)
        cmd_e, cmd_n = ground_m_s * ue - we, ground_m_s * un - wn
    else:
        cmd_e, cmd_n = -we, -wn  # hold station against the wind
    cmd_m_s = math.hypot(cmd_e, cmd_n)
    if cmd_m_s > budget_m_s:
        cmd_e, cmd_n = cmd_e * budget_m_s / cmd_m_s, cmd_n * budget_m_s / cmd_m_s
    if b.on_ground:
        cmd_e = cmd_n = 0.0

    # the air velocity follows the command under the acceleration limit
    dve, dvn = cmd_e - b.air_east_m_s, cmd_n - b.air_north_m_s
    dv = math.hypot(dve, dvn)
    max_dv = limits.acc_hor_m_s2 * dt_s
    if dv > max_dv:
        dve, dvn = dve * max_dv / dv, dvn * max_dv / dv
    b.air_east_m_s += dve
    b.air_north_m_s += dvn
    acc_e, acc_n = dve / dt_s, dvn / dt_s

    # vertical
    if sp.land:
        climb_cmd = -(limits.land_m_s if b.alt_m < 5.0 else limits.descend_m_s)
    else:
        climb_cmd = min(
            max((sp.alt_m - b.alt_m) * _ALT_GAIN_PER_S, -limits.descend_m_s), limits.climb_m_s
        )
    dz = climb_cmd - b.climb_m_s
    max_dz = _Z_ACC_M_S2 * dt_s
    b.climb_m_s += min(max(dz, -max_dz), max_dz)

    # yaw: the commanded heading, else the direction of travel
    yaw_sp = sp.yaw_rad
    if yaw_sp is None and b.groundspeed_m_s > 1.0:
        yaw_sp = math.atan2(b.ground_east_m_s, b.ground_north_m_s)
    if yaw_sp is not None and not b.on_ground:
        err = (yaw_sp - b.yaw_rad + math.pi) % (2.0 * math.pi) - math.pi
        max_dyaw = limits.yaw_rate_rad_s * dt_s
        dyaw = min(max(err, -max_dyaw), max_dyaw)
        b.yaw_rad = (b.yaw_rad + dyaw + math.pi) % (2.0 * math.pi) - math.pi
        b.yaw_rate_rad_s = dyaw / dt_s
    else:
        b.yaw_rate_rad_s = 0.0

    # attitude that would produce this motion: tilt against drag plus acceleration
    fe = _DRAG_PER_S * b.air_east_m_s + acc_e
    fn = _DRAG_PER_S * b.air_north_m_s + acc_n
    sy, cy = math.sin(b.yaw_rad), math.cos(b.yaw_rad)
    forward, right = fe * sy + fn * cy, fe * cy - fn * sy
    b.pitch_rad = -math.atan2(forward, _G_M_S2)
    b.roll_rad = math.atan2(right, _G_M_S2)

    _integrate(b, wind_east_m_s, wind_north_m_s, dt_s)


def _integrate(b: Body, wind_east_m_s: float, wind_north_m_s: float, dt_s: float) -> None:
    if b.on_ground and b.climb_m_s <= 0.0:
        b.ground_east_m_s = b.ground_north_m_s = 0.0
        b.climb_m_s = 0.0
        b.roll_rad = b.pitch_rad = 0.0
        return
    b.ground_east_m_s = b.air_east_m_s + wind_east_m_s
    b.ground_north_m_s = b.air_north_m_s + wind_north_m_s
    b.east_m += b.ground_east_m_s * dt_s
    b.north_m += b.ground_north_m_s * dt_s
    b.alt_m += b.climb_m_s * dt_s
    if b.alt_m <= 0.0:
        b.alt_m = 0.0
        b.climb_m_s = 0.0
        b.on_ground = True
        b.air_east_m_s = b.air_north_m_s = 0.0
        b.ground_east_m_s = b.ground_north_m_s = 0.0
    else:
        b.on_ground = False
