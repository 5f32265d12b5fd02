"""The plan accounts for endurance: each vehicle's share against its battery less the reserve."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from mcap.reader import make_reader
from typer.testing import CliRunner

from sim.battery import Battery, hover_s_for
from sim.params import ParamTable
from uavcover.cli import app
from uavcover.mission import load_mission
from uavcover.mission.endurance import DEFAULT_ENDURANCE_S, RESERVE_PCT, check_endurance
from uavcover.mission.plan import plan_mission

runner = CliRunner()


def _with_endurance(small_text: str, tmp_path: Path, scout_s: float) -> Path:
    p = tmp_path / "short.yaml"
    p.write_text(
        small_text.replace(
            "  - id: scout-1\n    sensor: {hfov_deg: 84}\n",
            f"  - id: scout-1\n    sensor: {{hfov_deg: 84}}\n    endurance_s: {scout_s:g}\n",
        )
    )
    return p


def test_a_share_over_the_battery_is_a_warning_with_the_numbers(small_text, tmp_path):
    mission_file = _with_endurance(small_text, tmp_path, 100)
    out = tmp_path / "out"
    res = runner.invoke(app, ["plan", str(mission_file), "--out", str(out)], terminal_width=200)
    assert res.exit_code == 0, res.output  # a warning, not a refusal: the plan is written
    assert (out / "scout-1.plan").exists()
    summary = json.loads((out / "summary.json").read_text())
    (row,) = summary["planners"]
    scout, mapper = row["endurance"]
    assert scout == {
        "vehicle": "scout-1", "flight_s": scout["flight_s"], "endurance_s": 100.0,
        "usable_s": 80.0, "endurance_assumed": False, "fits": False,
    }  # fmt: skip
    assert mapper["fits"] and mapper["endurance_assumed"]
    assert mapper["endurance_s"] == DEFAULT_ENDURANCE_S
    (warning,) = row["warnings"]
    short = scout["flight_s"] - 80.0
    share = f"{scout['flight_s']:.0f} s"
    assert warning.startswith(f"scout-1: share {share} of flight is over its 80 s")
    assert f"(endurance 100 s, team[].endurance_s) by {short:.0f} s" in warning
    printed = " ".join(res.output.split())
    assert "battery (nrl): 1 of 2 shares do not fit" in printed
    assert f"warning: nrl: {warning}" in printed
    with open(out / "plan.mcap", "rb") as f:
        logged = [json.loads(m.data) for _, _, m in make_reader(f).iter_messages(topics=["/log"])]
    (line,) = [m for m in logged if "battery:" in m["message"]]
    assert line["message"] == f"nrl: battery: {warning}" and line["level"] == 3  # WARNING


def test_a_share_that_fits_says_so_and_the_default_is_named(small_file, tmp_path):
    result = plan_mission(load_mission(small_file), tmp_path / "out")
    run = result.runs["nrl"]
    assert run.warnings() == [] and all(c.fits and c.assumed for c in run.endurance)
    # the checks are on the same figures as the table: the mission time of each vehicle
    assert [c.flight_s for c in run.endurance] == pytest.approx(list(run.time_s))
    res = runner.invoke(app, ["plan", str(small_file), "--out", str(tmp_path / "o2")],
                        terminal_width=200)  # fmt: skip
    assert "battery (nrl): every share fits; tightest " in res.output
    assert "the default: set team[].endurance_s, less the 20 % reserve" in res.output


def test_the_usable_time_is_the_endurance_less_the_reserve_the_flight_keeps():
    (a, b) = check_endurance(["a", "b"], [600.0, None], [480.0, 480.1])
    assert a.usable_s == 600.0 * (1 - RESERVE_PCT / 100) == 480.0 and a.fits and not a.assumed
    assert b.endurance_s == DEFAULT_ENDURANCE_S and b.assumed
    (c,) = check_endurance(["c"], [600.0], [480.1])
    assert not c.fits and c.warning() is not None and a.warning() is None
    from uavcover.link import fly_base  # the flight's reserve watch keeps the same reserve

    assert fly_base.RESERVE_PCT == RESERVE_PCT


@pytest.mark.parametrize(
    ("value", "says"),
    [("5", "must be between 10 and 36000 s, got 5"), ("x", "endurance_s"), ("-100", "got -100")],
)
def test_a_bad_endurance_is_one_line_exit_2(small_text, tmp_path, value, says):
    p = tmp_path / "bad.yaml"
    line = f"    sensor: {{hfov_deg: 84}}\n    endurance_s: {value}\n"
    p.write_text(small_text.replace("    sensor: {hfov_deg: 84}\n", line, 1))
    res = runner.invoke(app, ["plan", str(p), "--out", str(tmp_path / "o")])
    assert res.exit_code == 2 and len(res.output.strip().splitlines()) == 1, res.output
    assert "team[0].endurance_s" in res.output and says in res.output
    assert not (tmp_path / "o").exists()


def test_the_default_is_what_the_simulators_default_pack_gives_at_cruise():
    default_hover_s = ParamTable()["SIM_BAT_FLT_S"]
    at_8_m_s = default_hover_s / hover_s_for(1.0, 8.0)  # the example's cruise speed
    assert DEFAULT_ENDURANCE_S <= at_8_m_s < DEFAULT_ENDURANCE_S + 50.0


def test_a_simulated_pack_sized_for_an_endurance_lasts_that_long_at_cruise():
    hover_s = hover_s_for(600.0, 8.0)
    battery = Battery()
    for _ in range(5999):  # 599.9 s at 8 m/s in 0.1 s steps
        battery.drain(0.1, armed=True, on_ground=False, airspeed_m_s=8.0, flight_time_s=hover_s)
    assert 0.0 < battery.frac < 0.001
    battery.drain(0.2, armed=True, on_ground=False, airspeed_m_s=8.0, flight_time_s=hover_s)
    assert battery.frac == 0.0


def test_fly_sim_sizes_each_simulated_pack_by_the_missions_endurance():
    from sim.launch import flight_sim_config
    from sim.vehicle import Vehicle

    cfg = flight_sim_config(2, 47.4, 8.5, 20.0, endurance_s=(600.0, None), cruise_m_s=8.0)
    scout, other = Vehicle(0, cfg), Vehicle(1, cfg)
    assert scout.params["SIM_BAT_FLT_S"] == pytest.approx(hover_s_for(600.0, 8.0))
    assert other.params["SIM_BAT_FLT_S"] == ParamTable()["SIM_BAT_FLT_S"]  # not given: default
    with pytest.raises(ValueError, match="cruise speed"):
        flight_sim_config(1, 47.4, 8.5, 20.0, endurance_s=(600.0,))
