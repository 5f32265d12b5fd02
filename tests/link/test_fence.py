"""The mission's geofence over the mission protocol (MAV_MISSION_TYPE_FENCE), against the sim."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from sim import PortPlan, SimConfig, Simulator
from uavcover.errors import LinkError
from uavcover.link import commands as cmd
from uavcover.link import connect
from uavcover.link import mission as mc
from uavcover.mission import load_mission
from uavcover.mission.fence import fence_items, mission_fence

TINY = Path(__file__).resolve().parents[1] / "fly" / "tiny.yaml"


def test_fence_upload_verify_and_the_autopilot_enforces_it():
    mission = load_mission(TINY)
    fence = mission_fence(mission.area, mission.no_fly, [mission.home], margin_m=20.0)
    items = fence_items(fence)
    cfg = SimConfig(ports=PortPlan.ephemeral(), speedup=20.0, home_lat_deg=mission.home[0],
                    home_lon_deg=mission.home[1])  # fmt: skip
    with Simulator(cfg) as sim, connect(sim.endpoints[0].url) as link:
        link.discover(system_ids=[1], timeout_s=3)
        assert mc.upload_fence_verified(link, 1, items) == 0
        # what the vehicle stores is the fence, apart from its mission (still empty)
        assert mc.differences(items, mc.download(link, 1, mc.FENCE)) == []
        assert mc.download(link, 1, mc.MISSION) == []
        v = sim.vehicles[0]
        with sim.lock:
            assert len(v.fence.inclusion_polygons) == 1 and v.fence.contains(0.0, 0.0)
            outside = v.local_of(mission.home[0] - 0.001, mission.home[1])  # 111 m south
            assert not v.fence.contains(*outside)
        # verification compares what came back: a vertex moved is a mismatch
        moved = [dataclasses.replace(items[0], x=items[0].x + 100), *items[1:]]
        with pytest.raises(LinkError, match="MISMATCH"):
            mc.verify(link, 1, moved, mission_type=mc.FENCE)
        # and a vehicle outside the fence is refused arming, as PX4 refuses it
        with sim.lock:
            v.body.north_m = outside[1]
        with pytest.raises(LinkError, match="outside geofence"):
            cmd.arm(link, 1)
