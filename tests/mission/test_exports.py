"""Cells -> mission items -> files: merging, .waypoints via pymavlink, .plan round trip, GeoJSON."""

from __future__ import annotations

import itertools
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest
import shapely
from shapely.geometry import Point, Polygon

from uavcover.errors import MissionError
from uavcover.mission import load_mission, parse_mission
from uavcover.mission.exports import geojson_collection, plan_document, read_plan, waypoints_text
from uavcover.mission.items import (
    MAV_CMD_DO_CHANGE_SPEED,
    MAV_CMD_NAV_RETURN_TO_LAUNCH,
    MAV_CMD_NAV_TAKEOFF,
    MAV_CMD_NAV_WAYPOINT,
    MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    VehicleMission,
    build_items,
    corner_cells,
)
from uavcover.mission.safety import check_missions
from uavcover.mission.site import build_site

os.environ["MAVLINK20"] = "1"
from pymavlink import mavwp


def test_straight_runs_merge_into_single_legs():
    path = np.array([[0, 0], [0, 1], [0, 2], [1, 3], [2, 4], [2, 3], [2, 2]])
    assert corner_cells(path).tolist() == [[0, 0], [0, 2], [2, 4], [2, 2]]
    assert corner_cells(path[:1]).tolist() == [[0, 0]]


@pytest.fixture
def small(small_text):
    mission = parse_mission(small_text)
    site = build_site(mission)
    return mission, site


def _serpentine(site, start):
    """A boustrophedon over the free cells of the rows near start (a hand-made path)."""
    free = site.area & ~site.obstacles
    r = int(start[0])
    row = np.flatnonzero(free[r])
    return np.array([[r, c] for c in range(int(start[1]), row.max() + 1)])


def _missions(mission, site):
    out = []
    for i, v in enumerate(mission.team):
        path = _serpentine(site, site.starts[i])
        items, cells = build_items(path, site.grid, v.launch, mission.altitude_m, mission.speed_m_s)
        out.append(VehicleMission(v.id, i + 1, items, cells, v.launch))
    return out


def test_items_have_the_mission_shape(small):
    mission, site = small
    m = _missions(mission, site)[0]
    cmds = [it.command for it in m.items]
    assert cmds[0] == MAV_CMD_NAV_TAKEOFF and cmds[1] == MAV_CMD_DO_CHANGE_SPEED
    assert cmds[-1] == MAV_CMD_NAV_RETURN_TO_LAUNCH
    assert set(cmds[2:-1]) == {MAV_CMD_NAV_WAYPOINT}
    assert [it.seq for it in m.items] == list(range(len(m.items)))
    assert [it.current for it in m.items] == [1] + [0] * (len(m.items) - 1)
    wp = m.items[2]
    assert wp.frame == MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    assert wp.param2 == pytest.approx(site.grid.cell_m / 2)
    assert wp.z == mission.altitude_m
    assert m.items[1].param2 == mission.speed_m_s
    # a straight row is one leg: two waypoints
    assert len(m.cells) == 2


def test_waypoints_file_loads_in_pymavlink_and_round_trips(small, tmp_path: Path):
    mission, site = small
    m = _missions(mission, site)[1]
    f = tmp_path / "v.waypoints"
    f.write_text(waypoints_text(m))
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(f)) == len(m.items) + 1
    home = loader.wp(0)
    assert (home.x, home.y) == pytest.approx(m.home, abs=1e-8)
    for it in m.items:
        w = loader.wp(it.seq + 1)
        assert w.command == it.command
        assert w.seq == it.seq + 1
        for a in ("param1", "param2", "param3", "param4"):
            # an unset parameter (NaN: the yaw) stays unset; 0 would be "face north" on PX4
            got, want = getattr(w, a), getattr(it, a)
            assert (math.isnan(got) and math.isnan(want)) or got == pytest.approx(want), a
        if it.is_positional:
            assert round(w.x * 1e7) == it.x and round(w.y * 1e7) == it.y
            assert w.z == pytest.approx(it.z)
            assert w.frame == 3  # GLOBAL_RELATIVE_ALT, the file's plain-degree frame
    # pymavlink writes it back; the text reloads to the same items
    f2 = tmp_path / "again.waypoints"
    loader.save(str(f2))
    again = mavwp.MAVWPLoader()
    again.load(str(f2))
    assert [again.wp(i).command for i in range(again.count())] == [
        loader.wp(i).command for i in range(loader.count())
    ]


def test_plan_round_trips_through_our_reader(small, tmp_path: Path):
    mission, site = small
    m = _missions(mission, site)[0]
    doc = plan_document(m, mission.area, mission.no_fly, mission.speed_m_s, mission.altitude_m)
    f = tmp_path / "v.plan"
    f.write_text(json.dumps(doc, allow_nan=False))
    items, home, fence = read_plan(f)
    assert home == pytest.approx(m.home)
    assert len(items) == len(m.items)
    for a, b in zip(items, m.items, strict=True):
        for name in ("seq", "frame", "command", "current", "autocontinue", "x", "y"):
            assert getattr(a, name) == getattr(b, name), name
        for name in ("param1", "param2", "param3", "param4", "z"):
            va, vb = getattr(a, name), getattr(b, name)
            assert (math.isnan(va) and math.isnan(vb)) or va == pytest.approx(vb), name
    assert doc["fileType"] == "Plan" and doc["version"] == 1 and doc["mission"]["version"] == 2
    incl = [p for p in fence["polygons"] if p["inclusion"]]
    excl = [p for p in fence["polygons"] if not p["inclusion"]]
    assert len(incl) == 1 and len(excl) == len(mission.no_fly)
    # the takeoff, every waypoint and home lie inside the inclusion polygon (PX4 refuses a
    # mission with a waypoint outside its fence), and the area's corners too
    ring = Polygon([(lon, lat) for lat, lon in incl[0]["polygon"]])
    for it in items:
        if it.is_positional:
            assert ring.covers(Point(it.lon_deg, it.lat_deg)), it
    assert ring.covers(Point(home[1], home[0]))
    assert ring.buffer(1e-7).covers(mission.area)


def test_geojson_has_area_zones_cells_and_paths(small):
    mission, site = small
    plans = {"hand": _missions(mission, site)}
    fc = geojson_collection(site, mission.area, mission.no_fly, plans)
    kinds = [f["properties"]["kind"] for f in fc["features"]]
    assert kinds.count("area") == 1 and kinds.count("no_fly") == 1
    assert kinds.count("grid") == 1 and kinds.count("path") == len(mission.team)
    grid = next(f for f in fc["features"] if f["properties"]["kind"] == "grid")
    assert len(grid["geometry"]["coordinates"]) == int((site.area & ~site.obstacles).sum())
    path = next(f for f in fc["features"] if f["properties"]["kind"] == "path")
    lon, lat = path["geometry"]["coordinates"][0]
    assert (lat, lon) == pytest.approx(mission.team[0].launch)


def test_no_fly_cells_keep_legs_clear_of_the_zone(small):
    _mission, site = small
    # every free cell's square is clear of the zone; at least one in-area cell is blocked
    zone = site.no_fly_local[0]
    assert site.obstacles.sum() >= 1
    free = np.argwhere(site.area & ~site.obstacles)
    g = site.grid
    corners = [g.grid_to_local(free[:, 0] + dr, free[:, 1] + dc) for dr in (0, 1) for dc in (0, 1)]
    for e, n in corners:
        assert not shapely.contains_xy(zone, e, n).any()


def test_safety_check_names_vehicle_item_and_zone(small):
    mission, site = small
    zone_cells = np.argwhere(site.obstacles)
    r, c = zone_cells[0]
    free = site.area & ~site.obstacles
    row = np.flatnonzero(free[r])
    left, right = row[row < c], row[row > c]
    assert len(left) and len(right), "the fixture's no-fly zone must be crossed by a row"
    path = np.array([[r, cc] for cc in range(left.max(), right.min() + 1)])
    v = mission.team[0]
    items, cells = build_items(path, site.grid, v.launch, mission.altitude_m, mission.speed_m_s)
    bad = VehicleMission(v.id, 1, items, cells, v.launch)
    trail = path[:, None, :]
    with pytest.raises(
        MissionError, match=r"vehicle scout-1 item \d+: the .* no-fly zone no_fly\[0\]"
    ):
        check_missions("hand", [bad], site, trail, np.ones((len(path), 1), bool), 5, 120, 1000)
    with pytest.raises(MissionError, match=r"vehicle scout-1 item 0: altitude 60 m"):
        check_missions("hand", [bad], site, trail, np.ones((len(path), 1), bool), 5, 50, 1000)
    with pytest.raises(MissionError, match=r"exceed the limit of 4"):
        check_missions("hand", [bad], site, trail, np.ones((len(path), 1), bool), 5, 120, 4)


def test_safety_check_catches_two_vehicles_in_one_cell(small):
    mission, site = small
    ms = _missions(mission, site)
    trail = np.array([[[5, 5], [6, 6]], [[5, 6], [5, 6]]])
    with pytest.raises(
        MissionError, match=r"vehicles scout-1, mapper-1 share cell \(5, 6\) at step 1"
    ):
        check_missions("hand", ms, site, trail, np.ones((2, 2), bool), 5, 120, 1000)


def test_a_replan_in_the_air_is_checked_from_where_the_vehicle_is(small):
    """The first leg of a re-plan starts at the vehicle's position, not at its launch: a
    launch beyond a no-fly zone is no reason to refuse it (the return leg still counts)."""
    mission, site = small
    free = site.area & ~site.obstacles
    zone = site.no_fly_local[0]
    for r in np.flatnonzero(site.obstacles.any(axis=1)):  # a row whose centre line crosses it
        c = int(np.flatnonzero(site.obstacles[r])[0])
        row = np.flatnonzero(free[r])
        left, right = row[row < c], row[row > c]
        ends = site.grid.cell_centre_local(np.array([[r, left.max()], [r, right.min()]]))
        if shapely.LineString(ends).intersects(zone):
            break
    else:
        raise AssertionError("no row of the fixture crosses its no-fly zone")
    path = np.array([[r, right.min()], [r, right.min() + 1]])
    v = mission.team[0]
    items, cells = build_items(path, site.grid, v.launch, mission.altitude_m, mission.speed_m_s)
    beyond = tuple(site.grid.cell_to_geo(np.array([[r, left.max()]]))[0])  # across the zone
    here = tuple(site.grid.cell_to_geo(path[:1])[0])
    trail, live = path[:, None, :], np.ones((len(path), 1), bool)
    from_launch = VehicleMission(v.id, 1, items, cells, beyond)
    with pytest.raises(MissionError, match="the transit from launch crosses"):
        check_missions("hand", [from_launch], site, trail, live, 5, 120, 1000)
    in_the_air = VehicleMission(v.id, 1, items, cells, beyond, start=here)
    with pytest.raises(MissionError, match="the return to launch crosses"):
        check_missions("hand", [in_the_air], site, trail, live, 5, 120, 1000)


def test_the_example_missions_takeoff_lies_inside_its_own_fence(tmp_path: Path):
    # home is outside the area; the .plan's fence once left the takeoff 102 to 130 m out
    mission = load_mission(Path(__file__).resolve().parents[2] / "missions" / "example.yaml")
    site = build_site(mission)
    for m in _missions(mission, site):
        doc = plan_document(m, mission.area, mission.no_fly, mission.speed_m_s, mission.altitude_m)
        f = tmp_path / f"{m.vehicle_id}.plan"
        f.write_text(json.dumps(doc, allow_nan=False))
        items, home, fence = read_plan(f)
        (incl,) = [p for p in fence["polygons"] if p["inclusion"]]
        ring = Polygon([(lon, lat) for lat, lon in incl["polygon"]])
        takeoff = items[0]
        assert takeoff.command == MAV_CMD_NAV_TAKEOFF
        assert not mission.area.covers(Point(takeoff.lon_deg, takeoff.lat_deg))  # outside
        assert ring.covers(Point(takeoff.lon_deg, takeoff.lat_deg))  # yet inside the fence
        assert ring.covers(Point(home[1], home[0]))
        # transits: every leg between consecutive positions stays inside (the ring is convex)
        pts = [(it.lon_deg, it.lat_deg) for it in items if it.is_positional] + [home[::-1]]
        for a, b in itertools.pairwise(pts):
            assert ring.buffer(1e-9).covers(shapely.LineString([a, b]))


def test_plan_speeds_are_whole_numbers_and_firmware_follows_the_autopilot(small_text, tmp_path):
    """Mission Planner's .plan reader takes cruiseSpeed / hoverSpeed as integers only;
    firmwareType is the mission's autopilot (MAV_AUTOPILOT: PX4 12, ArduPilot 3)."""
    mission = parse_mission(small_text)  # speed_m_s: 8
    site = build_site(mission)
    m = _missions(mission, site)[0]
    doc = plan_document(m, mission.area, mission.no_fly, mission.speed_m_s, mission.altitude_m)
    text = json.dumps(doc)
    assert '"cruiseSpeed": 8,' in text and '"hoverSpeed": 8,' in text
    assert doc["mission"]["firmwareType"] == 12 and mission.autopilot == "px4"
    odd = plan_document(m, mission.area, mission.no_fly, 7.5, mission.altitude_m)
    assert odd["mission"]["cruiseSpeed"] == 7.5
    ap = parse_mission(small_text + "autopilot: ardupilot\n")
    assert ap.autopilot == "ardupilot"
    doc = plan_document(m, ap.area, ap.no_fly, ap.speed_m_s, ap.altitude_m, autopilot=ap.autopilot)
    assert doc["mission"]["firmwareType"] == 3
    with pytest.raises(MissionError, match="autopilot"):
        parse_mission(small_text + "autopilot: inav\n")


def test_plan_writes_the_missions_autopilot(small_text, tmp_path):
    from uavcover.mission.plan import plan_mission

    mission = parse_mission(small_text + "autopilot: ardupilot\n")
    out = tmp_path / "out"
    plan_mission(mission, out, provenance={"git_revision": "test"})
    doc = json.loads((out / "scout-1.plan").read_text())
    assert doc["mission"]["firmwareType"] == 3
    assert "\tNaN\t" in (out / "scout-1.waypoints").read_text()  # the waypoints' yaw
