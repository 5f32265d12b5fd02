"""The shipped examples plan end to end; every waypoint is inside the area and outside the zones."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import shapely
from typer.testing import CliRunner

from uavcover.cli import app
from uavcover.mission import load_mission
from uavcover.mission.exports import read_plan
from uavcover.mission.items import MAV_CMD_NAV_WAYPOINT
from uavcover.mission.plan import plan_mission
from uavcover.mission.site import build_site

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = sorted((ROOT / "missions").glob("*.yaml"))


def test_examples_exist():
    names = {p.stem for p in EXAMPLES}
    assert {"example", "large", "geojson-quarry"} <= names
    ex = load_mission(ROOT / "missions/example.yaml")
    assert len(ex.team) == 3 and len(ex.no_fly) >= 1
    assert len({(v.hfov_deg, v.footprint_m) for v in ex.team}) == 2
    large = load_mission(ROOT / "missions/large.yaml")
    site = build_site(large)
    assert len(large.team) == 6 and large.cell_size_m == 10
    assert site.area_local.area >= 1e6


def _check_outputs(out: Path, mission) -> None:
    summary = json.loads((out / "summary.json").read_text())
    planners = [row["planner"] for row in summary["planners"]]
    assert planners == list(mission.planners)
    zones = list(mission.no_fly)
    for planner in planners:
        for v in mission.team:
            items, home, _ = read_plan(out / planner / f"{v.id}.plan")
            assert home == pytest.approx(v.launch)
            wps = [it for it in items if it.command == MAV_CMD_NAV_WAYPOINT]
            assert wps, (planner, v.id)
            pts = shapely.points([(it.lon_deg, it.lat_deg) for it in wps])
            assert shapely.contains(mission.area, pts).all(), (planner, v.id)
            for z in zones:
                assert not shapely.intersects(z, pts).any(), (planner, v.id)
            lines = (
                shapely.LineString([(it.lon_deg, it.lat_deg) for it in wps])
                if len(wps) > 1
                else None
            )
            for z in zones:
                assert lines is None or not (lines.intersects(z) and not lines.touches(z))
            assert (out / planner / f"{v.id}.waypoints").read_text().startswith("QGC WPL 110\n")
            assert (out / f"{v.id}.plan").exists()
    assert (out / "plans.png").stat().st_size > 10_000
    assert (out / "plan.mcap").stat().st_size > 0
    fc = json.loads((out / "mission.geojson").read_text())
    assert fc["type"] == "FeatureCollection"


@pytest.mark.parametrize("name", ["example", "geojson-quarry"])
def test_example_plans_inside_the_area_and_outside_the_zones(tmp_path: Path, name: str):
    src = ROOT / "missions" / f"{name}.yaml"
    out = tmp_path / "out"
    result = CliRunner().invoke(app, ["plan", str(src), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert "coverage" in result.output
    _check_outputs(out, load_mission(src))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no partial directories


@pytest.mark.slow
def test_large_example_plans_inside_the_area_and_outside_the_zones(tmp_path: Path):
    mission = load_mission(ROOT / "missions/large.yaml")
    plan_mission(mission, tmp_path / "out")
    _check_outputs(tmp_path / "out", mission)


def test_a_failed_safety_check_writes_nothing(small_file: Path, tmp_path: Path):
    small_file.write_text(small_file.read_text().replace("altitude_m: 60", "altitude_m: 150"))
    out = tmp_path / "new" / "folders" / "out"
    result = CliRunner().invoke(app, ["plan", str(small_file), "--out", str(out)])
    assert result.exit_code == 2, result.output
    assert "150 m is outside the limits [5, 120] m" in result.output  # refused at load
    assert len(result.output.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mission.yaml"]


def test_emac_plans_with_the_builtin_policy(small_file: Path, tmp_path: Path):
    out = tmp_path / "o"
    result = CliRunner().invoke(
        app, ["plan", str(small_file), "--out", str(out), "--planner", "emac"]
    )
    assert result.exit_code == 0, result.output
    assert "emac" in result.output
    assert list(out.glob("*.plan")) and list(out.glob("*.waypoints"))


def test_a_missing_policy_checkpoint_is_a_one_line_error(small_file: Path, tmp_path: Path):
    small_file.write_text(small_file.read_text() + "policy: no-such-policy.pt\n")
    result = CliRunner().invoke(
        app, ["plan", str(small_file), "--out", str(tmp_path / "o"), "--planner", "emac"]
    )
    assert result.exit_code == 2
    assert "policy:" in result.output and "no-such-policy.pt" in result.output
    assert len(result.output.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_out_dir_that_is_not_empty_is_refused(small_file: Path, tmp_path: Path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("x")
    result = CliRunner().invoke(app, ["plan", str(small_file), "--out", str(out)])
    assert result.exit_code == 2
    assert "not empty" in result.output
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]


def test_co_located_launches_get_distinct_cells(small_text: str):
    from uavcover.mission import parse_mission

    text = small_text.replace("    launch: [47.3733, 8.5425]\n", "")
    site = build_site(parse_mission(text))
    assert len({tuple(c) for c in site.starts.tolist()}) == 2


def _emac_covers(path: Path, tmp_path: Path) -> None:
    """EMAC covers the mission in full, and neither its steps to full coverage nor its
    longest vehicle time is worse than frontier's (the plan search is seeded)."""
    mission = load_mission(path)
    result = plan_mission(mission, tmp_path / "out", planners=["emac", "frontier"])
    emac, frontier = result.runs["emac"].row(), result.runs["frontier"].row()
    assert emac["coverage"] == 1.0, (path.name, emac)
    assert emac["steps_to_full_coverage"] <= frontier["steps_to_full_coverage"], (emac, frontier)
    assert emac["longest_vehicle_time_s"] <= frontier["longest_vehicle_time_s"], (emac, frontier)


SHIPPED = [p for p in EXAMPLES if p.name != "large.yaml"] + sorted(
    (ROOT / "missions/worlds").glob("*.yaml")
)


@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_the_builtin_emac_beats_frontier_on_every_shipped_mission(tmp_path: Path, path: Path):
    _emac_covers(path, tmp_path)


@pytest.mark.slow
def test_the_builtin_emac_beats_frontier_on_the_large_mission(tmp_path: Path):
    _emac_covers(ROOT / "missions/large.yaml", tmp_path)
