"""Every file a command reads fails cleanly: one line, exit 2, nothing written.

For each input -- the mission file, the area's GeoJSON, a policy checkpoint, a signing
key (fly and sim), the simulator's world (fly --sim and sim) -- and each way it can be
wrong: missing, unreadable (a folder where the file should be: the tests run as root, for
whom file modes do not block reads), not text, not valid, or of the wrong kind.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from typer.testing import CliRunner

from uavcover.cli import app

runner = CliRunner()
KEY_ENV = "UAVCOVER_SIGNING_KEY"
BINARY = bytes(range(256)) * 4  # not UTF-8 (0x80 cannot start a character)

MISSION = """\
name: inputs
area:
  {area}
grid: {{cell_size_m: 40, heading_deg: auto}}
altitude_m: 60
speed_m_s: 8
home: [47.3735, 8.5420]
team:
  - id: scout-1
    sensor: {{hfov_deg: 84}}
planners: [{planner}]
policy: {policy}
max_steps: 40
"""
POLYGON = "polygon: [[47.3769, 8.5417], [47.3790, 8.5470], [47.3745, 8.5502], [47.3731, 8.5440]]"


def _mission(tmp_path: Path, area: str = POLYGON, planner: str = "nrl", policy: str = "builtin"):
    path = tmp_path / "mission.yaml"
    path.write_text(MISSION.format(area=area, planner=planner, policy=policy))
    return path


def _fails_cleanly(args: list[str], tmp_path: Path, words: list[str], env=None) -> str:
    """Run the command; exit 2, one `error:` line holding `words`, nothing under out/."""
    result = runner.invoke(app, args, env=env)
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.output
    for word in words:
        assert word in lines[0], lines[0]
    assert not (tmp_path / "out").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out")]  # no partial folder
    return lines[0]


def _bad_file(tmp_path: Path, kind: str, name: str, wrong: bytes) -> Path:
    """A file of `kind`: missing, unreadable, not_text, or `wrong` bytes (invalid, wrong kind)."""
    path = tmp_path / name
    if kind == "unreadable":
        path.mkdir()
    elif kind == "not_text":
        path.write_bytes(BINARY)
    elif kind != "missing":
        path.write_bytes(wrong)
    return path


MISSION_CASES = {
    "missing": (b"", ["cannot read the mission file"]),
    "unreadable": (b"", ["cannot read the mission file"]),
    "not_text": (b"", ["not a text file", "UTF-8"]),
    "invalid": (b"name: [unclosed\n", ["mission.yaml:"]),
    "wrong_kind": (b'[{"type": "Feature"}]\n', ["must be a mapping"]),
}


@pytest.mark.parametrize("kind", list(MISSION_CASES))
def test_a_bad_mission_file(tmp_path: Path, kind: str) -> None:
    wrong, words = MISSION_CASES[kind]
    path = _bad_file(tmp_path, kind, "mission.yaml", wrong)
    _fails_cleanly(["plan", str(path), "--out", str(tmp_path / "out")], tmp_path, words)


GEOJSON_CASES = {
    "missing": (b"", ["area.geojson", "cannot read"]),
    "unreadable": (b"", ["area.geojson", "cannot read"]),
    "not_text": (b"", ["area.geojson", "not a text file"]),
    "invalid": (b'{"type": "FeatureCollection", "features": [', ["not valid JSON"]),
    "wrong_kind": (
        b'{"type": "FeatureCollection", "features": [{"type": "Feature", '
        b'"geometry": {"type": "Point", "coordinates": [8.54, 47.37]}}]}',
        ["no Polygon or MultiPolygon"],
    ),
    "malformed": (b'{"type": "FeatureCollection", "features": 5}', ["no Polygon"]),
}


@pytest.mark.parametrize("kind", list(GEOJSON_CASES))
def test_a_bad_geojson_area(tmp_path: Path, kind: str) -> None:
    wrong, words = GEOJSON_CASES[kind]
    _bad_file(tmp_path, kind, "area.geojson", wrong)
    path = _mission(tmp_path, area="geojson: area.geojson")
    line = _fails_cleanly(["plan", str(path), "--out", str(tmp_path / "out")], tmp_path, words)
    assert "area.geojson" in line


def _torch_file(path: Path, obj: object) -> bytes:
    import torch

    torch.save(obj, path)
    return path.read_bytes()


CHECKPOINT_CASES = {
    "missing": ["policy", "no checkpoint"],
    "unreadable": ["policy", "no checkpoint"],
    "not_text": ["policy", "not a readable checkpoint"],
    "invalid": ["policy", "not a readable checkpoint"],
    "wrong_kind": ["policy", "not a uavcover policy checkpoint"],
}


@pytest.mark.parametrize("command", ["plan", "eval"])
@pytest.mark.parametrize("kind", list(CHECKPOINT_CASES))
def test_a_bad_policy_checkpoint(tmp_path: Path, kind: str, command: str) -> None:
    wrong = b"not a checkpoint\n"
    if kind == "wrong_kind":  # a torch file, but not one `uavcover train` wrote
        wrong = _torch_file(tmp_path / "other.pt", {"weights": [1.0, 2.0]})
    path = _bad_file(tmp_path, kind, "policy.pt", wrong)
    mission = _mission(tmp_path, planner="emac", policy=str(path))
    args = ["plan", str(mission), "--out", str(tmp_path / "out")]
    if command == "eval":
        args = ["eval", "--planner", "emac", "--policy", str(path), "--trials", "1"]
    _fails_cleanly(args, tmp_path, CHECKPOINT_CASES[kind])


KEY_CASES = {
    "missing": (b"", ["--signing-key-file", "cannot read"]),
    "unreadable": (b"", ["--signing-key-file", "cannot read"]),
    "not_text": (b"", ["--signing-key-file", "neither 64 hex digits nor 32 bytes"]),
    "invalid": (b"zz" * 32, ["--signing-key-file", "64 hexadecimal digits"]),
    "wrong_kind": (b"ab" * 16, ["--signing-key-file", "16 bytes"]),  # too short for a key
}


@pytest.mark.parametrize("command", ["fly", "sim"])
@pytest.mark.parametrize("kind", list(KEY_CASES))
def test_a_bad_signing_key_file(tmp_path: Path, kind: str, command: str) -> None:
    wrong, words = KEY_CASES[kind]
    path = _bad_file(tmp_path, kind, "key", wrong)
    args = ["sim", "--signing-key-file", str(path)]
    if command == "fly":
        mission = _mission(tmp_path)
        args = ["fly", str(mission), "--sim", "--signing-key-file", str(path)]
        args += ["--out", str(tmp_path / "out")]
    line = _fails_cleanly(args, tmp_path, words)
    if kind in ("invalid", "wrong_kind"):
        assert wrong.decode() not in line  # the message names the file, never the key


@pytest.mark.parametrize("command", ["fly", "sim"])
def test_a_bad_signing_key_in_the_environment(tmp_path: Path, command: str) -> None:
    key = "12" * 31  # 31 bytes
    args = ["sim"]
    if command == "fly":
        args = ["fly", str(_mission(tmp_path)), "--sim", "--out", str(tmp_path / "out")]
    line = _fails_cleanly(args, tmp_path, [KEY_ENV, "31 bytes"], env={**os.environ, KEY_ENV: key})
    assert key not in line


def test_sim_refuses_a_key_on_the_command_line(tmp_path: Path) -> None:
    key = "ab" * 32
    line = _fails_cleanly(["sim", "--signing-key", key], tmp_path, ["--signing-key-file"])
    assert key not in line


WORLD_CASES = {
    "missing": (b"", ["world"]),
    "unreadable": (b"", ["cannot read the world file"]),
    "not_text": (b"", ["cannot read the world file"]),
    "invalid": (b'{"type": "FeatureCollection", "features": [', ["JSON"]),
    "wrong_kind": (b"[1, 2]", ["a world is a GeoJSON FeatureCollection"]),
}


@pytest.mark.parametrize("command", ["fly", "sim"])
@pytest.mark.parametrize("kind", list(WORLD_CASES))
def test_a_bad_world_file(tmp_path: Path, kind: str, command: str) -> None:
    wrong, words = WORLD_CASES[kind]
    path = _bad_file(tmp_path, kind, "world.geojson", wrong)
    args = ["sim", "--world", str(path)]
    if command == "fly":
        mission = _mission(tmp_path)
        args = ["fly", str(mission), "--sim", "--world", str(path), "--out", str(tmp_path / "out")]
    _fails_cleanly(args, tmp_path, words)
