"""Identity, telemetry, parameters and commands a ground station relies on."""

from __future__ import annotations

import math

from sim_ground import Ground, M, make_sim

from sim.modes import Mode, custom_mode
from sim.params import from_wire, to_wire
from sim.telemetry import CAPABILITIES


def test_heartbeat_and_default_streams(ground: Ground) -> None:
    ground.inbox.clear()
    ground.wait("__none__", timeout_s=3.0)
    counts: dict[str, int] = {}
    for m in ground.inbox:
        counts[m.get_type()] = counts.get(m.get_type(), 0) + 1
    assert 2 <= counts["HEARTBEAT"] <= 4
    assert counts["GLOBAL_POSITION_INT"] >= 25 and counts["ATTITUDE"] >= 25  # 10 Hz
    for kind in (
        "SYS_STATUS",
        "VFR_HUD",
        "GPS_RAW_INT",
        "EXTENDED_SYS_STATE",
        "BATTERY_STATUS",
        "HOME_POSITION",
        "MISSION_CURRENT",
    ):
        assert counts.get(kind, 0) >= 1, kind
    hb = ground.latest["HEARTBEAT"]
    assert (hb.type, hb.autopilot) == (M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_PX4)
    assert hb.get_srcSystem() == 1 and hb.get_srcComponent() == 1
    assert hb.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.custom_mode == custom_mode(Mode.HOLD) == 50593792
    st = ground.latest["SYS_STATUS"]
    assert st.onboard_control_sensors_health & M.MAV_SYS_STATUS_PREARM_CHECK
    assert st.onboard_control_sensors_health & 0b100111 == 0b100111  # gyro accel mag gps
    home = ground.latest["HOME_POSITION"]
    v = ground.vehicle
    assert home.latitude == round(v.home_lat_deg * 1e7)
    assert ground.latest["EXTENDED_SYS_STATE"].landed_state == M.MAV_LANDED_STATE_ON_GROUND


def test_vehicles_follow_the_system_id_and_spacing_convention() -> None:
    sim = make_sim(vehicles=3, spacing_m=10.0)
    try:
        for i in range(3):
            g = Ground(sim, i)
            hb = g.wait("HEARTBEAT", timeout_s=2.0)
            assert hb.get_srcSystem() == i + 1
            pos = g.wait("GLOBAL_POSITION_INT", timeout_s=1.0)
            e, _ = sim.vehicles[0].local_of(pos.lat * 1e-7, pos.lon * 1e-7)
            assert abs(e - 10.0 * i) < 0.05
            g.close()
    finally:
        sim.stop()


def test_request_message_and_autopilot_version(ground: Ground) -> None:
    assert (
        ground.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
        == M.MAV_RESULT_ACCEPTED
    )
    av = ground.wait("AUTOPILOT_VERSION", timeout_s=1.0)
    for bit in (
        M.MAV_PROTOCOL_CAPABILITY_MISSION_INT,
        M.MAV_PROTOCOL_CAPABILITY_MAVLINK2,
        M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT,
        M.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE,
        M.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY,
    ):
        assert av.capabilities & bit
    assert av.capabilities == CAPABILITIES
    assert ground.command(M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1) == M.MAV_RESULT_ACCEPTED
    assert ground.wait("AUTOPILOT_VERSION", timeout_s=1.0) is not None
    assert ground.command(M.MAV_CMD_REQUEST_MESSAGE, 9999) == M.MAV_RESULT_DENIED
    assert ground.command(31999) == M.MAV_RESULT_UNSUPPORTED


def test_set_message_interval(ground: Ground) -> None:
    assert (
        ground.command(
            M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, 500_000
        )
        == M.MAV_RESULT_ACCEPTED
    )
    assert (
        ground.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, -1)
        == M.MAV_RESULT_ACCEPTED
    )
    ground.inbox.clear()
    ground.wait("__none__", timeout_s=4.0)
    gpi = sum(1 for m in ground.inbox if m.get_type() == "GLOBAL_POSITION_INT")
    att = sum(1 for m in ground.inbox if m.get_type() == "ATTITUDE")
    assert 7 <= gpi <= 10 and att == 0
    assert (
        ground.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 0)
        == M.MAV_RESULT_ACCEPTED
    )  # back to its default
    ground.inbox.clear()
    ground.wait("__none__", timeout_s=1.0)
    assert sum(1 for m in ground.inbox if m.get_type() == "ATTITUDE") >= 8
    # the heartbeat cannot be stopped or slowed below 1 Hz from outside
    for interval_us in (-1, 5_000_000):
        assert (
            ground.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_HEARTBEAT, interval_us)
            == M.MAV_RESULT_DENIED
        )


def test_parameters_read_set_and_list(ground: Ground) -> None:
    v = ground.vehicle
    ground.send(ground.mav.param_request_read_encode(1, 1, b"MIS_TAKEOFF_ALT", -1))
    pv = ground.wait("PARAM_VALUE")
    assert pv.param_id == "MIS_TAKEOFF_ALT" and pv.param_value == 2.5
    ground.send(ground.mav.param_set_encode(1, 1, b"MPC_XY_CRUISE", 7.5, M.MAV_PARAM_TYPE_REAL32))
    pv = ground.wait("PARAM_VALUE", lambda m: m.param_id == "MPC_XY_CRUISE")
    assert pv.param_value == 7.5 and v.cruise_m_s == 7.5
    ground.send(ground.mav.param_request_list_encode(1, 1))
    ground.wait("__none__", timeout_s=0.2)
    got = [m for m in ground.inbox if m.get_type() == "PARAM_VALUE"]
    assert len(got) == len(v.params) and {m.param_index for m in got} == set(range(len(got)))
    assert all(m.param_count == len(v.params) for m in got)
    ground.inbox.clear()
    # integers travel byte-wise (PX4, PARAM_ENCODE_BYTEWISE)
    ground.send(ground.mav.param_set_encode(1, 1, b"NAV_DLL_ACT", to_wire(2, 6), 6))
    pv = ground.wait("PARAM_VALUE", lambda m: m.param_id == "NAV_DLL_ACT")
    assert pv.param_type == 6 and from_wire(pv.param_value, 6) == 2.0
    assert v.params["NAV_DLL_ACT"] == 2.0
    ground.send(ground.mav.param_set_encode(1, 1, b"NOT_A_PARAM", 1.0, 9))
    ground.send(ground.mav.param_set_encode(1, 1, b"NAV_ACC_RAD", math.nan, 9))
    assert ground.wait("PARAM_VALUE", timeout_s=0.3) is None


def test_pre_arm_refusal_with_a_reason(ground: Ground) -> None:
    v = ground.vehicle
    v.battery.frac = 0.1
    assert ground.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_DENIED
    text = ground.wait("STATUSTEXT", lambda m: "Preflight Fail" in str(m.text))
    assert text is not None and "battery" in str(text.text)
    ground.run_for(1.5)
    assert (
        not ground.latest["SYS_STATUS"].onboard_control_sensors_health
        & M.MAV_SYS_STATUS_PREARM_CHECK
    )
    # mission mode without a mission is refused too
    assert ground.set_mode(4, 4) == M.MAV_RESULT_DENIED
    # a forced arm goes through
    assert ground.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, 21196) == M.MAV_RESULT_ACCEPTED


def test_disarm_in_the_air_is_refused_unless_forced(ground: Ground) -> None:
    v = ground.vehicle
    ground.command(M.MAV_CMD_NAV_TAKEOFF)
    ground.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    ground.run_for(3.0)
    assert not v.body.on_ground
    assert ground.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0) == M.MAV_RESULT_DENIED
    assert ground.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196) == M.MAV_RESULT_ACCEPTED
    assert not v.armed


def test_set_mode_message_and_mode_command_change_the_heartbeat(ground: Ground) -> None:
    v = ground.vehicle
    ground.command(M.MAV_CMD_NAV_TAKEOFF)
    ground.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    ground.run_for(3.0)
    ground.send(ground.mav.set_mode_encode(1, 1, custom_mode(Mode.LAND)))
    ack = ground.wait("COMMAND_ACK", lambda m: m.command == M.MAV_CMD_DO_SET_MODE)
    assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED
    hb = ground.wait("HEARTBEAT", lambda m: m.custom_mode == custom_mode(Mode.LAND))
    assert hb is not None and v.mode == Mode.LAND
    assert ground.set_mode(1, 0) == M.MAV_RESULT_DENIED  # manual: no RC in the simulator
    assert ground.command(M.MAV_CMD_DO_SET_MODE, 0, 4, 3) == M.MAV_RESULT_DENIED  # no custom flag


def test_commands_for_another_system_are_ignored(ground: Ground) -> None:
    ground.send(ground.mav.command_long_encode(7, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
    assert ground.wait("COMMAND_ACK", timeout_s=0.5) is None
    assert not ground.vehicle.armed


def test_low_battery_returns_and_fence_breach_returns() -> None:
    sim = make_sim()
    g = Ground(sim)
    try:
        v = g.vehicle
        g.command(
            M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, v.home_alt_amsl_m + 10
        )
        g.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        g.run_for(5.0)
        v.battery.frac = 0.16
        g.send(g.mav.param_set_encode(1, 1, b"SIM_BAT_FLT_S", 60.0, 9))  # drains fast now
        assert g.run_until(lambda: v.mode == Mode.RTL, 10.0)
        assert g.run_until(lambda: not v.armed, 120.0)
        assert math.hypot(v.body.east_m, v.body.north_m) < 0.5
    finally:
        g.close()
        sim.stop()

    sim = make_sim()
    g = Ground(sim)
    try:
        v = g.vehicle
        d = 50.0 / 111_320.0
        dl = d / math.cos(math.radians(v.home_lat_deg))
        lat, lon = v.home_lat_deg, v.home_lon_deg
        fence = [
            (5, 5001, 4.0, 0, 0, 0, lat + a, lon + b, 0.0)
            for a, b in [(-d, -dl), (d, -dl), (d, dl), (-d, dl)]
        ]
        assert g.upload(fence, 1) == 0
        _airborne_then_reposition(g, 120.0, 0.0)
        assert g.run_until(lambda: v.mode == Mode.RTL, 60.0)
        assert abs(v.body.east_m) < 60.0  # turned back at the fence (50 m) plus braking
        assert g.run_until(lambda: not v.armed, 120.0)
    finally:
        g.close()
        sim.stop()


def _airborne_then_reposition(g: Ground, east_m: float, north_m: float) -> None:
    v = g.vehicle
    g.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, v.home_alt_amsl_m + 10)
    g.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    g.run_until(lambda: v.mode == Mode.HOLD and v.body.alt_m > 9.0, 30.0)
    lat, lon = (float(x) for x in v.frame.to_geo(east_m, north_m))
    assert (
        g.command(M.MAV_CMD_DO_REPOSITION, -1, 1, 0, math.nan, lat, lon, v.home_alt_amsl_m + 10)
        == M.MAV_RESULT_ACCEPTED
    )
