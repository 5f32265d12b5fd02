"""The world the planner does not know: world files, OBSTACLE_DISTANCE, crashes, fence actions."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as pym
from sim_ground import Ground, make_sim

from sim.mav import mavlink
from sim.modes import Mode
from sim.params import to_wire
from sim.world import SECTORS, World, WorldError
from uavcover.geo import LocalFrame

M = mavlink
ROOT = Path(__file__).resolve().parents[2]
HOME = (47.397742, 8.545594)


def _square(frame: LocalFrame, e0: float, n0: float, e1: float, n1: float) -> list[list[float]]:
    e = np.array([e0, e1, e1, e0, e0])
    n = np.array([n0, n0, n1, n1, n0])
    lat, lon = frame.to_geo(e, n)
    return [[float(b), float(a)] for a, b in zip(lat, lon, strict=True)]


def _world(*boxes: tuple[float, float, float, float, float], holes=None) -> World:
    """Boxes (e0, n0, e1, n1, height_m) in metres around HOME."""
    frame = LocalFrame(*HOME)
    feats = [
        {
            "type": "Feature",
            "properties": {"height_m": h},
            "geometry": {"type": "Polygon", "coordinates": [_square(frame, e0, n0, e1, n1)]},
        }
        for e0, n0, e1, n1, h in boxes
    ]
    return World.from_geojson({"type": "FeatureCollection", "features": feats})


def test_the_shipped_world_has_tall_obstacles_and_a_low_building() -> None:
    w = World.load(ROOT / "missions" / "worlds" / "example-world.geojson")
    assert len(w.obstacles_at(60.0)) >= 4  # missions/example.yaml flies at 60 m
    assert any(b.height_m < 60.0 for b in w.buildings)
    # OSM-style heights: "75 m", "62" and building:levels are read as they come
    assert sorted(b.height_m for b in w.buildings) == [21.0, 62.0, 70.0, 75.0, 85.0, 90.0]


@pytest.mark.parametrize(
    ("doc", "says"),
    [
        ("[1, 2", "not JSON"),
        ({"type": "Feature"}, "FeatureCollection"),
        ({"type": "FeatureCollection", "features": [{"type": "Feature"}]}, "geometry"),
        (
            {
                "type": "FeatureCollection",
                "features": [
                    {
                        "type": "Feature",
                        "properties": {},
                        "geometry": {
                            "type": "Polygon",
                            "coordinates": [[[8, 47], [8.1, 47], [8, 47.1]]],
                        },
                    }
                ],
            },
            "no height",
        ),
        (
            {
                "type": "FeatureCollection",
                "features": [
                    {
                        "type": "Feature",
                        "properties": {"height_m": -3},
                        "geometry": {
                            "type": "Polygon",
                            "coordinates": [[[8, 47], [8.1, 47], [8, 47.1]]],
                        },
                    }
                ],
            },
            "height_m -3",
        ),
        (
            {
                "type": "FeatureCollection",
                "features": [
                    {
                        "type": "Feature",
                        "properties": {"height": "tall"},
                        "geometry": {
                            "type": "Polygon",
                            "coordinates": [[[8, 47], [8.1, 47], [8, 47.1]]],
                        },
                    }
                ],
            },
            "height 'tall'",
        ),
        (
            {
                "type": "FeatureCollection",
                "features": [
                    {
                        "type": "Feature",
                        "properties": {"height_m": 9},
                        "geometry": {
                            "type": "Polygon",
                            "coordinates": [[[47, 200], [47, 8], [47.1, 8]]],
                        },
                    }
                ],
            },
            "out of range",
        ),
        (
            {
                "type": "FeatureCollection",
                "features": [
                    {
                        "type": "Feature",
                        "properties": {"height_m": 9},
                        "geometry": {"type": "GeometryCollection", "geometries": []},
                    }
                ],
            },
            "not a Polygon",
        ),
    ],
)
def test_bad_world_files_are_one_line_errors(tmp_path: Path, doc, says: str) -> None:
    f = tmp_path / "w.geojson"
    f.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    with pytest.raises(WorldError) as err:
        World.load(f)
    assert says in str(err.value) and "\n" not in str(err.value)
    assert str(f) in str(err.value)


def test_points_are_skipped_and_holes_are_free() -> None:
    frame = LocalFrame(*HOME)
    doc = {
        "type": "FeatureCollection",
        "features": [
            {
                "type": "Feature",
                "properties": {},
                "geometry": {"type": "Point", "coordinates": [8, 47]},
            },
            {
                "type": "Feature",
                "properties": {"height": 80},
                "geometry": {
                    "type": "MultiPolygon",
                    "coordinates": [
                        [_square(frame, 0, 100, 60, 160), _square(frame, 20, 120, 40, 140)[::-1]]
                    ],
                },
            },
        ],
    }
    local = World.from_geojson(doc).local(frame)
    assert local.blocks(10.0, 110.0, 60.0)  # in the walls
    assert not local.blocks(30.0, 130.0, 60.0)  # in the courtyard
    assert not local.blocks(10.0, 110.0, 81.0)  # above the roof
    assert not local.blocks(-5.0, 110.0, 60.0)


def test_ranges_are_per_sector_in_the_body_frame() -> None:
    local = _world((-10, 20, 10, 40, 70)).local(LocalFrame(*HOME))
    r = local.ranges(0.0, 0.0, 60.0, 0.0, 50.0)
    assert r.shape == (SECTORS,)
    assert r[0] == pytest.approx(20.0, abs=1e-6)  # dead ahead (north)
    assert math.isinf(r[18]) and math.isinf(r[36])  # east and behind: nothing
    # facing east, the obstacle is to the left: sector 270 deg / 5 = 54
    r = local.ranges(0.0, 0.0, 60.0, math.pi / 2, 50.0)
    assert int(np.argmin(r)) == 54 and r.min() == pytest.approx(20.0, abs=1e-6)
    assert np.isinf(local.ranges(0.0, 0.0, 71.0, 0.0, 50.0)).all()  # flying above it
    assert np.isinf(local.ranges(0.0, 0.0, 60.0, 0.0, 15.0)).all()  # out of range


def _takeoff(g: Ground, alt_m: float) -> None:
    v = g.vehicle
    g.command(
        M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, v.home_alt_amsl_m + alt_m
    )
    g.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    assert g.run_until(lambda: v.mode == Mode.HOLD and v.body.alt_m > alt_m - 1.0, 60.0)


def _reposition(g: Ground, east_m: float, north_m: float, alt_m: float) -> None:
    v = g.vehicle
    lat, lon = (float(x) for x in v.frame.to_geo(east_m, north_m))
    result = g.command(
        M.MAV_CMD_DO_REPOSITION, -1, 1, 0, math.nan, lat, lon, v.home_alt_amsl_m + alt_m
    )
    assert result == M.MAV_RESULT_ACCEPTED


def test_obstacle_distance_on_the_wire_decodes_with_pymavlink() -> None:
    # a 70 m block 30..50 m north of home; the vehicle holds at 20 m altitude over home
    sim = make_sim(world=_world((-10, 30, 10, 50, 70)), obstacle_range_m=40.0)
    g = Ground(sim)
    try:
        _takeoff(g, 20.0)
        g.inbox.clear()
        # the ground may stop ATTITUDE (uavcover's does); the sensor keeps reporting
        g.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, -1)
        g.inbox.clear()
        pos = g.wait("GLOBAL_POSITION_INT", timeout_s=2.0)
        msg = g.wait("OBSTACLE_DISTANCE", timeout_s=2.0)
        assert pos is not None and msg is not None
        # the bytes pymavlink's own definition decodes
        raw = pym.MAVLink(None).decode(bytearray(msg.get_msgbuf()))
        assert raw.get_type() == "OBSTACLE_DISTANCE"
        assert raw.frame == pym.MAV_FRAME_BODY_FRD and raw.increment_f == 5.0
        assert raw.max_distance == 4000 and len(raw.distances) == SECTORS
        hdg_deg = pos.hdg / 100.0  # the vehicle's heading in the same tick
        north_sector = round(-hdg_deg / 5.0) % SECTORS
        assert raw.distances[north_sector] == pytest.approx(3000, abs=40)
        south_sector = (north_sector + 36) % SECTORS
        assert raw.distances[south_sector] == raw.max_distance + 1  # nothing there
        # and the rate: 5 Hz of simulated time
        g.inbox.clear()
        g.run_for(0.0)
        n = 0
        for _ in range(40):
            g.sim.advance(0.05)
            g.pump()
        n = sum(1 for m in g.inbox if m.get_type() == "OBSTACLE_DISTANCE")
        assert 9 <= n <= 11
    finally:
        g.close()
        sim.stop()


def test_no_world_no_sensor() -> None:
    sim = make_sim()
    g = Ground(sim)
    try:
        g.heartbeat()
        assert g.wait("OBSTACLE_DISTANCE", timeout_s=2.0) is None
    finally:
        g.close()
        sim.stop()


def test_a_vehicle_that_flies_into_an_obstacle_crashes_and_goes_silent() -> None:
    # tall block 40..60 m east of home; a low one (15 m) 5..25 m north, flown over
    sim = make_sim(world=_world((40, -10, 60, 10, 80), (-10, 5, 10, 25, 15)))
    g = Ground(sim)
    try:
        v = g.vehicle
        _takeoff(g, 20.0)
        _reposition(g, 0.0, 30.0, 20.0)  # over the low building: nothing happens
        assert g.run_until(lambda: abs(v.body.north_m - 30.0) < 1.0, 60.0)
        assert v.alive
        _reposition(g, 100.0, -30.0, 20.0)  # straight through the tall one
        assert g.run_until(lambda: not v.alive, 60.0)
        assert v.lost_reason == "collision with an obstacle at 20 m"
        assert 39.0 <= v.body.east_m <= 41.0  # stopped at the wall
        g.inbox.clear()
        assert g.wait("HEARTBEAT", timeout_s=5.0) is None  # and silent
    finally:
        g.close()
        sim.stop()


@pytest.mark.parametrize(
    ("action", "mode", "says"),
    [(2, Mode.HOLD, "holding"), (3, Mode.RTL, "returning"), (5, Mode.LAND, "landing")],
)
def test_fence_breach_takes_the_configured_action(action: int, mode: Mode, says: str) -> None:
    sim = make_sim()
    g = Ground(sim)
    try:
        v = g.vehicle
        g.send(g.mav.param_set_encode(1, 1, b"GF_ACTION", to_wire(action, 6), 6))  # int32
        g.run_for(0.5)
        lat, lon = v.home_lat_deg, v.home_lon_deg
        d = 50.0 / 111_320.0
        dl = d / math.cos(math.radians(lat))
        fence = [
            (5, 5001, 4.0, 0, 0, 0, lat + a, lon + b, 0.0)
            for a, b in [(-d, -dl), (d, -dl), (d, dl), (-d, dl)]
        ]
        assert g.upload(fence, 1) == 0
        stored = g.download(1)
        assert stored is not None and len(stored) == 4
        _takeoff(g, 10.0)
        _reposition(g, 120.0, 0.0, 10.0)
        msg = g.wait("STATUSTEXT", lambda m: "Geofence" in m.text, timeout_s=60.0)
        assert msg is not None and says in msg.text
        assert v.mode == mode and "fence" in v.failsafe_latched
        assert 50.0 <= v.body.east_m < 60.0  # acted at the fence (50 m), plus braking
        if action == 2:
            g.run_for(10.0)
            assert v.mode == Mode.HOLD and v.body.east_m < 60.0  # holds there
    finally:
        g.close()
        sim.stop()


@pytest.mark.parametrize(("cell_m", "range_m"), [(20.0, 50.0), (40.0, 100.0), (60.0, 150.0)])
def test_the_flights_sensor_reaches_every_cell_a_vehicle_could_move_to_next(cell_m, range_m):
    # fly --sim --world: by default the sensor sees past the neighbour cells' far corners
    # (a diagonal neighbour's far corner is 1.5 cells across, 2.12 cells away from the
    # centre), so a vehicle knows every cell it may step into before it moves
    from sim.launch import flight_sim_config

    world = ROOT / "missions" / "worlds" / "example-world.geojson"
    cfg = flight_sim_config(1, *HOME, 20.0, world=str(world), cell_m=cell_m)
    assert cfg.obstacle_range_m == range_m >= math.hypot(1.5, 1.5) * cell_m
    assert flight_sim_config(1, *HOME, 20.0, world=str(world), cell_m=cell_m,
                             obstacle_range_m=30.0).obstacle_range_m == 30.0  # fmt: skip
    with pytest.raises(ValueError, match="--obstacle-range: the distance sensor comes with a"):
        flight_sim_config(1, *HOME, 20.0, obstacle_range_m=30.0)
