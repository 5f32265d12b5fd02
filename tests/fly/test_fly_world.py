"""Flights through a world the planner does not know: sensing, holds, re-plans, relaunch, ends.

`tiny-world.geojson` stands a 40 m tower (taller than the 20 m flight) on b's first
lawnmower leg and a 10 m shed (flown over) under a's. Real UDP on loopback, 20x.
"""

from __future__ import annotations

import json
import math
import os
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from shapely.geometry import shape
from typer.testing import CliRunner

from sim import Simulator
from sim.launch import flight_sim_config
from sim.modes import Mode
from uavcover.cli import app
from uavcover.link.fly import FlyOptions, fly
from uavcover.mission import load_mission
from uavcover.planners import register

HERE = Path(__file__).parent
TINY = str(HERE / "tiny.yaml")
WORLD = str(HERE / "tiny-world.geojson")
runner = CliRunner()


def _fly(tmp_path: Path, *args: str) -> dict:
    out = tmp_path / "run"
    res = runner.invoke(
        app,
        ["fly", TINY, "--sim", "--world", WORLD, "--speedup", "20", "--loss-timeout", "1.5",
         "--out", str(out), "--json", *args],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    return json.loads(res.output.strip().splitlines()[-1])


def _log(path: str, topic: str) -> list[dict]:
    with open(path, "rb") as f:
        return [json.loads(m.data) for _, _, m in make_reader(f).iter_messages(topics=[topic])]


def test_a_short_reactive_flight_through_a_small_world_covers_it_and_loses_nothing(tmp_path):
    o = _fly(tmp_path, "--mode", "reactive", "--planner", "frontier")
    assert o["completed"] and o["covered_fraction"] == 1.0
    assert o["losses"] == [] and o["lost"] == []
    assert o["obstacles"]["cells"] >= 1 and o["obstacles"]["scans"] > 100
    # the discoveries are on a topic Foxglove's Map draws: GeoJSON of cells and echoes
    (last, *_) = _log(o["log"], "/fly/obstacles")[::-1]
    kinds = {f["properties"]["kind"] for f in json.loads(last["geojson"])["features"]}
    assert kinds == {"sensed_cells", "echoes"}
    events = [m["message"] for m in _log(o["log"], "/log")]
    assert sum("geofence uploaded and verified" in e for e in events) == 2  # before arming
    assert min(i for i, e in enumerate(events) if "geofence" in e) < min(
        i for i, e in enumerate(events) if e.endswith(": armed")
    )


def test_static_flight_holds_and_replans_around_a_sensed_obstacle(tmp_path):
    o = _fly(tmp_path)
    assert o["completed"] and o["covered_fraction"] == 1.0 and o["losses"] == []
    assert o["replans"] >= 1
    events = [m["message"] for m in _log(o["log"], "/log")]
    assert any("hold (its route crosses a sensed obstacle)" in e for e in events)
    assert any("re-plan 1 (sensed obstacle on the route of" in e for e in events)
    assert not any("not uploaded" in e for e in events)
    res = runner.invoke(app, ["inspect", o["log"]])
    assert res.exit_code == 0 and "obstacles: " in res.output and "cells sensed" in res.output
    res = runner.invoke(app, ["inspect", o["log"], "--json"])
    flight = json.loads(res.output)["flight"]
    assert flight["obstacles"] == o["obstacles"] and flight["obstacles"]["cells"] >= 1
    assert flight["lost"] == []


def test_static_flight_blind_to_the_sensor_loses_a_vehicle_to_the_tower(tmp_path):
    o = _fly(tmp_path, "--ignore-obstacles", "--time-limit", "300")
    assert o["obstacles"]["cells"] == 0
    assert any(loss.startswith("b: no heartbeat") for loss in o["losses"])
    assert o["lost"][0]["vehicle"] == "b"
    # inspect says who was lost, when and why (text and --json), as the flight did
    res = runner.invoke(app, ["inspect", o["log"], "--json"])
    flight = json.loads(res.output)["flight"]
    assert flight["lost"] == o["lost"] and flight["lost"][0]["why"].startswith("no heartbeat")
    text = runner.invoke(app, ["inspect", o["log"]]).output
    lost = o["lost"][0]
    assert f"lost b: {lost['why']} (at {lost['at_s']:.1f} s)" in text


def test_a_sensor_too_short_to_stop_in_time_ends_in_a_collision_the_ground_names(tmp_path):
    # a 5 m sensor: b senses the tower about half a second before it reaches it, too late
    # for the hold; the ground sees its heartbeat stop with its last fix at the echo
    o = _fly(tmp_path, "--obstacle-range", "5", "--time-limit", "300")
    assert o["sim_lost"] == {"b": "collision with an obstacle at 20 m"}
    (lost,) = o["lost"]
    assert lost["vehicle"] == "b" and lost["near_obstacle_m"] <= 4.0
    assert lost["why"].startswith("no heartbeat") and lost["why"].endswith(
        "from a sensed obstacle: most likely a collision"
    )
    assert o["obstacles"]["cells"] >= 1 and o["covered_fraction"] == 1.0  # a took b's rest
    res = runner.invoke(app, ["inspect", o["log"]])
    assert f"lost b: {lost['why']}" in res.output


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["--world", "/nonexistent/w.geojson"], "no such world file"),
        (["--world", TINY], "not JSON"),
        (["--world", WORLD, "--obstacle-range", "0"], "--obstacle-range"),
    ],
)
def test_fly_world_errors_are_one_line_exit_2(tmp_path, args, says):
    out = tmp_path / "o"
    res = runner.invoke(app, ["fly", TINY, "--sim", "--out", str(out), *args])
    assert res.exit_code == 2, res.output
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and says in lines[0]
    assert not out.exists()  # nothing half-written


def test_a_reactive_flight_above_the_altitude_limit_is_refused_at_load(tmp_path):
    high = tmp_path / "high.yaml"
    high.write_text(Path(TINY).read_text().replace("altitude_m: 20", "altitude_m: 130"))
    res = runner.invoke(app, ["fly", str(high), "--sim", "--mode", "reactive",
                              "--out", str(tmp_path / "o")])  # fmt: skip
    assert res.exit_code == 2 and len(res.output.strip().splitlines()) == 1
    assert "altitude_m: 130 m is outside the limits [5, 120] m" in res.output
    assert not (tmp_path / "o").exists()


def _api_flight(
    tmp_path: Path,
    at_s: float,
    fault,
    mode: str = "reactive",
    mission_file: str = TINY,
    planner: str | None = None,
    **options,
):
    """Fly `mission_file` through the world with `fault(simulator)` at `at_s` (flight s);
    reactive flights decide with `planner` (default frontier)."""
    mission = load_mission(mission_file)
    cfg = flight_sim_config(
        2, *mission.home, 20.0, mission.wind_speed_m_s, mission.wind_from_deg,
        mission.turbulence, world=WORLD, cell_m=mission.cell_size_m,
        endurance_s=tuple(v.endurance_s for v in mission.team), cruise_m_s=mission.speed_m_s,
    )  # fmt: skip
    opened: list[str] = []
    world = os.path.realpath(WORLD)

    def audit(event: str, args: tuple) -> None:
        if event == "open" and isinstance(args[0], str) and os.path.realpath(args[0]) == world:
            opened.append(threading.current_thread().name)

    reactive_planner = planner or ("frontier" if mode == "reactive" else None)
    with Simulator(cfg) as sim:
        done = []

        def tick(flight_s: float) -> None:
            if flight_s >= at_s and not done:
                done.append(flight_s)
                with sim.lock:
                    fault(sim)

        _AUDIT.append(audit)  # from here on: the flight, on the ground's threads
        try:
            result = fly(
                mission, [e.url for e in sim.endpoints], tmp_path / "run",
                FlyOptions(mode=mode, planner=reactive_planner,
                           loss_timeout_s=1.5, land_timeout_s=180.0, **options),
                on_tick=tick,
            )  # fmt: skip
        finally:
            _AUDIT.clear()
        fences = [(v.fence, v.local_of) for v in sim.vehicles]
        _LATCHED[:] = [set(v.failsafe_latched) for v in sim.vehicles]
    assert opened == [], f"the ground opened the world file ({opened})"
    return result, fences


_LATCHED: list[set[str]] = []  # each vehicle's failsafes that fired, after the last flight
#: Audit hooks of the running test (Python's hooks cannot be removed, so one dispatches).
_AUDIT: list = []


def _dispatch(event: str, args: tuple) -> None:
    for hook in list(_AUDIT):
        hook(event, args)


sys.addaudithook(_dispatch)


def test_no_idle_wait_once_every_vehicle_is_down(tmp_path):
    def drain(sim: Simulator) -> None:
        for v in sim.vehicles:
            v.battery.frac = 0.16  # the low-battery failsafe lands them, nothing to spare

    result, _ = _api_flight(tmp_path, 20.0, drain, time_limit_s=900.0)
    o = result.outcome()
    assert o["end_reason"].startswith("every vehicle is down with"), o["end_reason"]
    assert "battery: a 1" in o["end_reason"]  # says why
    assert not o["completed"] and o["flight_s"] < 250.0  # not the 900 s limit


def test_a_landed_vehicle_with_battery_to_spare_goes_up_again_and_fences_hold(tmp_path):
    def land_a(sim: Simulator) -> None:
        sim.vehicles[0].set_mode(Mode.LAND)  # e.g. a crew's land: most of its battery left

    result, fences = _api_flight(tmp_path, 15.0, land_a, time_limit_s=900.0)
    o = result.outcome()
    assert o["completed"] and o["covered_fraction"] == 1.0 and o["losses"] == []
    events = [m["message"] for m in _log(str(result.log_path), "/log")]
    assert any(e.startswith("a: sent up again (") for e in events), events
    # the fence each vehicle enforces (uploaded, verified) holds its home and the area
    corners = list(load_mission(TINY).area.exterior.coords)
    for fence, local_of in fences:
        assert len(fence.inclusion_polygons) == 1 and fence.contains(0.0, 0.0)
        assert all(fence.contains(*local_of(lat, lon)) for lon, lat in corners)
    assert math.isfinite(o["flight_s"])


@pytest.mark.parametrize("mode", ["static", "reactive"])
def test_a_vehicle_is_brought_home_before_its_reserve_is_spent(tmp_path, mode):
    # 80 s at cruise on a full pack (the mission's endurance_s, which sizes the simulated
    # packs: 104 s of hover at 12 m/s): not enough for the field
    short = tmp_path / "short.yaml"
    line = "    sensor: {footprint_m: 60}\n"
    short.write_text(Path(TINY).read_text().replace(line, line + "    endurance_s: 80\n"))
    assert load_mission(short).team[1].endurance_s == 80.0

    def nothing(sim: Simulator) -> None:
        pass

    result, _ = _api_flight(
        tmp_path, 0.0, nothing, mode=mode, mission_file=str(short), time_limit_s=900.0
    )
    events = [m["message"] for m in _log(str(result.log_path), "/log")]
    assert any("home now to keep the 20 % reserve" in e for e in events), events
    if mode == "static":  # the first plan said its shares do not fit, with the numbers
        said = [e for e in events if e.startswith("battery: ")]
        assert said and all("over its 64 s above the 20 % reserve" in e for e in said), said
        assert any(e.startswith("battery: b: share ") for e in said), said  # the longer one
    # the ground did it before the autopilot's low-battery failsafe (15 %) had to
    assert not any("battery_low" in latched for latched in _LATCHED), _LATCHED
    o = result.outcome()
    assert o["losses"] == [] and o["flight_s"] < 800.0


def test_vehicles_sent_home_from_beyond_a_no_fly_wall_go_round_it(tmp_path):
    # wall.yaml: a no-fly wall across the field, open at the west end, home south of it.
    # The reactive team ends its survey north of the wall; the straight RTL would cross
    # it, so each is sent home over free cells through the gap (`Flight._way_home`).
    wall = str(HERE / "wall.yaml")
    res = runner.invoke(
        app,
        ["fly", wall, "--sim", "--speedup", "20", "--loss-timeout", "1.5", "--mode", "reactive",
         "--planner", "frontier", "--out", str(tmp_path / "run"), "--json"],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    o = json.loads(res.output.strip().splitlines()[-1])
    assert o["completed"] and o["covered_fraction"] == 1.0 and o["losses"] == [], o
    events = [m["message"] for m in _log(o["log"], "/log")]
    homes = [e for e in events if " free cells (the straight return crosses" in e]
    assert homes, events
    zone = load_mission(wall).no_fly[0]
    for v in ("a", "b"):
        fixes = _log(o["log"], f"/fly/{v}/fix")
        pts = [shape({"type": "Point", "coordinates": [m["longitude"], m["latitude"]]})
               for m in fixes]  # fmt: skip
        assert len(pts) > 50 and not any(zone.contains(p) for p in pts), v
        assert fixes[-1]["altitude"] < 0.5 and pts[-1].y < zone.bounds[1], v  # home, south


class _Oscillate:
    """A planner stuck in a loop: every vehicle steps north, then south, then north ...
    over the same two cells, which cover nothing new after the first two moves."""

    name, learned = "oscillate", False

    def __init__(self) -> None:
        self.calls = 0

    def reset(self, env) -> None:
        pass

    def __call__(self, env):
        self.calls += 1
        return np.full((1, env.n), 1 if self.calls % 2 else 5)  # N, S


def test_reactive_no_progress_falls_back_to_the_nearest_uncovered_cells(tmp_path):
    register("oscillate-test", _Oscillate, "steps N and S forever (a test of no progress)")

    def nothing(sim: Simulator) -> None:
        pass

    result, _ = _api_flight(tmp_path, 0.0, nothing, planner="oscillate-test", time_limit_s=600.0)
    o = result.outcome()
    # the loop alone never covers the field; the fallback's shortest paths do
    assert o["completed"] and o["covered_fraction"] == 1.0 and o["losses"] == [], o
    events = [m["message"] for m in _log(str(result.log_path), "/log")]
    stalls = [e for e in events if e.startswith("no progress for ")]
    assert stalls and all("nearest uncovered cells" in e for e in stalls), events
    # flat for the window: 8 cell-flight times (20 m cells at 12 m/s: 13.3 s), not sooner
    assert all(float(e.split()[3]) >= 13.0 for e in stalls), stalls
    assert any(e == "coverage rising again: decisions by oscillate-test" for e in events)
