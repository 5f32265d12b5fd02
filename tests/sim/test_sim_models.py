"""Unit tests of the pure parts: wind, physics, fence, parameters, custom modes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.config import SimConfig, WindConfig
from sim.fence import Geofence
from sim.modes import Mode, custom_mode, mode_from_px4
from sim.params import ParamTable
from sim.physics import Body, Limits, Setpoint, step_body
from sim.wind import Wind, wind_vector_m_s


def test_wind_from_the_west_blows_east() -> None:
    e, n = wind_vector_m_s(10.0, 270.0)
    assert e == pytest.approx(10.0) and n == pytest.approx(0.0, abs=1e-9)
    e, n = wind_vector_m_s(4.0, 0.0)  # from the north: blows south
    assert n == pytest.approx(-4.0)


def test_gusts_have_the_configured_intensity_and_are_seeded() -> None:
    cfg = WindConfig(speed_m_s=5.0, from_deg=270.0, turbulence=0.2, gust_time_constant_s=2.0)
    samples = []
    w = Wind(cfg, np.random.default_rng(3))
    for _ in range(40_000):
        samples.append(w.step(0.05, airborne=True))
    east = np.array([s[0] for s in samples[2000:]])
    assert east.mean() == pytest.approx(5.0, abs=0.15)
    assert east.std() == pytest.approx(1.0, rel=0.2)  # 0.2 * 5 m/s
    w2 = Wind(cfg, np.random.default_rng(3))
    assert [w2.step(0.05, True) for _ in range(100)] == samples[:100]
    assert Wind(cfg, np.random.default_rng(3)).step(0.05, airborne=False) == (0.0, 0.0)


def _fly_leg(wind_e: float, wind_n: float, target=(200.0, 0.0)) -> float:
    b = Body(alt_m=20.0, on_ground=False)
    b.wind_est_east_m_s, b.wind_est_north_m_s = wind_e, wind_n
    b.air_east_m_s, b.air_north_m_s = -wind_e, -wind_n  # holding station before the leg
    sp = Setpoint(target[0], target[1], 20.0, 5.0, leg_start=(0.0, 0.0))
    t = 0.0
    while math.hypot(target[0] - b.east_m, target[1] - b.north_m) > 1.0 and t < 500:
        step_body(b, sp, Limits(), wind_e, wind_n, 0.05)
        t += 0.05
        assert abs(b.north_m) < 1.0  # no gusts: it stays on the leg
    return t


def test_headwind_and_crosswind_cost_time_tailwind_does_not_help() -> None:
    calm = _fly_leg(0.0, 0.0)
    head = _fly_leg(-6.0, 0.0)
    cross = _fly_leg(0.0, 6.0)
    tail = _fly_leg(6.0, 0.0)
    assert calm == pytest.approx(200.0 / 5.0, rel=0.1)
    assert head > 1.5 * calm and cross > 1.1 * calm
    assert tail == pytest.approx(calm, rel=0.05)


def test_limits_hold() -> None:
    b = Body()
    lim = Limits()
    sp = Setpoint(0.0, 0.0, 50.0, 0.0)
    climbs = []
    for _ in range(400):
        step_body(b, sp, lim, 0.0, 0.0, 0.05)
        climbs.append(b.climb_m_s)
    assert max(climbs) <= lim.climb_m_s + 1e-9 and b.alt_m == pytest.approx(50.0, abs=0.5)
    sp = Setpoint(500.0, 0.0, 50.0, 8.0, leg_start=(0.0, 0.0))
    speeds = []
    prev = 0.0
    for _ in range(400):
        step_body(b, sp, lim, 0.0, 0.0, 0.05)
        speeds.append(b.groundspeed_m_s)
        assert (b.groundspeed_m_s - prev) / 0.05 <= lim.acc_hor_m_s2 + 1e-6
        prev = b.groundspeed_m_s
    assert max(speeds) == pytest.approx(8.0, abs=0.05)


def test_motors_off_on_the_ground_stays_put() -> None:
    b = Body()
    step_body(b, None, Limits(), 5.0, 5.0, 0.05)
    assert (b.east_m, b.north_m, b.alt_m) == (0.0, 0.0, 0.0) and b.on_ground


def test_fence_polygons_and_circles() -> None:
    square = [(0.0, 0.0), (100.0, 0.0), (100.0, 100.0), (0.0, 100.0)]
    f = Geofence(inclusion_polygons=[square], exclusion_circles=[((50.0, 50.0), 10.0)])
    assert f.contains(10.0, 10.0) and not f.contains(150.0, 10.0) and not f.contains(52.0, 50.0)
    assert Geofence().empty and Geofence().contains(1e6, 1e6)


def test_px4_custom_modes() -> None:
    assert custom_mode(Mode.MISSION) == 67371008
    assert custom_mode(Mode.RTL) == 84148224 and custom_mode(Mode.LAND) == 100925440
    assert custom_mode(Mode.TAKEOFF) == 33816576
    assert mode_from_px4(4, 4) == Mode.MISSION and mode_from_px4(6, 0) == Mode.OFFBOARD
    assert mode_from_px4(1, 0) is None


def test_params_clamp_and_refuse() -> None:
    p = ParamTable()
    assert p.set("NAV_ACC_RAD", 1e9) and p["NAV_ACC_RAD"] == 200.0
    assert not p.set("NOPE", 1.0) and not p.set("NAV_ACC_RAD", math.nan)
    assert p.set("NAV_DLL_ACT", 2.4) and p["NAV_DLL_ACT"] == 2.0


def test_config_validation() -> None:
    with pytest.raises(ValueError, match="vehicles"):
        SimConfig(vehicles=0)
    with pytest.raises(ValueError, match="signing key"):
        SimConfig(signing_key=b"short")
