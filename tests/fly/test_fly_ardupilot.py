"""Flying on ArduCopter conventions end to end: the simulator's ardupilot personality over
loopback UDP, home at seq 0 on the vehicle, the plan from seq 1, full coverage."""

from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from sim import PortPlan, SimConfig, Simulator
from uavcover.cli import app
from uavcover.link import connect
from uavcover.link import mission as mc
from uavcover.link.fly import FlyOptions, make_flight
from uavcover.link.mav import mavlink
from uavcover.mission import load_mission

TINY = Path(__file__).with_name("tiny.yaml")
runner = CliRunner()


def test_static_flight_on_ardupilot_keeps_home_at_seq0(tmp_path) -> None:
    mission = load_mission(str(TINY))
    config = SimConfig(
        vehicles=len(mission.team), speedup=40, ports=PortPlan.ephemeral(), autopilot="ardupilot",
        home_lat_deg=mission.home[0], home_lon_deg=mission.home[1],
    )  # fmt: skip
    with Simulator(config) as sim:
        urls = [e.url for e in sim.endpoints]
        flight = make_flight(mission, urls, tmp_path / "run", FlyOptions(land_timeout_s=60))
        result = flight.run()
        assert result.completed and result.covered_fraction == 1.0, result.outcome()
        assert not result.losses and result.replans == 0
        for fv, sv, url in zip(flight.vehicles, sim.vehicles, urls, strict=True):
            with connect(url) as link:
                link.discover(system_ids=[fv.sysid], timeout_s=3)
                stored = mc.download(link, fv.sysid)
            home = stored[0]  # the vehicle's own home, not the placeholder
            assert home.command == mavlink.MAV_CMD_NAV_WAYPOINT
            assert (home.x, home.y) == (round(sv.home_lat_deg * 1e7), round(sv.home_lon_deg * 1e7))
            assert home.z == sv.home_alt_amsl_m
            assert mc.differences(list(fv.items), stored[1:]) == []  # the plan, from seq 1
            assert [it.seq for it in stored] == list(range(len(fv.items) + 1))
            # The items were reached in order from seq 1, none skipped, until the area was
            # covered and the ground sent it home (before the mission's own final RTL).
            assert sv.reached == list(range(1, len(sv.reached) + 1))
            assert len(sv.reached) >= len(stored) // 2
            assert fv.state.last_reached == sv.reached[-1]  # the ground heard every one
            assert fv.state.link_quality > 0.99
            assert not sv.armed and sv.body.on_ground
    from mcap.reader import make_reader

    with open(tmp_path / "run" / "flight.mcap", "rb") as f:
        said = [json.loads(m.data)["message"] for _, _, m in make_reader(f).iter_messages(["/log"])]
    assert sum("items after home at seq 0" in line for line in said) == len(mission.team)


def test_reactive_flight_on_the_ardupilot_simulator(tmp_path) -> None:
    out = tmp_path / "run"
    res = runner.invoke(
        app,
        ["fly", str(TINY), "--sim", "--sim-autopilot", "ardupilot", "--speedup", "20",
         "--mode", "reactive", "--planner", "frontier", "--out", str(out), "--json"],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    o = json.loads(res.output.strip().splitlines()[-1])
    assert o["completed"] and o["covered_fraction"] == 1.0 and not o["losses"]
    tlog = tmp_path / "f.tlog"
    res = runner.invoke(app, ["inspect", o["log"], "--export-tlog", str(tlog)])
    assert res.exit_code == 0, res.output
    from pymavlink import mavutil

    conn = mavutil.mavlink_connection(str(tlog))
    modes = set()
    while (m := conn.recv_match(type="HEARTBEAT")) is not None:
        if m.get_srcSystem() in (1, 2):
            assert m.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
            modes.add(m.custom_mode)
    assert {4, 6} <= modes  # GUIDED flew it, RTL brought them home (ArduCopter numbers)
