"""Pure parts of the flight: coverage from fixes, the env set from telemetry, modes."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import shapely

from uavcover.env.actions import action_from_delta
from uavcover.errors import MissionError
from uavcover.link.coverage import CoverageTracker
from uavcover.link.discovery import Discovery
from uavcover.link.envstate import flight_env
from uavcover.link.fly_base import FlightVehicle
from uavcover.link.fly_reactive import target_unsafe
from uavcover.link.fly_static import replan_missions
from uavcover.link.obstacles import Scan
from uavcover.link.telemetry import Fix, VehicleState
from uavcover.mission import load_mission
from uavcover.mission.items import VehicleMission, build_items, waypoint_track
from uavcover.mission.plan import task_config
from uavcover.mission.safety import check_missions
from uavcover.mission.site import build_site

TINY = Path(__file__).with_name("tiny.yaml")


def _setup():
    m = load_mission(TINY)
    s = build_site(m)
    return m, s


def _fix(site, cell, alt=20.0, t=0):
    lat, lon = site.grid.cell_to_geo(np.array([cell]))[0]
    return Fix(t, float(lat), float(lon), alt, 400.0 + alt)


def test_a_fix_over_a_cell_centre_sees_the_planned_k_by_k_window():
    m, s = _setup()
    t = CoverageTracker(m, s, s.area)
    t.add(0, [_fix(s, (3, 4), alt=19.5)])  # within the altitude tolerance
    assert sorted(map(tuple, np.argwhere(t.covered))) == [
        (r, c) for r in (2, 3, 4) for c in (3, 4, 5)
    ]
    t2 = CoverageTracker(m, s, s.area)
    t2.add(0, [_fix(s, (3, 4), alt=10.0)])  # half the altitude: a 30 m footprint, 1 cell
    assert np.argwhere(t2.covered).tolist() == [[3, 4]]
    t3 = CoverageTracker(m, s, s.area)
    t3.add(0, [_fix(s, (3, 4), alt=0.2)])  # on the ground: nothing
    assert not t3.covered.any()


def test_the_track_between_sparse_fixes_is_covered_and_measured():
    m, s = _setup()
    t = CoverageTracker(m, s, s.area)
    t.add(1, [_fix(s, (1, 1), t=0), _fix(s, (1, 8), t=1000)])
    assert t.covered[0:3, 0:10].all() and not t.covered[3:].any()
    assert abs(t.path_m[1] - 7 * s.grid.cell_m) < 0.5
    assert 0 < t.fraction < 1 and not t.complete


def test_flight_env_marks_what_was_covered_and_places_the_agents():
    m, s = _setup()
    covered = np.zeros(s.grid.shape, bool)
    covered[:, :5] = True
    env = flight_env(task_config(m, s), s, [3], [(20, 20)], covered, 50)
    assert env.n == 1 and env.pos[0, 0].tolist() == [7, 9]  # nearest free cell to off-grid
    seen = env.seen_map()[0]
    assert seen[:, :5].all()
    assert env.remaining[0] == int((env.needed_map()[0] & ~seen).sum())


def test_a_replan_that_leaves_cells_unseen_falls_back_to_the_next_planner(tmp_path):
    """A random walk does not cover the field in 40 steps; the lawnmower does: the re-plan
    flies the lawnmower's plan and the log says why."""
    import dataclasses

    from uavcover.link.fly import FlightVehicle, FlyOptions, make_flight
    from uavcover.link.telemetry import VehicleState

    m = dataclasses.replace(load_mission(TINY), planners=["random", "lawnmower"], max_steps=40)
    flight = make_flight(m, [], tmp_path / "run", FlyOptions(mode="static"))
    assert flight.planner_name == "random"
    alive = [
        FlightVehicle(i, t.id, i + 1, None, VehicleState(i + 1))  # type: ignore[arg-type]
        for i, t in enumerate(m.team)
    ]
    used, episodes = flight._replan_paths(alive)
    assert used == "lawnmower"
    assert episodes.coverage[0] == 1.0
    flight.log.finish({})
    from mcap.reader import make_reader

    with open(tmp_path / "run" / "flight.mcap", "rb") as fh:
        said = [m.data.decode() for _, _, m in make_reader(fh).iter_messages(topics=["/log"])]
    assert any("re-plan 0 with random leaves" in s and "next planner" in s for s in said)


def test_a_replans_way_home_goes_around_the_no_fly_wall_as_the_first_plans_do():
    # wall.yaml: a no-fly wall across rows 3-4, open at the west end (cols 0-1); home south.
    # A vehicle in the air north of the wall is re-planned a path that ends up there too.
    mission = load_mission(TINY.with_name("wall.yaml"))
    site = build_site(mission)
    zone = site.no_fly_local[0]
    fix = _fix(site, (1, 5))
    v = FlightVehicle(0, "a", 1, None, VehicleState(1, fix=fix), airborne=True)  # type: ignore[arg-type]
    path = np.array([[1, 5], [1, 6], [1, 7], [0, 7]])

    def checked(m: VehicleMission) -> None:
        trail = np.asarray(m.cells)[:, None, :]
        check_missions(
            "replan", [m], site, trail, np.ones(trail.shape[:2], bool),
            mission.min_altitude_m, mission.max_altitude_m, mission.max_items,
        )  # fmt: skip

    straight_items, cells = build_items(
        path, site.grid, mission.team[0].launch, mission.altitude_m, mission.speed_m_s
    )
    straight = VehicleMission("a", 1, straight_items, cells, mission.team[0].launch, (0.0, 0.0))
    with pytest.raises(MissionError, match="return to launch crosses no-fly zone"):
        checked(dataclasses.replace(straight, start=(fix.lat_deg, fix.lon_deg)))

    (m,) = replan_missions(mission, site, site, [v], [path])
    assert m.start == (fix.lat_deg, fix.lon_deg)  # it flies on from where it is
    checked(m)  # the re-plan passes the safety check the straight return fails
    track = waypoint_track(m)
    e, n = site.frame.to_local(track[:, 0], track[:, 1])
    line = shapely.LineString(np.column_stack([e, n]))
    assert not (line.intersects(zone) and not line.touches(zone))
    pts = [line.interpolate(d) for d in np.arange(0.0, line.length, 1.0)]  # every metre
    rows, cols = site.grid.local_to_grid(np.array([p.x for p in pts]), np.array([p.y for p in pts]))
    in_wall_rows = (rows >= 3) & (rows < 5)
    assert in_wall_rows.any() and (cols[in_wall_rows] < 2).all()  # through the gap
    assert tuple(int(c) for c in m.cells[-1]) == tuple(int(c) for c in site.starts[0])


def test_sensed_cells_enter_the_planners_knowledge_as_blocked_cells():
    # reactive mode: what the vehicles sense is in every decision's env (its blocked map),
    # as the paper's agents map the obstacles they find
    m, s = _setup()
    d = Discovery(s)
    here = _fix(s, (5, 3))
    bearings = np.arange(72) * 5.0
    ranges = np.where(np.abs(bearings - 90.0) <= 10.0, 25.0, np.inf)  # a wall 25 m east
    state = VehicleState(1)
    state.scans.append(Scan(here.lat_deg, here.lon_deg, 20.0, bearings, ranges, 2.5, 50.0))
    # the echoes 25 m east of (5, 3)'s centre (1.25 cells; +-10 deg is +-4.4 m) are in (5, 4)
    assert d.take("a", state, 12.0) == [(5, 4)] and d.version == 1
    known = d.known_site()
    assert not s.obstacles[5, 4] and known.obstacles[5, 4]  # the mission knew nothing of it
    none = np.zeros(s.grid.shape, bool)
    assert not flight_env(task_config(m, s), s, [3], [(5, 3)], none, 50).blocked_map()[0][5, 4]
    env = flight_env(task_config(m, known), known, [3], [(5, 3)], none, 50)
    assert env.blocked_map()[0][5, 4]
    env.step(np.array([[action_from_delta(0, 1)]]))  # E, into the sensed cell: refused
    assert env.pos[0, 0].tolist() == [5, 3]
    assert d.crosses(np.array([[5.5, 3.5], [5.5, 7.5]]))  # a route east crosses it
    assert not d.crosses(np.array([[1.5, 3.5], [1.5, 7.5]]))
    # a reactive target chosen before the sensing is decided again when it is now unsafe:
    # the target itself, or the straight way to it, enters the sensed cell
    assert target_unsafe(d, (5.5, 3.5), (5, 4)) and target_unsafe(d, (5.5, 3.1), (5, 5))
    assert not target_unsafe(d, (5.5, 3.5), (4, 3)) and not target_unsafe(d, (4.5, 3.5), (4, 5))
