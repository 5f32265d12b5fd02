"""OBSTACLE_DISTANCE on the ground: decoding, sectors to cells on a rotated grid, from the sim."""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as pym

from sim import PortPlan, SimConfig
from sim.vehicle import Vehicle
from sim.world import World
from uavcover.geo import GridFrame, LocalFrame
from uavcover.link.obstacles import ObstacleMap, decode
from uavcover.link.telemetry import VehicleState

ORIGIN = (47.3977, 8.5456)


def _wire(distances_cm: list[int], frame: int, offset: float = 0.0, max_cm: int = 5000):
    """An OBSTACLE_DISTANCE packed and parsed by pymavlink's own definition."""
    mav = pym.MAVLink(None, 1, 1)
    msg = mav.obstacle_distance_encode(
        123, pym.MAV_DISTANCE_SENSOR_LASER, distances_cm, 5, 10, max_cm, 5.0, offset, frame
    )
    return pym.MAVLink(None).decode(bytearray(msg.pack(mav)))


def test_decode_against_pymavlinks_definition() -> None:
    d = [5001] * 72  # max + 1: nothing there
    d[0], d[18], d[40] = 2000, 1234, 65535  # front 20 m, right 12.34 m, 40 not measured
    d[50] = 5  # below min_distance (10 cm): not a measurement
    msg = _wire(d, pym.MAV_FRAME_BODY_FRD)
    scan = decode(msg, *ORIGIN, 60.0, heading_deg=90.0)  # facing east
    assert scan is not None and scan.half_width_deg == 2.5 and scan.max_range_m == 50.0
    assert len(scan.bearings_deg) == 70  # 40 and 50 dropped
    by_bearing = dict(zip(np.round(scan.bearings_deg, 6), scan.ranges_m, strict=True))
    assert by_bearing[90.0] == 20.0  # the front is east
    assert by_bearing[180.0] == pytest.approx(12.34)  # the right is south
    assert math.isinf(by_bearing[0.0]) and scan.echoes == 2
    # north-aligned frames ignore the heading; angle_offset shifts sector 0
    north = decode(_wire(d, pym.MAV_FRAME_LOCAL_NED, offset=10.0), *ORIGIN, 60.0, math.nan)
    assert north is not None
    by_bearing = dict(zip(np.round(north.bearings_deg, 6), north.ranges_m, strict=True))
    assert by_bearing[10.0] == 20.0 and by_bearing[100.0] == pytest.approx(12.34)
    # a body-frame scan without a heading, or a frame we cannot place, is not used
    assert decode(msg, *ORIGIN, 60.0, math.nan) is None
    assert decode(_wire(d, pym.MAV_FRAME_BODY_NED), *ORIGIN, 60.0, 0.0) is None


@pytest.mark.parametrize("grid_heading", [0.0, 30.0, -25.78])
def test_sectors_land_on_the_right_cells_of_a_rotated_grid(grid_heading: float) -> None:
    frame = LocalFrame(*ORIGIN)
    grid = GridFrame(frame, -100.0, 100.0, 20.0, grid_heading, 10, 10)
    e, n = grid.grid_to_local(5.5, 5.5)  # the vehicle over the centre of cell (5, 5)
    lat, lon = (float(x) for x in frame.to_geo(e, n))
    vehicle_heading = 100.0
    # grid "up" (row - 1) is bearing grid_heading; "right" (col + 1) is grid_heading + 90
    cases = {
        grid_heading: (15.0, (4, 5)),
        grid_heading + 90.0: (15.0, (5, 6)),
        grid_heading + 45.0: (20.0 * math.sqrt(2) - 6.0, (4, 6)),
        grid_heading + 180.0: (35.0, (7, 5)),  # two cells down
    }
    for bearing, (range_m, cell) in cases.items():
        d = [5001] * 72
        sector = round(((bearing - vehicle_heading) % 360.0) / 5.0) % 72
        d[sector] = round(range_m * 100)
        # the sector must point where we said (the test's own geometry is exact)
        assert ((vehicle_heading + 5 * sector) - bearing) % 360.0 == pytest.approx(0.0, abs=2.5)
        scan = decode(_wire(d, pym.MAV_FRAME_BODY_FRD), lat, lon, 60.0, vehicle_heading)
        om = ObstacleMap(grid)
        new = om.add(scan)
        assert cell in new, (bearing, new)
        assert all(abs(r - cell[0]) <= 1 and abs(c - cell[1]) <= 1 for r, c in new)
        assert om.blocked.sum() == len(new) and not om.blocked[5, 5]


def test_echoes_off_the_grid_block_nothing() -> None:
    frame = LocalFrame(*ORIGIN)
    grid = GridFrame(frame, 0.0, 0.0, 20.0, 0.0, 2, 2)
    d = [5001] * 72
    d[0] = 3000  # 30 m north of the origin: above row 0 (the grid lies south-east)
    scan = decode(_wire(d, pym.MAV_FRAME_GLOBAL), *ORIGIN, 60.0, math.nan)
    om = ObstacleMap(grid)
    assert om.add(scan) == [] and not om.blocked.any()
    assert len(om.points_local) == 1  # the echo is still remembered


def test_the_ground_maps_what_the_simulator_senses() -> None:
    """The sim's sensor, the wire, VehicleState and ObstacleMap together: every cell the
    map blocks touches the building's footprint, and the footprint's cells facing the
    vehicle are blocked; the ground knows nothing but the messages."""
    frame = LocalFrame(*ORIGIN)
    # a 70 m block 30..52 m north, -12..18 m east of the vehicle's home
    ring = np.array([(-12, 30), (18, 30), (18, 52), (-12, 52), (-12, 30)], float)
    lat, lon = frame.to_geo(ring[:, 0], ring[:, 1])
    doc = {
        "type": "FeatureCollection",
        "features": [
            {
                "type": "Feature",
                "properties": {"height_m": 70},
                "geometry": {
                    "type": "Polygon",
                    "coordinates": [[[float(b), float(a)] for a, b in zip(lat, lon, strict=True)]],
                },
            }
        ],
    }
    world = World.from_geojson(json.loads(json.dumps(doc)))
    cfg = SimConfig(lockstep=True, ports=PortPlan.ephemeral(), world=world, home_lat_deg=ORIGIN[0],
                    home_lon_deg=ORIGIN[1], obstacle_range_m=50.0)  # fmt: skip
    grid = GridFrame(frame, -100.0, 100.0, 20.0, 17.0, 10, 10)
    om = ObstacleMap(grid)
    state = VehicleState(1)
    parser = pym.MAVLink(None)
    v = Vehicle(0, cfg)  # the vehicle alone, no sockets: its outbox is the wire
    v.body.alt_m, v.body.yaw_rad = 60.0, math.radians(37.0)  # hovering, turned
    v.body.on_ground = False
    for k in range(1, 41):
        v.step(0.05, 0.05 * k, 0.05 * k)
        for buf in v.outbox:
            for m in parser.parse_buffer(buf) or []:
                state.update(m, 0.0)
        v.outbox.clear()
        for scan in state.take_scans():
            om.add(scan)
    assert state.scans_unplaced == 0 and om.scans >= 8
    footprint = Polygon(ring)
    blocked = np.argwhere(om.blocked)
    assert len(blocked) >= 3
    for r, c in blocked:
        corners = np.array([(r, c), (r, c + 1), (r + 1, c + 1), (r + 1, c)], float)
        e, n = grid.grid_to_local(corners[:, 0], corners[:, 1])
        cell = Polygon(np.stack([e, n], axis=1))
        # within the sector's width (50 m x tan 2.5 deg = 2.2 m) of the footprint
        assert cell.distance(footprint) < 2.5, (r, c)
    # the south face (the side the vehicle sees) lies in blocked cells
    face = shapely.LineString([(-12, 30.2), (18, 30.2)])
    for t in np.linspace(0.05, 0.95, 10):
        p = face.interpolate(t, normalized=True)
        row, col = grid.local_to_grid(p.x, p.y)
        assert om.blocked[math.floor(row), math.floor(col)], (p.x, p.y)
