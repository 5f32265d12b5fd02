"""The example mission through its world (`make test-slow`): what docs/fly.md measures.

missions/example.yaml at 60 m through missions/worlds/example-world.geojson (five
footprints taller than 60 m, one 21 m school), 20x, as in the docs' table.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner
from world_audit import audit

from uavcover.cli import app

ROOT = Path(__file__).resolve().parents[2]
MISSION = str(ROOT / "missions" / "example.yaml")
WORLD = str(ROOT / "missions" / "worlds" / "example-world.geojson")
runner = CliRunner()


def _fly(tmp_path: Path, *args: str) -> dict:
    res = runner.invoke(
        app,
        ["fly", MISSION, "--sim", "--world", WORLD, "--speedup", "20", "--loss-timeout", "1",
         "--out", str(tmp_path / "run"), "--json", *args],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    return json.loads(res.output.strip().splitlines()[-1])


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["reactive", "static"])
def test_emac_covers_the_example_through_its_world_and_brings_everyone_home(tmp_path, mode):
    o = _fly(tmp_path, "--mode", mode, "--planner", "emac")
    assert o["covered_fraction"] >= 0.99 and o["losses"] == [] and o["sim_lost"] == {}
    assert o["obstacles"]["cells"] >= 10
    a = audit(o["log"], MISSION, WORLD)
    assert a["in_obstacle"] == 0 and a["in_no_fly"] == 0 and a["fixes"] > 1000
    assert all(e["from_home_m"] < 3.0 and e["alt_m"] < 0.5 for e in a["last"].values()), a


@pytest.mark.slow
def test_static_missions_flown_blind_lose_vehicles_to_the_obstacles(tmp_path):
    o = _fly(tmp_path, "--mode", "static", "--planner", "emac", "--ignore-obstacles")
    # two or three of the three in every run so far; the survivors' re-plans may still
    # cover the area (with the generalist, its last survivor once did, then flew into a
    # building on its straight way home): what blind flight costs is the vehicles
    assert len(o["sim_lost"]) >= 2, o
    assert all(w.startswith("collision") for w in o["sim_lost"].values())
    assert len(o["losses"]) == len(o["sim_lost"]) and o["obstacles"]["cells"] == 0
