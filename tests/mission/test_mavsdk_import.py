"""MAVSDK's own QGroundControl importer reads our .plan files item for item."""

from __future__ import annotations

import os
import socket
import threading
import time
from pathlib import Path

import pytest

from uavcover.mission.exports import read_plan

mavsdk = pytest.importorskip("mavsdk")
os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_mavsdk_imports_our_plan(small_file: Path, tmp_path: Path):
    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.mission_raw import MissionRaw
    from typer.testing import CliRunner

    from uavcover.cli import app

    out = tmp_path / "out"
    assert CliRunner().invoke(app, ["plan", str(small_file), "--out", str(out)]).exit_code == 0
    plan = out / "scout-1.plan"
    ours, _, fence = read_plan(plan)

    # MAVSDK needs a system to hang the plugin on: a pymavlink heartbeat stands in for one.
    port = _free_udp_port()
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
    stop = threading.Event()

    def beat() -> None:
        link = mavutil.mavlink_connection(
            f"udpout:127.0.0.1:{port}", source_system=1, source_component=1
        )
        while not stop.is_set():
            link.mav.heartbeat_send(2, 12, 1, 0, 3)
            time.sleep(0.1)
        link.close()

    threading.Thread(target=beat, daemon=True).start()
    try:
        system = sdk.first_autopilot(10.0)
        assert system is not None
        data = MissionRaw(system).import_qgroundcontrol_mission(str(plan))
    finally:
        stop.set()
        sdk.destroy()
    items = data.mission_items
    assert len(items) == len(ours)
    for theirs, mine in zip(items, ours, strict=True):
        assert theirs.seq == mine.seq and theirs.command == mine.command
        if mine.is_positional:
            assert (theirs.x, theirs.y) == (mine.x, mine.y)
            assert theirs.z == pytest.approx(mine.z)
    n_fence = sum(len(p["polygon"]) for p in fence["polygons"])
    assert len(data.geofence_items) == n_fence
