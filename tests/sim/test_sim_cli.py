"""`uavcover sim` and `uavcover bench sim`: thin commands, one-line errors with exit 2."""

from __future__ import annotations

import dataclasses
import json

import pytest
from typer.testing import CliRunner

from sim import PortPlan, SimConfig
from sim.launch import config_from_options, parse_home, run_until_interrupted
from uavcover.cli import app

runner = CliRunner()


def test_bench_sim_json_has_the_figures() -> None:
    result = runner.invoke(app, ["bench", "sim", "--vehicles", "2", "--seconds", "20", "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert data["vehicles"] == 2 and data["realtime_factor"] > 1.0
    assert data["datagrams_received"] > 2 * 20 * 20  # at least the two 10 Hz streams


@pytest.mark.parametrize(
    "args, field",
    [
        (["--home", "47.3,abc"], "--home"),
        (["--home", "95,8,400"], "--home"),
        (["--home", "1,2,3,4"], "--home"),
        (["--signing-key", "xyz"], "--signing-key"),
        (["--signing-key", "00ff"], "--signing-key"),
        (["--signing-key-file", "/nonexistent/key"], "--signing-key-file"),
        (["--signing-key-file", "missions/example.yaml"], "--signing-key-file"),
        (["--speedup", "0"], "speedup"),
        (["--vehicles", "0"], "vehicles"),
        (["--turbulence", "5"], "turbulence"),
        (["--wind-speed", "-3"], "wind speed"),
        (["--packet-loss", "1.5"], "packet loss"),
        (["--spacing-m", "-1"], "--spacing-m"),
        (["--kill", "3@10"], "--kill"),
        (["--kill", "1-10"], "--kill"),
        (["--link-loss-s", "0"], "--link-loss-s"),
        (["--autopilot", "inav"], "--autopilot"),
        (["--tcp", "70000"], "--tcp"),
        (["--vehicles", "3", "--tcp", "65520"], "--tcp"),
        (["--world", "/nonexistent/w.geojson"], "no such world file"),
        (["--world", "missions/example.yaml"], "not JSON"),
        (["--obstacle-range", "30"], "--obstacle-range"),
        (["--world", "missions/worlds/example-world.geojson", "--obstacle-range", "0"], "range"),
    ],
)
def test_sim_bad_input_is_one_line_and_exit_2(args: list[str], field: str) -> None:
    result = runner.invoke(app, ["sim", *args])
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and field in lines[0]


def test_sim_unusable_bind_address_exits_2() -> None:
    result = runner.invoke(app, ["sim", "--bind", "256.1.1.1"])
    assert result.exit_code == 2
    assert result.output.startswith("error: --bind") and len(result.output.splitlines()) == 1


def test_bench_sim_bad_input() -> None:
    result = runner.invoke(app, ["bench", "sim", "--vehicles", "0"])
    assert result.exit_code == 2 and "--vehicles" in result.output


def test_options_become_a_config() -> None:
    cfg = config_from_options(
        vehicles=3,
        home="47.1,8.2,500",
        speedup=4,
        wind_speed_m_s=5,
        wind_from_deg=90,
        turbulence=0.2,
        seed=9,
        signing_key=b"\xab" * 32,
        link_loss_s=7,
        kill=["2@30.5"],
    )
    assert (cfg.home_lat_deg, cfg.home_lon_deg, cfg.home_alt_amsl_m) == (47.1, 8.2, 500.0)
    assert cfg.wind.speed_m_s == 5 and cfg.wind.from_deg == 90 and cfg.signing_key == b"\xab" * 32
    assert cfg.faults.link_loss_timeout_s == 7 and cfg.vehicles == 3
    assert cfg.faults.kill_at_s == {1: 30.5}
    assert cfg.autopilot == "px4" and cfg.ports.tcp_base is None
    assert parse_home("1.5,2.5") == (1.5, 2.5, 0.0)
    cfg = config_from_options(vehicles=2, autopilot="ardupilot", tcp_port=5760)
    assert cfg.autopilot == "ardupilot" and cfg.ports.tcp_base == 5760
    assert cfg.ports.offboard_bind_base == PortPlan().offboard_bind_base  # UDP as before


def test_run_prints_one_line_per_vehicle() -> None:
    lines: list[str] = []
    cfg = SimConfig(
        vehicles=3,
        ports=PortPlan(
            offboard_bind_base=0, offboard_remote_base=None, gcs_bind_base=0, gcs_remote_port=None
        ),
    )
    run_until_interrupted(cfg, echo=lines.append, duration_s=0.3)
    vehicle_lines = [line for line in lines if line.startswith("vehicle")]
    assert [line.split()[2] for line in vehicle_lines] == ["1:", "2:", "3:"]
    assert all("udp" in line for line in vehicle_lines)


def test_run_with_tcp_prints_the_tcp_ports() -> None:
    lines: list[str] = []
    cfg = SimConfig(vehicles=2, autopilot="ardupilot", ports=PortPlan(
        offboard_bind_base=0, offboard_remote_base=None, gcs_bind_base=None,
        gcs_remote_port=None, tcp_base=0,
    ))  # fmt: skip
    run_until_interrupted(cfg, echo=lines.append, duration_s=0.3)
    vehicle_lines = [line for line in lines if line.startswith("vehicle")]
    assert len(vehicle_lines) == 2 and all(", tcp " in line for line in vehicle_lines)


def test_run_with_a_world_says_so_and_reports_each_loss() -> None:
    lines: list[str] = []
    cfg = config_from_options(
        vehicles=2, world="missions/worlds/example-world.geojson", kill=["2@0"]
    )
    cfg = dataclasses.replace(cfg, ports=PortPlan.ephemeral())
    assert cfg.obstacle_range_m == 50.0 and cfg.world is not None
    run_until_interrupted(cfg, echo=lines.append, duration_s=0.6)
    assert any("6 footprints" in line and "OBSTACLE_DISTANCE" in line for line in lines)
    assert any(line.startswith("vehicle sysid 2 lost at") and "killed" in line for line in lines)
