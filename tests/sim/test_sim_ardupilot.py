"""The ArduCopter personality over loopback (lockstep): HEARTBEAT, mode numbers, home at
seq 0, AUTO from seq 1 after MISSION_START, GUIDED takeoff and position targets."""

from __future__ import annotations

import math
from collections.abc import Iterator

import pytest
from sim_ground import Ground, M, make_sim, square_items

from sim import Simulator
from sim.modes import Mode
from sim.personality import ARDUCOPTER_MODES, personality

AUTO, GUIDED, LOITER, RTL, LAND = 3, 4, 5, 6, 9
ACCEPTED = M.MAV_RESULT_ACCEPTED


@pytest.fixture
def ap() -> Iterator[tuple[Simulator, Ground]]:
    sim = make_sim(autopilot="ardupilot")
    g = Ground(sim)
    g.heartbeat()
    assert g.wait("HEARTBEAT", timeout_s=2.0) is not None
    yield sim, g
    g.close()
    sim.stop()


def _mode(g: Ground, number: int):
    return g.command(M.MAV_CMD_DO_SET_MODE, 1, number, 0)


def _hb(g: Ground, custom_mode: int):
    return g.wait("HEARTBEAT", lambda m: m.custom_mode == custom_mode, timeout_s=3.0)


def _ap_items(v) -> list[tuple]:
    """A home placeholder (somewhere else entirely) at seq 0, then a square mission."""
    placeholder = (0, 16, 0.0, 0.0, 0.0, 0.0, 10.0, 20.0, 0.0)
    return [placeholder, *square_items(v.home_lat_deg, v.home_lon_deg, side_m=60.0)]


def test_personality_numbers() -> None:
    ap = personality("ardupilot")
    assert ap.mav_autopilot == M.MAV_AUTOPILOT_ARDUPILOTMEGA and ap.home_at_seq0
    assert ap.custom_mode(Mode.MISSION) == AUTO and ap.custom_mode(Mode.HOLD) == LOITER
    assert ap.custom_mode(Mode.GUIDED) == GUIDED and ap.custom_mode(Mode.RTL) == RTL
    assert ap.custom_mode(Mode.LAND) == LAND
    assert ap.mode_from_command(AUTO, 0) == Mode.MISSION
    assert ap.mode_from_custom_mode(GUIDED) == Mode.GUIDED
    assert ap.mode_from_command(0, 0) is None  # STABILIZE is not flown
    assert set(ARDUCOPTER_MODES) == set(Mode)
    px4 = personality("px4")
    assert px4.mav_autopilot == M.MAV_AUTOPILOT_PX4 and not px4.home_at_seq0
    with pytest.raises(ValueError, match="autopilot"):
        personality("inav")


def test_heartbeat_and_mode_numbers(ap) -> None:
    sim, g = ap
    hb = g.wait("HEARTBEAT")
    assert hb.autopilot == M.MAV_AUTOPILOT_ARDUPILOTMEGA and hb.custom_mode == LOITER
    assert hb.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert _mode(g, GUIDED) == ACCEPTED and _hb(g, GUIDED) is not None
    assert _mode(g, 0) == M.MAV_RESULT_DENIED  # STABILIZE: not simulated
    # the SET_MODE message, ACKed with its own message id as ArduPilot does
    g.send(g.mav.set_mode_encode(g.target, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, LOITER))
    ack = g.wait("COMMAND_ACK", lambda m: m.command == M.MAVLINK_MSG_ID_SET_MODE)
    assert ack is not None and ack.result == ACCEPTED and _hb(g, LOITER) is not None
    assert sim.vehicles[0].mode == Mode.HOLD


def test_seq0_is_home_on_upload_and_download(ap) -> None:
    sim, g = ap
    v = sim.vehicles[0]
    items = _ap_items(v)
    assert g.upload(items) == M.MAV_MISSION_ACCEPTED
    down = g.download()
    assert down is not None and len(down) == len(items)
    home = down[0]
    assert (home.command, home.frame) == (16, M.MAV_FRAME_GLOBAL)
    assert (home.x, home.y) == (round(v.home_lat_deg * 1e7), round(v.home_lon_deg * 1e7))
    assert home.z == pytest.approx(v.home_alt_amsl_m)
    for sent, got in zip(items[1:], down[1:], strict=True):
        assert (got.frame, got.command) == sent[:2]
        assert (got.x, got.y) == (round(sent[6] * 1e7), round(sent[7] * 1e7))
    current = g.wait("MISSION_CURRENT", lambda m: m.total != 65535)
    assert current.seq == 0 and current.total == len(items) - 1  # home is not counted
    assert current.mission_state == M.MISSION_STATE_NOT_STARTED


def test_auto_flies_from_seq1_after_mission_start(ap) -> None:
    sim, g = ap
    v = sim.vehicles[0]
    items = _ap_items(v)
    assert g.upload(items) == M.MAV_MISSION_ACCEPTED
    assert g.command(M.MAV_CMD_DO_SET_MISSION_CURRENT, 0) == ACCEPTED
    assert g.wait("MISSION_CURRENT", lambda m: m.seq == 1) is not None  # 0 means "from 1"
    assert _mode(g, AUTO) == ACCEPTED
    assert g.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_DENIED
    assert "not armable" in g.wait("STATUSTEXT").text
    assert _mode(g, GUIDED) == ACCEPTED
    assert g.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == ACCEPTED
    assert _mode(g, AUTO) == ACCEPTED
    g.run_for(3.0)
    assert v.body.on_ground and v.armed  # ArduCopter waits for MISSION_START on the ground
    assert g.command(M.MAV_CMD_MISSION_START, 0, 0) == ACCEPTED
    assert g.run_until(lambda: v.mission_complete, timeout_s=200.0)
    assert v.reached == list(range(1, len(items)))
    assert not v.armed and v.body.on_ground
    assert math.hypot(v.body.east_m, v.body.north_m) < 1.0  # RTL: landed at home
    g.run_for(1.0)
    assert g.latest["MISSION_CURRENT"].mission_state == M.MISSION_STATE_COMPLETE


def test_auto_on_the_ground_needs_a_takeoff_first(ap) -> None:
    sim, g = ap
    v = sim.vehicles[0]
    no_takeoff = [it for it in _ap_items(v) if it[1] != 22]
    assert g.upload(no_takeoff) == M.MAV_MISSION_ACCEPTED
    assert _mode(g, GUIDED) == ACCEPTED
    assert g.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == ACCEPTED
    assert _mode(g, AUTO) == M.MAV_RESULT_DENIED
    assert "Missing Takeoff" in g.wait("STATUSTEXT", lambda m: "Takeoff" in m.text).text


def test_guided_takeoff_and_position_targets(ap) -> None:
    sim, g = ap
    v = sim.vehicles[0]
    assert g.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == ACCEPTED  # in LOITER
    takeoff = (0, 0, 0, math.nan, math.nan, math.nan, 15.0)
    assert g.command(M.MAV_CMD_NAV_TAKEOFF, *takeoff) == M.MAV_RESULT_FAILED  # not GUIDED
    assert _mode(g, GUIDED) == ACCEPTED
    assert g.command(M.MAV_CMD_NAV_TAKEOFF, *takeoff) == ACCEPTED  # param 7 above home
    assert g.run_until(lambda: abs(v.body.alt_m - 15.0) < 0.5, timeout_s=30.0)
    g.run_for(3.0)
    assert v.mode == Mode.GUIDED and abs(v.body.alt_m - 15.0) < 0.5  # holds, stays GUIDED
    lat, lon = v.frame.to_geo(40.0, 30.0)
    target = g.mav.set_position_target_global_int_encode(
        0, g.target, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 0x0DF8,
        round(float(lat) * 1e7), round(float(lon) * 1e7), 20.0, 0, 0, 0, 0, 0, 0, 0, 0,
    )  # fmt: skip
    g.send(target)  # once: GUIDED keeps the last target (no setpoint-loss failsafe)
    assert g.run_until(lambda: math.hypot(v.body.east_m - 40, v.body.north_m - 30) < 1.0, 60.0)
    assert v.mode == Mode.GUIDED and abs(v.body.alt_m - 20.0) < 0.5
    assert _mode(g, RTL) == ACCEPTED
    assert g.run_until(lambda: not v.armed, timeout_s=120.0)
    assert math.hypot(v.body.east_m, v.body.north_m) < 1.0


def test_px4_personality_is_unchanged() -> None:
    sim = make_sim()
    g = Ground(sim)
    try:
        v = g.vehicle
        items = square_items(v.home_lat_deg, v.home_lon_deg, side_m=40.0)
        assert g.upload(items) == M.MAV_MISSION_ACCEPTED
        down = g.download()
        assert down[0].command == 22 and down[0].frame == 6  # seq 0 is the takeoff
        hb = g.wait("HEARTBEAT")
        assert hb.autopilot == M.MAV_AUTOPILOT_PX4
        assert g.wait("MISSION_CURRENT", lambda m: m.total != 65535).total == len(items)
    finally:
        g.close()
        sim.stop()
