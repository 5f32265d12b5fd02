"""Flying over loopback: missions with and without wind, RTL, land, takeoff, guidance."""

from __future__ import annotations

import math

import pytest
from sim_ground import Ground, M, make_sim, square_items

from sim import WindConfig

PX4_AUTO, PX4_MISSION, PX4_LOITER, PX4_RTL = 4, 4, 3, 5


def _fly_square(wind: WindConfig, seed: int = 0) -> dict:
    """Upload and fly a 100 m square; track the worst distance from its sides."""
    sim = make_sim(wind=wind, seed=seed)
    g = Ground(sim)
    try:
        v = g.vehicle
        items = square_items(v.home_lat_deg, v.home_lon_deg, side_m=100.0, alt_m=20.0)
        assert g.upload(items) == M.MAV_MISSION_ACCEPTED
        assert g.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
        assert g.set_mode(PX4_AUTO, PX4_MISSION) == M.MAV_RESULT_ACCEPTED
        t0 = sim.sim_time_s
        worst_m = 0.0
        path_m = 0.0
        prev = None
        while not v.mission_complete and sim.sim_time_s - t0 < 600:
            g.run_for(0.5)
            pos = g.position()
            e, n = v.local_of(pos.lat * 1e-7, pos.lon * 1e-7)  # what the wire says
            if 2 <= v.mission_seq <= 4 and pos.relative_alt > 15_000:
                # on the square legs: distance to the nearest side of [0,100]^2
                worst_m = max(worst_m, min(abs(e), abs(e - 100.0), abs(n), abs(n - 100.0)))
            if prev is not None:
                path_m += math.hypot(e - prev[0], n - prev[1])
            prev = (e, n)
        g.run_for(1.0)
        mission_state = g.latest["MISSION_CURRENT"].mission_state
        return {
            "time_s": sim.sim_time_s - t0,
            "worst_m": worst_m,
            "path_m": path_m,
            "reached": list(v.reached),
            "end": (v.body.east_m, v.body.north_m),
            "on_ground": v.body.on_ground,
            "armed": v.armed,
            "state": mission_state,
            "landed": g.latest["EXTENDED_SYS_STATE"].landed_state,
        }
    finally:
        g.close()
        sim.stop()


def test_square_mission_is_flown_within_tolerance_in_calm_air() -> None:
    r = _fly_square(WindConfig())
    assert r["reached"] == list(range(6))
    assert r["state"] == M.MISSION_STATE_COMPLETE
    assert r["worst_m"] < 3.0
    assert r["on_ground"] and not r["armed"] and r["landed"] == M.MAV_LANDED_STATE_ON_GROUND
    assert math.hypot(*r["end"]) < 0.5  # the final RTL lands at home


def test_square_mission_in_wind_stays_in_tolerance_and_costs_time() -> None:
    calm = _fly_square(WindConfig())
    windy = _fly_square(WindConfig(speed_m_s=6.0, from_deg=270.0, turbulence=0.3), seed=3)
    assert windy["reached"] == list(range(6))
    assert windy["worst_m"] < 8.0  # gusts push it off the leg, the controller brings it back
    assert windy["worst_m"] > calm["worst_m"]
    assert windy["time_s"] > 1.05 * calm["time_s"]  # wind measurably costs time ...
    assert windy["path_m"] > calm["path_m"]  # ... and path
    assert math.hypot(*windy["end"]) < 3.0


def _airborne(g: Ground, alt_m: float = 10.0) -> None:
    v = g.vehicle
    g.command(
        M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, v.home_alt_amsl_m + alt_m
    )
    assert g.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
    assert g.run_until(lambda: v.mode.name == "HOLD" and v.body.alt_m > alt_m - 1.0, 30.0)


def test_takeoff_then_land_ends_on_the_ground_disarmed(ground: Ground) -> None:
    v = ground.vehicle
    _airborne(ground, 12.0)
    hb = ground.latest["HEARTBEAT"]
    assert hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    assert ground.command(M.MAV_CMD_NAV_LAND) == M.MAV_RESULT_ACCEPTED
    assert ground.run_until(lambda: not v.armed, 60.0)
    assert v.body.on_ground and math.hypot(v.body.east_m, v.body.north_m) < 0.5


def test_rtl_returns_home_and_lands(ground: Ground) -> None:
    v = ground.vehicle
    _airborne(ground, 10.0)
    lat, lon = v.frame.to_geo(60.0, -40.0)
    msg = ground.mav.command_int_encode(
        v.system_id,
        1,
        6,
        M.MAV_CMD_DO_REPOSITION,
        0,
        0,
        -1,
        1,
        0,
        math.nan,
        round(float(lat) * 1e7),
        round(float(lon) * 1e7),
        15.0,
    )
    ground.send(msg)
    assert ground.wait("COMMAND_ACK").result == M.MAV_RESULT_ACCEPTED
    assert ground.run_until(lambda: math.hypot(v.body.east_m - 60, v.body.north_m + 40) < 1.0, 60.0)
    assert abs(v.body.alt_m - 15.0) < 1.0
    assert ground.command(M.MAV_CMD_NAV_RETURN_TO_LAUNCH) == M.MAV_RESULT_ACCEPTED
    assert ground.latest["HEARTBEAT"].custom_mode != 0
    assert ground.run_until(lambda: v.body.alt_m > 28.0, 30.0)  # climbs to RTL_RETURN_ALT
    assert ground.run_until(lambda: not v.armed, 120.0)
    assert v.body.on_ground and math.hypot(v.body.east_m, v.body.north_m) < 0.5
    hb = ground.wait("HEARTBEAT", timeout_s=2.0)
    assert hb.custom_mode == (PX4_RTL << 24) | (PX4_AUTO << 16)


def test_rtl_in_wind_lands_near_home() -> None:
    sim = make_sim(wind=WindConfig(speed_m_s=5.0, from_deg=200.0, turbulence=0.1), seed=1)
    g = Ground(sim)
    try:
        v = g.vehicle
        _airborne(g, 10.0)
        g.command(
            M.MAV_CMD_DO_REPOSITION,
            -1,
            1,
            0,
            math.nan,
            *map(float, v.frame.to_geo(-50.0, 70.0)),
            v.home_alt_amsl_m + 20.0,
        )
        assert g.run_until(lambda: math.hypot(v.body.east_m + 50, v.body.north_m - 70) < 2.0, 60.0)
        assert g.command(M.MAV_CMD_NAV_RETURN_TO_LAUNCH) == M.MAV_RESULT_ACCEPTED
        assert g.run_until(lambda: not v.armed, 150.0)
        assert math.hypot(v.body.east_m, v.body.north_m) < 2.0
    finally:
        g.close()
        sim.stop()


def test_change_speed_and_offboard_position_targets(ground: Ground) -> None:
    v = ground.vehicle
    _airborne(ground, 10.0)
    assert ground.command(M.MAV_CMD_DO_CHANGE_SPEED, 1, 9.0) == M.MAV_RESULT_ACCEPTED
    assert v.cruise_m_s == 9.0
    # offboard is refused without setpoints, accepted once they stream
    assert ground.set_mode(6, 0) == M.MAV_RESULT_DENIED
    lat, lon = (float(x) for x in v.frame.to_geo(30.0, 30.0))

    def target() -> None:
        ground.send(
            ground.mav.set_position_target_global_int_encode(
                0,
                v.system_id,
                1,
                6,
                0b0000_1111_1111_1000,
                round(lat * 1e7),
                round(lon * 1e7),
                12.0,
                0,
                0,
                0,
                0,
                0,
                0,
                0,
                0,
            )
        )

    target()
    assert ground.set_mode(6, 0) == M.MAV_RESULT_ACCEPTED
    for _ in range(40):
        target()
        ground.run_for(0.5)
    assert math.hypot(v.body.east_m - 30, v.body.north_m - 30) < 1.0
    assert v.mode.name == "OFFBOARD"
    ground.run_for(3.0)  # targets stop: PX4 falls back to hold
    assert v.mode.name == "HOLD"


def test_mission_with_hold_time_speed_change_and_land_item(ground: Ground) -> None:
    v = ground.vehicle
    lat, lon = v.home_lat_deg, v.home_lon_deg
    d = 40.0 / 111_320.0
    items = [
        (6, 16, 5.0, 1.0, 0, math.nan, lat + d, lon, 15.0),  # hold 5 s there
        (2, 178, 1, 8.0, -1, 0, 0, 0, 0),  # then 8 m/s
        (6, 16, 0.0, 1.0, 0, math.nan, lat + 2 * d, lon, 15.0),
        (6, 21, 0, 0, 0, math.nan, lat + 2 * d, lon, 0.0),
    ]
    assert ground.upload(items) == 0
    ground.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert ground.command(M.MAV_CMD_MISSION_START, 0, 0) == M.MAV_RESULT_ACCEPTED
    # the first waypoint is held for its 5 s before it counts as reached
    assert ground.run_until(
        lambda: abs(v.body.north_m - 40.0) < 1.0 and v.body.alt_m > 14.3, 60.0, step_s=0.1
    )
    arrived_s = v.sim_time_s
    assert ground.wait("MISSION_ITEM_REACHED", lambda m: m.seq == 0, timeout_s=10.0)
    assert v.sim_time_s - arrived_s >= 4.8
    reached_at = {0: v.sim_time_s}
    while len(reached_at) < 4 and v.sim_time_s < 200:
        m = ground.wait("MISSION_ITEM_REACHED", timeout_s=60.0)
        assert m is not None
        reached_at[m.seq] = v.sim_time_s
    assert list(reached_at) == [0, 1, 2, 3]
    assert v.cruise_m_s == 8.0
    assert not v.armed and v.body.on_ground
    assert abs(v.body.north_m - 80.0) < 1.5
    ground.run_for(1.5)
    assert ground.latest["MISSION_CURRENT"].mission_state == M.MISSION_STATE_COMPLETE
    # MISSION_START on a finished mission flies it again from the top
    assert ground.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
    assert ground.command(M.MAV_CMD_MISSION_START, 0, 0) == M.MAV_RESULT_ACCEPTED
    assert not v.mission_complete and v.mission_seq == 0
    assert ground.wait("MISSION_ITEM_REACHED", lambda m: m.seq == 0, timeout_s=60.0)


@pytest.mark.parametrize("seed", [0, 7])
def test_lockstep_runs_are_deterministic(seed: int) -> None:
    ends = []
    for _ in range(2):
        r = _fly_square(WindConfig(speed_m_s=4.0, turbulence=0.3), seed=seed)
        ends.append((r["time_s"], r["end"], r["path_m"]))
    assert ends[0] == ends[1]


def test_a_team_flies_at_once_and_one_lost_vehicle_does_not_stop_the_others() -> None:
    from sim import FaultConfig

    sim = make_sim(
        vehicles=3,
        spacing_m=20.0,
        wind=WindConfig(speed_m_s=3.0, turbulence=0.2),
        faults=FaultConfig(kill_at_s={1: 40.0}),
    )
    grounds = [Ground(sim, i) for i in range(3)]
    try:
        for g in grounds:
            v = g.vehicle
            assert g.upload(square_items(v.home_lat_deg, v.home_lon_deg, 60.0, 15.0)) == 0
            assert g.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
            assert g.set_mode(PX4_AUTO, PX4_MISSION) == M.MAV_RESULT_ACCEPTED
        alive = [sim.vehicles[0], sim.vehicles[2]]
        for _ in range(400):
            grounds[0].run_for(0.5)
            for g in grounds[1:]:
                g.pump()
                g.inbox.clear()
            if all(v.mission_complete for v in alive):
                break
        assert all(v.mission_complete and not v.armed for v in alive)
        assert not sim.vehicles[1].alive and not sim.vehicles[1].mission_complete
        for v in alive:  # each landed at its own home
            assert math.hypot(v.body.east_m, v.body.north_m) < 2.0
        assert sim.vehicles[2].home_lon_deg > sim.vehicles[0].home_lon_deg
    finally:
        for g in grounds:
            g.close()
        sim.stop()
