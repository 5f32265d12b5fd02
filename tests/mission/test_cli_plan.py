"""`uavcover plan --json`, `--planner`, and `uavcover bench plan` on a small mission."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from typer.testing import CliRunner

from uavcover.cli import app
from uavcover.mission.items import corner_cells


def test_plan_json_with_planner_override(small_file: Path, tmp_path: Path):
    out = tmp_path / "out"
    result = CliRunner().invoke(
        app,
        [
            "plan",
            str(small_file),
            "--out",
            str(out),
            "--json",
            "--planner",
            "lawnmower",
            "--planner",
            "nrl",
        ],
    )
    assert result.exit_code == 0, result.output
    doc = json.loads(result.output)
    assert [p["planner"] for p in doc["planners"]] == ["lawnmower", "nrl"]
    for row in doc["planners"]:
        assert {
            "steps_to_full_coverage",
            "coverage",
            "path_length_km",
            "mission_time_s",
            "longest_vehicle_time_s",
            "waypoints",
        } <= set(row)
    assert set(doc["timings_s"]) == {"rasterize", "plan:lawnmower", "plan:nrl", "convert", "write"}
    assert (out / "lawnmower" / "scout-1.plan").exists() and (out / "scout-1.plan").exists()


def test_bench_plan_reports_every_phase(small_file: Path):
    result = CliRunner().invoke(
        app, ["bench", "plan", str(small_file), "--no-end-to-end", "--json"]
    )
    assert result.exit_code == 0, result.output
    doc = json.loads(result.output)
    phases = doc["results"][0]["phases_s"]
    assert list(phases) == ["load", "rasterize", "plan:nrl", "convert", "write"]
    assert all(v >= 0 for v in phases.values())


@given(
    st.lists(
        st.sampled_from([(-1, 0), (1, 0), (0, 1), (0, -1), (1, 1), (-1, -1)]),
        min_size=0,
        max_size=40,
    )
)
def test_corner_cells_keep_ends_and_every_turn(moves):
    path = np.cumsum(np.array([(50, 50), *moves], dtype=np.int64).reshape(-1, 2), axis=0)
    # merge repeats as Episodes.paths does (a no-move never reaches the converter)
    corners = corner_cells(path)
    assert corners[0].tolist() == path[0].tolist()
    assert corners[-1].tolist() == path[-1].tolist()
    # re-expanding every leg cell by cell gives the path back
    rebuilt = [path[0]]
    for a, b in itertools.pairwise(corners):
        d = b - a
        n = int(np.max(np.abs(d)))
        step = d // max(n, 1)
        assert np.array_equal(step * n, d)  # a leg is one straight 8-direction run
        rebuilt += [a + step * i for i in range(1, n + 1)]
    assert np.array_equal(np.array(rebuilt), path)
