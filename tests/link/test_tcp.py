"""`connect("tcp:HOST:PORT")` against the simulator's TCP port (SITL's tcp:5760 style)."""

from __future__ import annotations

import dataclasses
import math
import time

from sim import PortPlan, SimConfig, Simulator
from uavcover.link import commands as cmd
from uavcover.link import connect
from uavcover.link import mission as mc
from uavcover.mission.items import MissionItem


def _mission(lat: float, lon: float, alt_m: float = 15.0) -> list[MissionItem]:
    """Takeoff, two waypoints 20 m apart, RTL."""
    e7 = round(lat * 1e7), round(lon * 1e7)
    north = round((lat + 20 / 111_320) * 1e7)
    return [
        MissionItem(0, 6, 22, 1, 1, 0, 0, 0, math.nan, *e7, alt_m),
        MissionItem(1, 6, 16, 0, 1, 0, 2.0, 0, math.nan, north, e7[1], alt_m),
        MissionItem(2, 6, 16, 0, 1, 0, 2.0, 0, math.nan, *e7, alt_m),
        MissionItem(3, 2, 20, 0, 1, 0, 0, 0, 0, 0, 0, 0),
    ]


def test_upload_verify_arm_take_off_and_fly_over_tcp() -> None:
    ports = dataclasses.replace(PortPlan.ephemeral(), tcp_base=0)
    with Simulator(SimConfig(speedup=20.0, ports=ports)) as sim:
        url = sim.endpoints[0].tcp_url
        assert url is not None and url.startswith("tcp:127.0.0.1:")
        v = sim.vehicles[0]
        with connect(url) as link:
            st = link.discover(system_ids=[1], timeout_s=3)[1]
            deadline = time.monotonic() + 3
            while st.fix is None and time.monotonic() < deadline:
                time.sleep(0.02)
            items = _mission(st.fix.lat_deg, st.fix.lon_deg)
            mc.upload_verified(link, 1, items)
            mc.set_current(link, 1, 0)
            cmd.arm(link, 1)
            cmd.start_mission(link, 1)
            highest = 0.0
            deadline = time.monotonic() + 15
            # the landed state (EXTENDED_SYS_STATE) comes at its own rate, after the
            # disarmed heartbeat: wait for both
            while time.monotonic() < deadline and not (
                v.mission_complete and not st.armed and st.on_ground
            ):
                highest = max(highest, st.fix.alt_rel_m)
                time.sleep(0.02)
            assert highest > 14.0  # it took off, as the ground saw over TCP
            assert v.reached == [0, 1, 2, 3] and not st.armed and st.on_ground
            assert st.link_quality == 1.0  # a byte stream loses nothing
        assert not v.codec.counters.bad_data
