"""The planning log: every message valid against the official Foxglove schemas; inspect on
finished, truncated and killed-while-writing logs (recovery, exit code 3)."""

from __future__ import annotations

import base64
import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from jsonschema import Draft202012Validator
from mcap.reader import make_reader
from mission.conftest import SMALL
from mission.fakes import walk_factory
from typer.testing import CliRunner

from uavcover.cli import app
from uavcover.mission import parse_mission
from uavcover.mission.plan import plan_mission
from uavcover.record import SCHEMAS, LogWriter, read_summary

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def planned(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("plan") / "out"
    mission = parse_mission(SMALL.replace("planners: [nrl]", "planners: [nrl, frontier]"))
    plan_mission(
        mission,
        out,
        planners=["walk", "walk2"],
        planner_factory=walk_factory,
        provenance={"git_revision": "test"},
    )
    return out


def _validators(official: Path) -> dict[str, Draft202012Validator]:
    out = {}
    for name in SCHEMAS:
        if name.startswith("foxglove."):
            schema = json.loads((official / f"{name.split('.', 1)[1]}.json").read_text())
        else:
            schema = SCHEMAS[name]
        out[name] = Draft202012Validator(schema)
    return out


def test_every_message_validates_against_the_official_schemas(
    planned: Path, official_schemas: Path
):
    validators = _validators(official_schemas)
    seen: dict[str, int] = {}
    with open(planned / "plan.mcap", "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages():
            assert schema.encoding == "jsonschema" and channel.message_encoding == "json"
            data = json.loads(message.data)
            validators[schema.name].validate(data)
            # our own definition agrees with the official one
            Draft202012Validator(json.loads(schema.data)).validate(data)
            if "timestamp" in data:
                stamp = data["timestamp"]
                assert message.log_time == stamp["sec"] * 10**9 + stamp["nsec"]
            if schema.name == "foxglove.Grid":
                raw = base64.b64decode(data["data"])
                assert len(raw) == data["row_stride"] * (len(raw) // data["row_stride"])
                assert data["row_stride"] == data["column_count"] * data["cell_stride"]
            if schema.name == "foxglove.GeoJSON":
                fc = json.loads(data["geojson"])
                assert fc["type"] == "FeatureCollection"
            seen[schema.name] = seen.get(schema.name, 0) + 1
        summary = reader.get_summary()
        attachments = list(reader.iter_attachments())
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    assert set(seen) == set(SCHEMAS) - {"uavcover.MavlinkFrame"}  # raw frames: flight logs
    assert [a.name for a in attachments] == ["mission.yaml"]
    assert attachments[0].data.decode() == SMALL.replace(
        "planners: [nrl]", "planners: [nrl, frontier]"
    )
    assert metadata["uavcover.provenance"]["git_revision"] == "test"
    assert json.loads(metadata["uavcover.run"]["task"])["collision"] == "stop"
    topics = {c.topic for c in summary.channels.values()}
    for p in ("walk", "walk2"):
        assert {
            f"/plan/{p}/scout-1/fix",
            f"/plan/{p}/mapper-1/fix",
            f"/plan/{p}/stats",
            f"/plan/{p}/coverage",
        } <= topics
    assert {"/mission/geojson", "/log"} <= topics


def test_inspect_a_finished_log(planned: Path):
    result = CliRunner().invoke(app, ["inspect", str(planned / "plan.mcap"), "--json"])
    assert result.exit_code == 0, result.output
    s = json.loads(result.output)
    assert s["recovered"] is False
    assert s["messages"] == sum(c["count"] for c in s["channels"])
    assert {"topic", "schema", "count"} <= set(s["channels"][0])
    names = [p["name"] for p in s["planners"]]
    assert names == ["walk", "walk2"]
    for p in s["planners"]:
        assert 0 < p["coverage_final"] <= 1
        assert p["path_length_m"] > 0
        assert "completion_step" in p
    text = CliRunner().invoke(app, ["inspect", str(planned / "plan.mcap")])
    assert text.exit_code == 0
    assert "messages:" in text.output and "mission outcome:" in text.output


def test_inspect_a_truncated_log_recovers_with_exit_3(planned: Path, tmp_path: Path):
    data = (planned / "plan.mcap").read_bytes()
    full = read_summary(planned / "plan.mcap")["messages"]
    with open(planned / "plan.mcap", "rb") as f:
        last = max(make_reader(f).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: last.chunk_start_offset + last.chunk_length // 2])
    plot = tmp_path / "cov.png"
    result = CliRunner().invoke(app, ["inspect", str(cut), "--json", "--plot", str(plot)])
    assert result.exit_code == 3, result.output
    s = json.loads(result.output)
    assert s["recovered"] is True
    assert 0 <= s["messages"] < full
    assert plot.stat().st_size > 0
    text = CliRunner().invoke(app, ["inspect", str(cut)])
    assert text.exit_code == 3
    assert f"recovered {s['messages']} messages" in text.output


WRITER = textwrap.dedent("""\
    import os, signal, sys
    from uavcover.record import LogWriter, stamp
    w = LogWriter(sys.argv[1], flush_every_messages=100, flush_every_s=3600)
    for i in range(1050):
        t = 10**18 + i * 10**8
        w.write("/log", "foxglove.Log", {"timestamp": stamp(t), "level": 2, "message": str(i),
                "name": "t", "file": "", "line": 0}, t)
    os.kill(os.getpid(), signal.SIGKILL)
    """)


def test_inspect_a_log_killed_while_writing(tmp_path: Path):
    log = tmp_path / "killed.mcap"
    proc = subprocess.run([sys.executable, "-c", WRITER, str(log)], cwd=ROOT)
    assert proc.returncode == -signal.SIGKILL
    s = read_summary(log)
    assert s["recovered"] is True
    assert s["messages"] == 1000  # exactly what was flushed; the open chunk is lost
    result = CliRunner().invoke(app, ["inspect", str(log)])
    assert result.exit_code == 3
    assert "recovered 1000 messages" in result.output


def test_a_writer_flushes_on_time(tmp_path: Path, monkeypatch):
    clock = [0.0]
    monkeypatch.setattr("uavcover.record.writer.time.monotonic", lambda: clock[0])
    w = LogWriter(tmp_path / "x.mcap", flush_every_s=1.0, flush_every_messages=10**9)
    msg = {
        "timestamp": {"sec": 1, "nsec": 0},
        "level": 2,
        "message": "m",
        "name": "",
        "file": "",
        "line": 0,
    }
    w.write("/log", "foxglove.Log", msg, 10**9)
    clock[0] = 2.0
    w.write("/log", "foxglove.Log", msg, 2 * 10**9)  # more than a second later: flushed
    assert read_summary(tmp_path / "x.mcap")["messages"] == 2
    w.close()
    assert read_summary(tmp_path / "x.mcap")["recovered"] is False


def test_inspect_refuses_a_non_mcap_file(tmp_path: Path):
    f = tmp_path / "x.mcap"
    f.write_text("hello")
    result = CliRunner().invoke(app, ["inspect", str(f)])
    assert result.exit_code == 2
    assert len(result.output.strip().splitlines()) == 1
    assert os.path.exists(f)


@pytest.mark.slow
def test_a_plan_killed_half_way_leaves_a_recoverable_log(tmp_path: Path):
    import time

    out = tmp_path / "out"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "from uavcover.cli import main; main()",
            "plan",
            str(ROOT / "missions/large.yaml"),
            "--out",
            str(out),
            "--quiet",
        ],
        cwd=ROOT,
    )
    log = None
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        found = list(tmp_path.glob(".out.partial-*/plan.mcap"))
        if found and found[0].stat().st_size > 50_000:
            log = found[0]
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert log is not None, "the run ended before the log grew"
    assert not out.exists()
    s = read_summary(log)
    assert s["recovered"] is True and s["messages"] > 0
    result = CliRunner().invoke(app, ["inspect", str(log)])
    assert result.exit_code == 3


def test_coverage_grid_is_geo_referenced_like_the_grid_frame(planned: Path):
    import math

    import numpy as np

    from uavcover.mission.site import build_site

    site = build_site(parse_mission(SMALL))
    g = site.grid
    with open(planned / "plan.mcap", "rb") as f:
        msgs = [
            json.loads(m.data)
            for _, _, m in make_reader(f).iter_messages(topics=["/plan/walk/coverage"])
        ]
    first, last = msgs[0], msgs[-1]
    assert first["column_count"] == g.cols and first["cell_size"] == {"x": g.cell_m, "y": g.cell_m}
    e, n = g.grid_to_local(g.rows, 0)
    assert first["pose"]["position"]["x"] == pytest.approx(float(e))
    assert first["pose"]["position"]["y"] == pytest.approx(float(n))
    q = first["pose"]["orientation"]
    yaw = 2 * math.atan2(q["z"], q["w"])
    assert math.degrees(yaw) == pytest.approx(-g.heading_deg)
    # Foxglove row 0 is our last row: the flipped values lie on the area mask
    values = np.frombuffer(base64.b64decode(last["data"]), np.uint8).reshape(g.rows, g.cols)
    ours = values[::-1]
    assert np.all(site.area[ours > 0])
    assert (ours == 2).sum() > (np.frombuffer(base64.b64decode(first["data"]), np.uint8) == 2).sum()
