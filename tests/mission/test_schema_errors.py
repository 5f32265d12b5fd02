"""Malformed mission files: each is refused with exit code 2, one line, and no output files."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from typer.testing import CliRunner

from uavcover.cli import app
from uavcover.errors import MissionError
from uavcover.mission import parse_mission

from .conftest import SMALL

BOWTIE = "[[47.3769, 8.5417], [47.3745, 8.5502], [47.3790, 8.5470], [47.3731, 8.5440]]"
AREA = "[[47.3769, 8.5417], [47.3790, 8.5470], [47.3745, 8.5502], [47.3731, 8.5440]]"


def _sub(old: str, new: str) -> str:
    assert old in SMALL, old
    return SMALL.replace(old, new, 1)


# (case, file text, expected "LINE field.path" prefix, a word of the problem)
CASES = [
    (
        "hfov out of range",
        _sub("hfov_deg: 100", "hfov_deg: 190"),
        "16 team[1].sensor.hfov_deg",
        "must be between 1 and 179",
    ),
    (
        "unknown key",
        _sub("altitude_m: 60", "altitude_m: 60\naltitud_m: 70"),
        "10 altitud_m",
        "unknown key",
    ),
    ("missing required", _sub("speed_m_s: 8\n", ""), "1 speed_m_s", "required"),
    ("wrong type", _sub("altitude_m: 60", "altitude_m: high"), "9 altitude_m", "number"),
    (
        "bad latitude",
        _sub("home: [47.3735, 8.5420]", "home: [147.3735, 8.5420]"),
        "11 home[0]",
        "between -90 and 90",
    ),
    (
        "too few points",
        _sub(AREA, "[[47.3769, 8.5417], [47.3790, 8.5470]]"),
        "3 area.polygon",
        "at least 3",
    ),
    ("self-intersecting", _sub(AREA, BOWTIE), "3 area.polygon", "self-intersecting"),
    (
        "zero area",
        _sub(AREA, "[[47.37, 8.54], [47.38, 8.55], [47.39, 8.56]]"),
        "3 area.polygon",
        "zero area",
    ),
    (
        "no-fly outside",
        _sub(
            "[[47.3760, 8.5450], [47.3765, 8.5460], [47.3755, 8.5465]]",
            "[[47.3860, 8.5450], [47.3865, 8.5460], [47.3855, 8.5465]]",
        ),
        "5 no_fly[0]",
        "outside the area",
    ),
    (
        "both sensor kinds",
        _sub("hfov_deg: 84}", "hfov_deg: 84, footprint_m: 90}"),
        "14 team[0].sensor",
        "exactly one",
    ),
    (
        "unknown planner",
        _sub("planners: [nrl]", "planners: [nrl, astar]"),
        "18 planners[1]",
        "unknown planner",
    ),
    ("duplicate id", _sub("id: mapper-1", "id: scout-1"), "15 team[1].id", "duplicate"),
    (
        "bad heading",
        _sub("heading_deg: auto", "heading_deg: north"),
        "8 grid.heading_deg",
        "'auto' or a number",
    ),
    ("cell size", _sub("cell_size_m: 40", "cell_size_m: 0"), "7 grid.cell_size_m", "between"),
    ("yaml syntax", _sub("speed_m_s: 8", "speed_m_s: [8"), "", ""),
    (
        "empty team",
        _sub(SMALL[SMALL.index("team:") : SMALL.index("planners:")], "team: []\n"),
        "12 team",
        "at least 1",
    ),
    (
        "launch in no-fly",
        _sub("launch: [47.3733, 8.5425]", "launch: [47.3760, 8.5457]"),
        "17 team[1].launch",
        "no-fly",
    ),
    (
        "grid too fine",
        _sub("cell_size_m: 40", "cell_size_m: 0.5"),
        "7 grid.cell_size_m",
        "use a cell size of at least",
    ),
    (
        "plan_rollouts not a number",
        _sub("max_steps: 60", "max_steps: 60\nplan_rollouts: many"),
        "20 plan_rollouts",
        "must be 'auto' or a whole number",
    ),
    (
        "plan_rollouts out of range",
        _sub("max_steps: 60", "max_steps: 60\nplan_rollouts: 0"),
        "20 plan_rollouts",
        "between 1 and 256",
    ),
    (
        "unknown plan_objective",
        _sub("max_steps: 60", "max_steps: 60\nplan_objective: fastest"),
        "20 plan_objective",
        "last_landing",
    ),
    (
        "missing geojson",
        _sub(f"polygon: {AREA}", "geojson: nowhere.geojson"),
        "3 area.geojson",
        "cannot read",
    ),
]


@pytest.mark.parametrize(("case", "text", "where", "problem"), CASES, ids=[c[0] for c in CASES])
def test_malformed_file_exits_2_with_one_line_and_writes_nothing(
    tmp_path: Path, case: str, text: str, where: str, problem: str
) -> None:
    src = tmp_path / "mission.yaml"
    src.write_text(text)
    out = tmp_path / "out"
    result = CliRunner().invoke(app, ["plan", str(src), "--out", str(out)])
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1, result.output
    line = lines[0]
    assert line.startswith("error: mission.yaml:"), line
    if where:
        assert line.startswith(f"error: mission.yaml:{where}: "), line
    assert problem in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mission.yaml"]


def test_the_issue_example_message_exactly() -> None:
    text = _sub("hfov_deg: 100", "hfov_deg: 0")
    with pytest.raises(MissionError) as err:
        parse_mission(text)
    assert (
        str(err.value)
        == "mission.yaml:16 team[1].sensor.hfov_deg: must be between 1 and 179, got 0"
    )


def test_geojson_area_with_hole_and_multipolygon(tmp_path: Path) -> None:
    ring = [[8.5417, 47.3769], [8.5470, 47.3790], [8.5502, 47.3745], [8.5440, 47.3731]]
    hole = [[8.5450, 47.3760], [8.5460, 47.3765], [8.5465, 47.3755]]
    other = [[8.5600, 47.3760], [8.5620, 47.3760], [8.5620, 47.3775], [8.5600, 47.3775]]
    fc = {
        "type": "FeatureCollection",
        "features": [
            {
                "type": "Feature",
                "properties": {},
                "geometry": {
                    "type": "MultiPolygon",
                    "coordinates": [[ring + ring[:1], hole + hole[:1]], [other + other[:1]]],
                },
            }
        ],
    }
    (tmp_path / "a.geojson").write_text(json.dumps(fc))
    text = _sub(f"polygon: {AREA}", "geojson: a.geojson")
    m = parse_mission(text, base_dir=tmp_path)
    assert m.area.geom_type == "MultiPolygon"
    assert len(m.area.geoms[0].interiors) == 1
    assert re.match(r"small-test", m.name)


def test_every_registered_planner_is_a_valid_mission_planner() -> None:
    """The registry is the one list of names: learned planners (iac, iql) and optimal too."""
    from uavcover.mission.load import find_planner
    from uavcover.planners import planner_names

    for name in ["iac", "iql", "emac", "optimal"]:
        mission = parse_mission(_sub("planners: [nrl]", f"planners: [{name}, nrl]"))
        assert mission.planners[0] == name
    find_planner("iac")
    assert {"nrl", "frontier", "emac", "iac", "iql", "optimal"} <= set(planner_names())
    with pytest.raises(MissionError, match=r"choose from .*iac"):
        parse_mission(_sub("planners: [nrl]", "planners: [astar]"))
