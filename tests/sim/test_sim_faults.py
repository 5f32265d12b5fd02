"""Faults on demand and hostile input: kill, GCS link loss, packet loss, garbage bytes."""

from __future__ import annotations

import math
import random
import struct

from sim_ground import Ground, M, make_sim, square_items

from sim import FaultConfig


def _count_heartbeats(g: Ground, seconds: float) -> int:
    g.inbox.clear()
    g.wait("__none__", timeout_s=seconds)
    return sum(1 for m in g.inbox if m.get_type() == "HEARTBEAT")


def test_killed_vehicle_stops_heartbeating_and_the_others_do_not() -> None:
    sim = make_sim(vehicles=2, faults=FaultConfig(kill_at_s={1: 5.0}))
    g0, g1 = Ground(sim, 0), Ground(sim, 1)
    try:
        assert _count_heartbeats(g1, 4.0) >= 3
        sim.advance(2.0)
        assert not sim.vehicles[1].alive
        g1.pump()
        assert _count_heartbeats(g1, 5.0) == 0
        assert g1.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, timeout_s=1.0) is None
        assert _count_heartbeats(g0, 5.0) >= 4
    finally:
        g0.close()
        g1.close()
        sim.stop()


def test_kill_on_demand_through_the_api(ground: Ground) -> None:
    ground.sim.kill(0)
    ground.pump()
    assert _count_heartbeats(ground, 3.0) == 0


def test_gcs_link_loss_triggers_rtl_and_lands_at_home() -> None:
    sim = make_sim(faults=FaultConfig(link_loss_timeout_s=5.0))
    g = Ground(sim)
    try:
        v = g.vehicle
        assert g.upload(square_items(v.home_lat_deg, v.home_lon_deg, 200.0, 20.0, rtl=False)) == 0
        g.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        g.set_mode(4, 4)
        assert g.run_until(lambda: v.mission_seq >= 2, 60.0)
        # the ground goes silent (no heartbeats): after COM_DL_LOSS_T the vehicle returns
        g.run_for(4.0, heartbeat=False)
        assert v.mode.name == "MISSION"
        text = g.wait(
            "STATUSTEXT", lambda m: "link lost" in str(m.text), timeout_s=2.0, heartbeat=False
        )
        assert text is not None and v.mode.name == "RTL"
        assert g.run_until(lambda: not v.armed, 200.0, heartbeat=False)
        assert math.hypot(v.body.east_m, v.body.north_m) < 0.5
    finally:
        g.close()
        sim.stop()


def test_link_loss_failsafe_is_off_by_default(ground: Ground) -> None:
    v = ground.vehicle
    ground.command(M.MAV_CMD_NAV_TAKEOFF)
    ground.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    ground.run_for(30.0, heartbeat=False)
    assert v.armed and v.mode.name == "HOLD" and v.body.alt_m > 2.0


def test_upload_completes_despite_injected_packet_loss() -> None:
    sim = make_sim(faults=FaultConfig(packet_loss=0.3), seed=5)
    g = Ground(sim)
    try:
        v = g.vehicle
        items = square_items(v.home_lat_deg, v.home_lon_deg)
        # a ground that retries its COUNT like MAVSDK does
        result = -1
        for _ in range(5):
            result = g.upload(items, timeout_s=8.0)
            if result == M.MAV_MISSION_ACCEPTED:
                break
        assert result == M.MAV_MISSION_ACCEPTED
        assert len(v.mission_items) == len(items)
        assert v.codec.counters.dropped_by_fault > 0
    finally:
        g.close()
        sim.stop()


def _hostile_datagrams(rng: random.Random, ground: Ground) -> list[bytes]:
    """Random bytes, truncated and corrupted frames, unknown ids, absurd field values."""
    out = [bytes(rng.getrandbits(8) for _ in range(rng.randint(0, 300))) for _ in range(300)]
    good = ground.mav.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(ground.mav)
    for cut in range(1, len(good)):
        out.append(good[:cut])  # truncated
    for i in range(len(good)):
        flipped = bytearray(good)
        flipped[i] ^= 0xFF
        out.append(bytes(flipped))  # bad CRC / header
    # a well-formed frame of an unknown message id (CRC extra unknown: counted as unknown)
    out.append(struct.pack("<BBBBBBBHB", 0xFD, 1, 0, 0, 0, 245, 190, 0xFFFF, 0x7F) + b"\0\0\0")
    # magic bytes with absurd lengths, and a wall of start markers
    out += [b"\xfd\xff" + bytes(10), b"\xfe" * 2000, b"\xfd" * 65000]
    # valid frames with hostile contents: NaN/inf params, out-of-range indices
    mav = ground.mav
    out.append(
        mav.command_long_encode(1, 1, 176, 0, math.nan, math.inf, -math.inf, 0, 0, 0, 0).pack(mav)
    )
    out.append(mav.param_request_read_encode(1, 1, b"", 30000).pack(mav))
    out.append(mav.mission_request_int_encode(1, 1, 65000, 0).pack(mav))
    out.append(
        mav.mission_item_int_encode(
            1, 1, 0, 6, 16, 0, 1, math.nan, 0, 0, 0, 2**31 - 1, -(2**31), math.inf, 0
        ).pack(mav)
    )
    out.append(
        mav.set_position_target_global_int_encode(
            0, 1, 1, 6, 0, 2**31 - 1, 0, math.nan, 0, 0, 0, 0, 0, 0, 0, 0
        ).pack(mav)
    )
    return out


def test_a_burst_of_garbage_does_not_stop_the_heartbeat(ground: Ground) -> None:
    rng = random.Random(1234)
    v = ground.vehicle
    before = v.codec.counters.bad_data
    for i, data in enumerate(_hostile_datagrams(rng, ground)):
        ground.send_raw(data)
        if i % 50 == 0:
            ground.sim.advance(0.05)
    assert _count_heartbeats(ground, 4.0) >= 3
    c = v.codec.counters
    assert c.bad_data - before > 300
    assert c.unknown >= 1
    # and it still works: a real command is answered
    assert (
        ground.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
        == M.MAV_RESULT_ACCEPTED
    )
    assert not v.armed


def test_garbage_around_a_good_frame_in_one_datagram(ground: Ground) -> None:
    good = ground.mav.command_long_encode(
        1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0
    ).pack(ground.mav)
    ground.send_raw(b"\x00\x13garbage" + good + b"\xfd\x09")
    assert ground.wait("AUTOPILOT_VERSION", timeout_s=1.0) is not None


def test_absurd_targets_are_refused_and_flight_goes_on(ground: Ground) -> None:
    v = ground.vehicle
    ground.command(M.MAV_CMD_NAV_TAKEOFF)
    ground.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    ground.run_for(4.0)
    assert (
        ground.command(M.MAV_CMD_DO_REPOSITION, -1, 1, 0, math.nan, 1000.0, 8.0, 500.0)
        == M.MAV_RESULT_DENIED
    )
    assert (
        ground.command(M.MAV_CMD_DO_REPOSITION, -1, 1, 0, math.nan, math.inf, 8.0, 500.0)
        == M.MAV_RESULT_DENIED
    )
    lat, lon = v.lat_lon_deg()
    for _ in range(3):  # an offboard target with a NaN yaw and absurd positions
        ground.send(
            ground.mav.set_position_target_global_int_encode(
                0,
                1,
                1,
                6,
                0,
                round(lat * 1e7),
                round(lon * 1e7),
                5.0,
                0,
                0,
                0,
                0,
                0,
                0,
                math.nan,
                0,
            )
        )
        ground.send(
            ground.mav.set_position_target_global_int_encode(
                0, 1, 1, 6, 0, 2**31 - 1, -(2**31), math.inf, 0, 0, 0, 0, 0, 0, 0, 0
            )
        )
        ground.run_for(0.2)
    assert ground.set_mode(6, 0) == M.MAV_RESULT_ACCEPTED
    ground.run_for(2.0)
    assert all(
        math.isfinite(x) for x in (v.body.east_m, v.body.north_m, v.body.alt_m, v.body.yaw_rad)
    )
    assert _count_heartbeats(ground, 3.0) >= 2
    assert v.internal_errors == 0
