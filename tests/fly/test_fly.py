"""`uavcover fly` end to end on the simulator (real UDP on loopback, 20x speed-up, wind)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from typer.testing import CliRunner

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil

from uavcover.cli import app

TINY = str(Path(__file__).with_name("tiny.yaml"))
runner = CliRunner()


def _fly(tmp_path: Path, *args: str, env: dict | None = None) -> dict:
    out = tmp_path / "run"
    res = runner.invoke(
        app, ["fly", TINY, "--sim", "--speedup", "20", "--out", str(out), "--json", *args], env=env
    )
    assert res.exit_code == 0, res.output
    return json.loads(res.output.strip().splitlines()[-1])


def _validate_log(path: Path, official: Path | None) -> None:
    """Every message against the official Foxglove schemas where given (ours for the rest)."""
    from jsonschema import Draft202012Validator
    from mcap.reader import make_reader

    from uavcover.record.schemas import SCHEMAS

    seen = set()
    with open(path, "rb") as f:
        for schema, _, message in make_reader(f).iter_messages():
            name = schema.name
            if name.startswith("foxglove.") and official is not None:
                ref = json.loads((official / f"{name.split('.', 1)[1]}.json").read_text())
            else:
                ref = SCHEMAS[name]
            data = json.loads(message.data)
            Draft202012Validator(ref).validate(data)
            Draft202012Validator(json.loads(schema.data)).validate(data)
            seen.add(name)
    assert seen == set(SCHEMAS)


def test_static_flight_with_a_vehicle_killed_mid_mission(tmp_path, official_schemas_or_none):
    o = _fly(tmp_path, "--kill", "b@30", "--loss-timeout", "1.5")
    assert o["completed"] and o["covered_fraction"] == 1.0
    assert len(o["losses"]) == 1 and o["losses"][0].startswith("b:")
    assert o["replans"] >= 1
    log = o["log"]
    res = runner.invoke(app, ["inspect", log, "--export-tlog", str(tmp_path / "f.tlog")])
    assert res.exit_code == 0, res.output
    assert "flight:      static (lawnmower), area covered" in res.output
    assert "lost b: no heartbeat" in res.output
    _validate_log(Path(log), official_schemas_or_none)
    tlog = mavutil.mavlink_connection(str(tmp_path / "f.tlog"))
    kinds = set()
    while (m := tlog.recv_match()) is not None:
        kinds.add(m.get_type())
    assert {"HEARTBEAT", "GLOBAL_POSITION_INT", "MISSION_ITEM_INT", "COMMAND_ACK"} <= kinds


def test_reactive_flight_with_a_vehicle_killed_mid_mission(tmp_path):
    o = _fly(tmp_path, "--mode", "reactive", "--planner", "frontier", "--kill", "b@30",
             "--loss-timeout", "1.5")  # fmt: skip
    assert o["completed"] and o["covered_fraction"] == 1.0
    assert len(o["losses"]) == 1 and o["replans"] == 0


def test_signed_flight(tmp_path):
    key = bytes(range(32)).hex()
    o = _fly(tmp_path, "--time-limit", "40", env={"UAVCOVER_SIGNING_KEY": key})
    assert not o["losses"] and o["covered_fraction"] > 0.2
    # the key is in no message, metadata record or attachment of the log
    from mcap.reader import make_reader

    with open(o["log"], "rb") as f:
        reader = make_reader(f)
        texts = [m.data for _, _, m in reader.iter_messages()]
        texts += [json.dumps(m.metadata).encode() for m in reader.iter_metadata()]
        texts += [a.data for a in reader.iter_attachments()]
    assert len(texts) > 100
    assert not [t for t in texts if key.encode() in t or bytes(range(32)) in t]


@pytest.mark.parametrize(
    "args, message",
    [
        (["--sim", "--mode", "bogus"], "--mode"),
        (["--sim", "--kill", "zz@3"], "--kill"),
        (["--sim", "--connect", "udpin:0.0.0.0:14550"], "not both"),
        (["--kill", "a@3", "--connect", "udpin:0.0.0.0:14550"], "--kill"),
        (["--sim", "--speedup", "0"], "--speedup"),
        (["--sim", "--sim-autopilot", "inav"], "--sim-autopilot"),
        (["--sim-autopilot", "ardupilot", "--connect", "udpin:0.0.0.0:14550"], "--sim-autopilot"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path, args, message):
    res = runner.invoke(app, ["fly", TINY, "--out", str(tmp_path / "x"), *args])
    assert res.exit_code == 2 and message in res.output and "error:" in res.output
    assert not (tmp_path / "x").exists()


def test_bad_signing_key_env(tmp_path):
    res = runner.invoke(
        app,
        ["fly", TINY, "--sim", "--out", str(tmp_path / "x")],
        env={"UAVCOVER_SIGNING_KEY": "12"},
    )
    assert (
        res.exit_code == 2
        and "UAVCOVER_SIGNING_KEY" in res.output
        and "12" not in res.output.split(":")[-1]
    )


def test_ctrl_c_sends_every_vehicle_home_and_finishes_the_log(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "run"
    # At 4x the tiny flight lasts about 30 s of wall time; Ctrl-C comes 3 s after the log
    # appears, long before the end, however slow the start (imports, compiling) was.
    proc = subprocess.Popen(
        [sys.executable, "-m", "uavcover.cli", "fly", TINY, "--sim", "--speedup", "4",
         "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        # A runner started in the background ignores SIGINT, and children inherit that:
        # give the flight the default disposition a terminal's Ctrl-C would meet.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )  # fmt: skip
    log = out / "flight.mcap"
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline and not log.exists():
        time.sleep(0.2)
    time.sleep(3.0)
    proc.send_signal(signal.SIGINT)
    output, _ = proc.communicate(timeout=60)
    assert proc.returncode == 130, output
    res = runner.invoke(app, ["inspect", str(log), "--json"])
    assert res.exit_code == 0, res.output  # a finished log (footer written), not recovered
    summary = json.loads(res.output)
    assert summary["flight"]["interrupted"] is True
    assert summary["flight"]["end_reason"] == "interrupted (Ctrl-C)"


def test_fly_on_connect_urls(tmp_path):
    from sim import PortPlan, SimConfig, Simulator

    config = SimConfig(vehicles=2, speedup=20, ports=PortPlan.ephemeral(),
                       home_lat_deg=47.39775, home_lon_deg=8.54565)  # fmt: skip
    with Simulator(config) as s:
        urls = [x for e in s.endpoints for x in ("--connect", e.url)]
        out = tmp_path / "run"
        res = runner.invoke(app, ["fly", TINY, *urls, "--out", str(out), "--json"])
    assert res.exit_code == 0, res.output
    o = json.loads(res.output.strip().splitlines()[-1])
    assert o["completed"] and not o["losses"]
