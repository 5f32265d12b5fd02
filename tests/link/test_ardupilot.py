"""ArduPilot's mission conventions on the ground: home at seq 0, verify without it, seq 1
current, AUTO + MISSION_START, RTL mode; against the simulator's ArduCopter personality."""

from __future__ import annotations

import math
import time

import pytest

from sim import PortPlan, SimConfig, Simulator
from uavcover.link import MissionTransferError, connect
from uavcover.link import commands as cmd
from uavcover.link import mission as mc
from uavcover.link.mav import mavlink
from uavcover.mission.items import MissionItem

M = mavlink
AP, PX4 = M.MAV_AUTOPILOT_ARDUPILOTMEGA, M.MAV_AUTOPILOT_PX4
HOME = (47.3977, 8.5456, 488.0)


def _plan(lat: float = HOME[0], lon: float = HOME[1], n: int = 5) -> list[MissionItem]:
    """Takeoff, n-2 waypoints north, RTL: seq 0..n-1 with seq 0 current, as build_items."""
    out = [MissionItem(0, 6, 22, 1, 1, 0, 0, 0, math.nan, round(lat * 1e7), round(lon * 1e7), 20)]
    for k in range(1, n - 1):
        x = round((lat + k * 2e-4) * 1e7)
        out.append(MissionItem(k, 6, 16, 0, 1, 0, 2.0, 0, math.nan, x, round(lon * 1e7), 20))
    out.append(MissionItem(n - 1, 2, 20, 0, 1, 0, 0, 0, 0, 0, 0, 0))
    return out


def test_for_ardupilot_puts_a_home_placeholder_at_seq0() -> None:
    plan = _plan()
    wire = mc.for_autopilot(plan, AP, HOME)
    assert len(wire) == len(plan) + 1
    home = wire[0]
    assert (home.seq, home.frame, home.command, home.current) == (0, 5, 16, 1)
    assert (home.x, home.y, home.z) == (473977000, 85456000, 488.0)
    assert [it.seq for it in wire] == list(range(len(wire)))
    assert [it.current for it in wire[1:]] == [0] * len(plan)
    for a, b in zip(plan, wire[1:], strict=True):  # the plan itself, untouched but renumbered
        assert (a.command, a.frame, a.x, a.y, a.z, a.param2) == (
            b.command, b.frame, b.x, b.y, b.z, b.param2,
        )  # fmt: skip
    assert mc.first_seq(AP) == 1 and mc.home_at_seq0(AP)


def test_for_px4_and_others_is_the_plan() -> None:
    plan = _plan()
    for autopilot in (PX4, M.MAV_AUTOPILOT_GENERIC):
        assert mc.for_autopilot(plan, autopilot, HOME) == plan
        assert mc.first_seq(autopilot) == 0 and not mc.home_at_seq0(autopilot)
    assert mc.for_autopilot([], AP, HOME) == []  # an empty upload still clears


def test_differences_can_skip_home() -> None:
    wire = mc.for_autopilot(_plan(), AP, HOME)
    stored = list(wire)
    stored[0] = MissionItem(0, 0, 16, 0, 1, 0, 0, 0, 0, 473977420, 85455940, 491.5)  # rewritten
    assert mc.differences(wire, stored, skip_home=True) == []
    diffs = mc.differences(wire, stored)
    assert diffs and all(d.startswith("item 0 ") for d in diffs)
    stored[2] = MissionItem(2, 6, 16, 0, 1, 0, 2.0, 0, math.nan, 1, 2, 20)
    assert [d.split(":")[0] for d in mc.differences(wire, stored, skip_home=True)] == [
        "item 2 x",
        "item 2 y",
    ]
    assert mc.differences(wire, stored[:-1], skip_home=True) == [
        f"{len(wire) - 1} items stored, {len(wire)} sent"
    ]


def test_compact_comparison_accepts_what_arducopter_stores_back() -> None:
    """AP_Mission keeps a compact item: frame 6 comes back as 3, a waypoint's radius and
    NaN yaw as 0. Compared strictly that is a mismatch; compactly it is the same plan."""
    wire = mc.for_autopilot(_plan(), AP, HOME)
    stored = [wire[0]] + [
        MissionItem(
            it.seq,
            {6: 3, 5: 0}.get(it.frame, it.frame),
            it.command,
            it.current,
            it.autocontinue,
            it.param1,
            0.0,
            0.0,
            0.0,
            it.x,
            it.y,
            it.z,
        )
        for it in wire[1:]
    ]
    assert mc.differences(wire, stored, skip_home=True)  # strict: frames and params differ
    assert mc.differences(wire, stored, skip_home=True, compact=True) == []
    moved = list(stored)
    moved[2] = MissionItem(2, 3, 16, 0, 1, 5.0, 0, 0, 0, moved[2].x, moved[2].y, 35.0)
    assert [d.split(":")[0] for d in mc.differences(wire, moved, True, compact=True)] == [
        "item 2 param1",
        "item 2 z",
    ]
    frame = list(stored)
    frame[1] = MissionItem(1, 10, 22, 0, 1, 0, 0, 0, 0, frame[1].x, frame[1].y, 20)
    assert mc.differences(wire, frame, True, compact=True) == ["item 1 frame: sent 6, stored 10"]


@pytest.fixture
def ap_sim():
    config = SimConfig(autopilot="ardupilot", speedup=20.0, ports=PortPlan.ephemeral())
    s = Simulator(config).start()
    yield s
    s.stop()


def test_upload_verify_and_fly_on_ardupilot(ap_sim) -> None:
    with connect(ap_sim.endpoints[0].url) as link:
        st = link.discover(system_ids=[1], timeout_s=3)[1]
        assert st.autopilot == AP and st.mode == "HOLD"  # LOITER
        v = ap_sim.vehicles[0]
        deadline = time.monotonic() + 3  # the first position may come after the heartbeat
        while st.fix is None and time.monotonic() < deadline:
            time.sleep(0.02)
        plan = _plan(st.fix.lat_deg, st.fix.lon_deg)
        wire = mc.for_autopilot(plan, st.autopilot, (10.0, 20.0, 0.0))  # a wrong home
        mc.upload_verified(link, 1, wire, skip_home=True)
        with pytest.raises(MissionTransferError, match="item 0"):
            mc.verify(link, 1, wire)  # seq 0 holds the vehicle's home now, not ours
        stored = mc.download(link, 1)
        assert (stored[0].x, stored[0].y) == (
            round(v.home_lat_deg * 1e7),
            round(v.home_lon_deg * 1e7),
        )
        mc.set_current(link, 1, mc.first_seq(st.autopilot))
        cmd.arm_for_flight(link, 1)  # GUIDED, then arm
        cmd.start_mission(link, 1)  # AUTO + MISSION_START
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and not (v.mission_complete and not st.armed):
            time.sleep(0.05)
        assert v.reached == list(range(1, len(wire)))
        assert st.last_reached == len(wire) - 1 and st.mission_seq == len(wire) - 1
        assert st.mission_total == len(plan)  # ArduPilot's total leaves home out


def test_rtl_and_land_are_modes_on_ardupilot(ap_sim) -> None:
    with connect(ap_sim.endpoints[0].url) as link:
        st = link.discover(system_ids=[1], timeout_s=3)[1]
        v = ap_sim.vehicles[0]
        cmd.arm_for_flight(link, 1)
        cmd.takeoff(link, 1, 10.0)  # GUIDED + NAV_TAKEOFF (param 7 above home)
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and (st.fix is None or st.fix.alt_rel_m < 9.5):
            time.sleep(0.05)
        assert st.fix.alt_rel_m >= 9.5 and st.mode == "OFFBOARD"  # GUIDED
        cmd.land(link, 1)
        assert v.custom_mode == 9
        cmd.rtl(link, 1)
        assert v.custom_mode == 6
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and st.armed:
            time.sleep(0.05)
        assert not st.armed and v.body.on_ground
