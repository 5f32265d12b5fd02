"""The mission protocol over loopback UDP, with pymavlink as the ground."""

from __future__ import annotations

import math
import random

from hypothesis import given, settings
from hypothesis import strategies as st
from sim_ground import Ground, M, make_sim, square_items

FENCE, RALLY = 1, 2


def _fence_items(lat: float, lon: float, half_m: float = 200.0) -> list[tuple]:
    d = half_m / 111_320.0
    dl = d / math.cos(math.radians(lat))
    corners = [(-d, -dl), (d, -dl), (d, dl), (-d, dl)]
    return [(5, 5001, 4.0, 0.0, 0.0, 0.0, lat + a, lon + b, 0.0) for a, b in corners]


def test_upload_download_clear_round_trip_for_all_plan_types(ground: Ground) -> None:
    v = ground.vehicle
    mission = square_items(v.home_lat_deg, v.home_lon_deg)
    fence = _fence_items(v.home_lat_deg, v.home_lon_deg)
    rally = [(6, 5100, 0.0, 0.0, 0.0, 0.0, v.home_lat_deg + 1e-4, v.home_lon_deg, 15.0)]
    for mission_type, items in ((0, mission), (FENCE, fence), (RALLY, rally)):
        assert ground.upload(items, mission_type) == M.MAV_MISSION_ACCEPTED
    for mission_type, items in ((0, mission), (FENCE, fence), (RALLY, rally)):
        got = ground.download(mission_type)
        assert got is not None and len(got) == len(items)
        for seq, (m, want) in enumerate(zip(got, items, strict=True)):
            assert m.seq == seq and m.command == want[1] and m.frame == want[0]
            assert m.mission_type == mission_type
            if want[0] != 2:
                assert m.x == round(want[6] * 1e7) and m.y == round(want[7] * 1e7)
                assert m.z == want[8]
    assert not v.fence.empty
    # clear one type, then all
    ground.send(ground.mav.mission_clear_all_encode(v.system_id, 1, RALLY))
    ack = ground.wait("MISSION_ACK")
    assert ack.type == M.MAV_MISSION_ACCEPTED and ack.mission_type == RALLY
    assert ground.download(RALLY) == [] and len(ground.download(0)) == len(mission)
    ground.send(ground.mav.mission_clear_all_encode(v.system_id, 1, 255))
    assert ground.wait("MISSION_ACK").type == M.MAV_MISSION_ACCEPTED
    assert ground.download(0) == [] and ground.download(FENCE) == []
    assert v.fence.empty and v.mission_items == []


def test_count_zero_clears_and_mission_current_reports_no_mission(ground: Ground) -> None:
    v = ground.vehicle
    assert ground.upload(square_items(v.home_lat_deg, v.home_lon_deg)) == 0
    cur = ground.wait("MISSION_CURRENT", lambda m: m.total == 6, timeout_s=2.0)
    assert cur.mission_state == M.MISSION_STATE_NOT_STARTED
    assert ground.upload([]) == M.MAV_MISSION_ACCEPTED
    cur = ground.wait("MISSION_CURRENT", lambda m: m.total == 65535, timeout_s=2.0)
    assert cur.mission_state == M.MISSION_STATE_NO_MISSION


def test_vehicle_re_requests_dropped_items(ground: Ground) -> None:
    v = ground.vehicle
    items = square_items(v.home_lat_deg, v.home_lon_deg)
    ground.send(ground.mav.mission_count_encode(v.system_id, 1, len(items), 0))
    answered_once: set[int] = set()
    requests: list[int] = []
    ack = None
    for _ in range(200):
        m = ground.wait_any(("MISSION_REQUEST_INT", "MISSION_ACK"), timeout_s=1.0)
        assert m is not None, "the vehicle stopped asking"
        if m.get_type() == "MISSION_ACK":
            ack = m
            break
        requests.append(m.seq)
        if m.seq in (2, 4) and m.seq not in answered_once:
            answered_once.add(m.seq)  # "lose" the first answer to this request
            continue
        ground.send(ground.item(m.seq, items[m.seq]))
    assert ack is not None and ack.type == M.MAV_MISSION_ACCEPTED
    assert requests.count(2) >= 2 and requests.count(4) >= 2
    assert len(v.mission_items) == len(items)


def test_duplicates_and_out_of_order_items_are_handled(ground: Ground) -> None:
    v = ground.vehicle
    items = square_items(v.home_lat_deg, v.home_lon_deg)
    ground.send(ground.mav.mission_count_encode(v.system_id, 1, len(items), 0))
    ground.send(ground.mav.mission_count_encode(v.system_id, 1, len(items), 0))  # repeated
    first = ground.wait("MISSION_REQUEST_INT")
    assert first.seq == 0
    ground.send(ground.item(0, items[0]))
    assert ground.wait("MISSION_REQUEST_INT", lambda m: m.seq == 1) is not None
    ground.send(ground.item(0, items[0]))  # a duplicate: ignored
    ground.send(ground.item(3, items[3]))  # ahead of time: dropped, 1 re-requested
    assert ground.wait("MISSION_REQUEST_INT", lambda m: m.seq == 1, timeout_s=0.2) is not None
    ground.inbox.clear()
    for seq in range(1, len(items)):
        ground.send(ground.item(seq, items[seq]))
        ground.send(ground.item(seq, items[seq]))  # every item twice
    ack = ground.wait("MISSION_ACK")
    assert ack is not None and ack.type == M.MAV_MISSION_ACCEPTED
    assert [it.seq for it in v.mission_items] == list(range(len(items)))
    # the final item again (the ground lost our ACK): the ACK is sent again
    ground.inbox.clear()
    ground.send(ground.item(len(items) - 1, items[-1]))
    assert ground.wait("MISSION_ACK", timeout_s=0.5).type == M.MAV_MISSION_ACCEPTED


def test_new_mission_replaces_the_old_only_when_complete(ground: Ground) -> None:
    v = ground.vehicle
    old = square_items(v.home_lat_deg, v.home_lon_deg, side_m=50.0)
    assert ground.upload(old) == 0
    old_plan = list(v.mission_items)
    new = square_items(v.home_lat_deg, v.home_lon_deg, side_m=80.0)
    ground.send(ground.mav.mission_count_encode(v.system_id, 1, len(new), 0))
    for seq in range(3):
        assert ground.wait("MISSION_REQUEST_INT", lambda m, s=seq: m.seq == s) is not None
        ground.send(ground.item(seq, new[seq]))
    # the ground goes silent: the vehicle re-requests, then gives up after 5 s
    ack = ground.wait("MISSION_ACK", timeout_s=8.0)
    assert ack is not None and ack.type == M.MAV_MISSION_OPERATION_CANCELLED
    assert v.mission_items == old_plan
    assert v.mission.rerequests >= 5


def test_bad_items_and_types_are_refused(ground: Ground) -> None:
    v = ground.vehicle
    # a fence vertex in a mission plan
    bad = [(5, 5001, 4.0, 0, 0, 0, v.home_lat_deg, v.home_lon_deg, 0.0)]
    assert ground.upload(bad, 0) == M.MAV_MISSION_UNSUPPORTED
    # an unknown mission type
    ground.send(ground.mav.mission_count_encode(v.system_id, 1, 1, 7))
    ack = ground.wait("MISSION_ACK")
    assert ack.type == M.MAV_MISSION_UNSUPPORTED and ack.mission_type == 7
    # latitude out of range
    far = [(6, 16, 0, 0, 0, math.nan, 95.0, 8.0, 10.0)]
    assert ground.upload(far, 0) == M.MAV_MISSION_INVALID_PARAM5_X
    assert v.mission_items == []


def test_set_current_by_message_and_command(ground: Ground) -> None:
    v = ground.vehicle
    assert ground.upload(square_items(v.home_lat_deg, v.home_lon_deg)) == 0
    ground.send(ground.mav.mission_set_current_encode(v.system_id, 1, 3))
    assert ground.wait("MISSION_CURRENT", lambda m: m.seq == 3, timeout_s=1.0) is not None
    assert ground.command(M.MAV_CMD_DO_SET_MISSION_CURRENT, 2) == M.MAV_RESULT_ACCEPTED
    assert v.mission_seq == 2
    assert ground.command(M.MAV_CMD_DO_SET_MISSION_CURRENT, 40) == M.MAV_RESULT_FAILED
    assert ground.wait("STATUSTEXT", timeout_s=0.5) is not None


def test_legacy_mission_request_is_answered_with_item_int(ground: Ground) -> None:
    v = ground.vehicle
    assert ground.upload(square_items(v.home_lat_deg, v.home_lon_deg)) == 0
    ground.send(ground.mav.mission_request_list_encode(v.system_id, 1, 0))
    assert ground.wait("MISSION_COUNT").count == 6
    ground.send(ground.mav.mission_request_encode(v.system_id, 1, 1, 0))
    item = ground.wait("MISSION_ITEM_INT")
    assert item.seq == 1 and item.command == 16


def test_a_second_partner_is_refused_while_a_transfer_runs(sim, ground: Ground) -> None:
    other = Ground(sim, system_id=246)
    try:
        v = ground.vehicle
        items = square_items(v.home_lat_deg, v.home_lon_deg)
        ground.send(ground.mav.mission_count_encode(v.system_id, 1, len(items), 0))
        assert ground.wait("MISSION_REQUEST_INT") is not None
        other.send(other.mav.mission_count_encode(v.system_id, 1, 2, 0))
        ack = other.wait("MISSION_ACK", lambda m: m.target_system == 246)
        assert ack is not None and ack.type == M.MAV_MISSION_DENIED
    finally:
        other.close()


def test_legacy_float_mission_items_are_accepted(ground: Ground) -> None:
    v = ground.vehicle
    items = square_items(v.home_lat_deg, v.home_lon_deg)
    ground.send(ground.mav.mission_count_encode(v.system_id, 1, len(items), 0))
    for seq in range(len(items)):
        req = ground.wait("MISSION_REQUEST_INT", lambda m, s=seq: m.seq == s)
        assert req is not None
        frame, command, p1, p2, p3, p4, lat, lon, z = items[seq]
        ground.send(
            ground.mav.mission_item_encode(
                v.system_id,
                1,
                seq,
                frame,
                command,
                int(seq == 0),
                1,
                p1,
                p2,
                p3,
                p4,
                lat,
                lon,
                z,
                0,
            )
        )
    assert ground.wait("MISSION_ACK").type == M.MAV_MISSION_ACCEPTED
    assert abs(v.mission_items[2].x - round(items[2][6] * 1e7)) <= 40  # float32 degrees: ~0.4 m


def test_qgc_style_items_with_non_int_frames_carry_degE7(ground: Ground) -> None:
    v = ground.vehicle
    items = [(3, 16, 0.0, 0.0, 0.0, math.nan, v.home_lat_deg + 1e-4, v.home_lon_deg, 15.0)]
    assert ground.upload(items) == M.MAV_MISSION_ACCEPTED
    e, n = v.local_of(v.mission_items[0].lat_deg, v.mission_items[0].lon_deg)
    assert abs(n - 11.1) < 0.2 and abs(e) < 0.1
    assert v.mission_items[0].alt_rel_m(v.home_alt_amsl_m) == 15.0


@settings(max_examples=20, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    drop=st.floats(0.0, 0.4),
    dup=st.floats(0.0, 0.5),
    hold_back=st.floats(0.0, 0.4),
    count=st.integers(1, 12),
)
def test_upload_over_a_hostile_link_is_all_or_nothing(
    seed: int, drop: float, dup: float, hold_back: float, count: int
) -> None:
    """Whatever is lost, duplicated or reordered, the vehicle ends with the whole new plan
    (ACK accepted) or keeps the whole old one."""
    rng = random.Random(seed)
    sim = make_sim()
    g = Ground(sim)
    try:
        v = g.vehicle
        old = square_items(v.home_lat_deg, v.home_lon_deg, side_m=30.0)
        assert g.upload(old) == M.MAV_MISSION_ACCEPTED
        old_plan = list(v.mission_items)
        new = [
            (6, 16, 0.0, 1.0, 0.0, math.nan, v.home_lat_deg + i * 1e-5, v.home_lon_deg, 10.0 + i)
            for i in range(count)
        ]
        held: list = []

        def lossy_send(msg) -> None:
            if rng.random() < drop:
                return
            if rng.random() < hold_back:
                held.append(msg)  # delivered later, out of order
                return
            g.send(msg)
            if rng.random() < dup:
                g.send(msg)
            if held and rng.random() < 0.5:
                g.send(held.pop(rng.randrange(len(held))))

        lossy_send(g.mav.mission_count_encode(v.system_id, 1, count, 0))
        ack = None
        for _ in range(400):
            m = g.wait_any(("MISSION_REQUEST_INT", "MISSION_ACK"), timeout_s=1.0)
            if m is None:  # like a real ground: start again after a silence
                lossy_send(g.mav.mission_count_encode(v.system_id, 1, count, 0))
                continue
            if m.get_type() == "MISSION_ACK":
                ack = m
                break
            lossy_send(g.item(m.seq, new[m.seq]))
        g.run_for(6.0)  # let any half-finished transfer time out
        if ack is not None and ack.type == M.MAV_MISSION_ACCEPTED:
            assert [(it.seq, it.z) for it in v.mission_items] == [
                (i, 10.0 + i) for i in range(count)
            ]
        else:
            assert v.mission_items == old_plan
        assert not v.mission.busy
    finally:
        g.close()
        sim.stop()
