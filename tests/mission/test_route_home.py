"""Every plan's way home over free cells: `route.route_home` around a no-fly wall."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import shapely

from uavcover.errors import MissionError
from uavcover.mission import load_mission
from uavcover.mission.items import VehicleMission, build_items
from uavcover.mission.route import route_home
from uavcover.mission.safety import check_missions
from uavcover.mission.site import build_site

WALL = Path(__file__).resolve().parents[1] / "fly" / "wall.yaml"


def _check(mission, site, path: np.ndarray, start) -> None:
    v = mission.team[0]
    items, cells = build_items(path, site.grid, v.launch, mission.altitude_m, mission.speed_m_s)
    m = VehicleMission(v.id, 1, items, cells, v.launch, start)
    trail = np.asarray(path)[:, None, :]
    check_missions(
        "replan", [m], site, trail, np.ones(trail.shape[:2], bool),
        mission.min_altitude_m, mission.max_altitude_m, mission.max_items,
    )  # fmt: skip


def test_a_replan_north_of_the_wall_goes_home_through_the_gap() -> None:
    mission = load_mission(WALL)
    site = build_site(mission)
    assert site.obstacles[3:5, 2:].all() and not site.obstacles[3:5, :2].any()  # the gap
    # a re-plan for a vehicle in the air north of the wall: it starts where it is
    path = np.array([[1, 5], [1, 6], [1, 7], [0, 7]])
    start = tuple(float(x) for x in site.grid.cell_to_geo(path[:1])[0])
    with pytest.raises(MissionError, match="return to launch crosses no-fly zone"):
        _check(mission, site, path, start)  # what the re-plans did before
    home_cell = tuple(int(c) for c in site.starts[0])
    routed = route_home(path, site, home_cell, mission.team[0].launch)
    assert len(routed) > len(path) and tuple(routed[-1]) == home_cell
    assert (routed[:, 1][(routed[:, 0] >= 3) & (routed[:, 0] <= 4)] < 2).all()  # via the gap
    free = site.area & ~site.obstacles
    assert free[routed[:, 0], routed[:, 1]].all()
    _check(mission, site, routed, start)  # passes the same check


def test_a_clear_return_is_left_alone_and_sensed_cells_count() -> None:
    mission = load_mission(WALL)
    site = build_site(mission)
    home_cell = tuple(int(c) for c in site.starts[0])
    south = np.array([[6, 3], [6, 4], [7, 4]])
    assert len(route_home(south, site, home_cell, mission.team[0].launch)) == len(south)
    # a sensed obstacle (a blocked cell, no zone) on the straight way home is avoided too
    blocked = site.obstacles.copy()
    blocked[6:8, 5] = True  # between (6, 7) and the launch cell (7, 5) ... and around it
    blocked[7, 4] = False
    known = dataclasses.replace(site, obstacles=blocked)
    path = np.array([[6, 8], [6, 9]])
    routed = route_home(path, known, (7, 4), mission.team[0].launch)
    assert len(routed) > len(path) and tuple(routed[-1]) == (7, 4)
    assert not blocked[routed[:, 0], routed[:, 1]].any()
    # the zone form (a sensed surface) on the straight way home is a reason to go round
    a = site.grid.cell_centre_local(np.array([5, 9]))
    b = np.array([float(x) for x in site.frame.to_local(*mission.team[0].launch)])
    zone = shapely.Point(*(a + 0.3 * (b - a))).buffer(3.0)
    known = dataclasses.replace(site, no_fly_local=(*site.no_fly_local, zone))
    assert len(route_home(np.array([[5, 9]]), site, home_cell, mission.team[0].launch)) == 1
    routed = route_home(np.array([[5, 9]]), known, home_cell, mission.team[0].launch)
    assert len(routed) > 1 and tuple(routed[-1]) == home_cell
