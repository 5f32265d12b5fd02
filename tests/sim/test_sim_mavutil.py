"""The simulator in real-time mode driven by pymavlink's mavutil, as MAVProxy and most
scripts connect: `udpin:` on the port the vehicle sends to, PX4 SITL style."""

from __future__ import annotations

import math
import os
import socket
import time

import pytest

from sim import PortPlan, SimConfig, Simulator

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.timeout(60)
def test_mavutil_ground_uploads_arms_and_flies_a_mission() -> None:
    port = _free_udp_port()
    config = SimConfig(
        speedup=20.0,
        ports=PortPlan(
            offboard_bind_base=0,
            offboard_remote_base=port,
            gcs_bind_base=None,
            gcs_remote_port=None,
        ),
    )
    conn = mavutil.mavlink_connection(
        f"udpin:127.0.0.1:{port}", source_system=255, source_component=190
    )
    try:
        with Simulator(config) as sim:
            v = sim.vehicles[0]
            hb = conn.wait_heartbeat(timeout=5)
            assert hb is not None and conn.target_system == 1
            assert hb.autopilot == mavutil.mavlink.MAV_AUTOPILOT_PX4
            assert conn.flightmode == "LOITER"  # mavutil names PX4 AUTO.LOITER (hold) so

            lat, lon = v.home_lat_deg, v.home_lon_deg
            d = 25.0 / 111_320.0
            points = [(lat + d, lon), (lat + d, lon + d)]
            conn.mav.mission_count_send(1, 1, len(points), 0)
            while True:
                m = conn.recv_match(
                    type=["MISSION_REQUEST_INT", "MISSION_ACK"], blocking=True, timeout=3
                )
                assert m is not None
                if m.get_type() == "MISSION_ACK":
                    assert m.type == 0
                    break
                a, b = points[m.seq]
                conn.mav.mission_item_int_send(
                    1,
                    1,
                    m.seq,
                    6,
                    16,
                    int(m.seq == 0),
                    1,
                    0,
                    2,
                    0,
                    math.nan,
                    round(a * 1e7),
                    round(b * 1e7),
                    10.0,
                    0,
                )
            conn.arducopter_arm()
            assert conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=3).result == 0
            conn.set_mode_px4("MISSION", None, None)
            reached = set()
            t_end = time.monotonic() + 30
            while len(reached) < 2 and time.monotonic() < t_end:
                m = conn.recv_match(type="MISSION_ITEM_REACHED", blocking=True, timeout=1)
                if m is not None:
                    reached.add(m.seq)
            assert reached == {0, 1}
            conn.recv_match(type="HEARTBEAT", blocking=True, timeout=3)
            assert conn.flightmode == "MISSION" and conn.motors_armed()
    finally:
        conn.close()


@pytest.mark.timeout(30)
def test_mavutil_udpout_to_the_endpoint_url() -> None:
    config = SimConfig(vehicles=2, speedup=5.0, ports=PortPlan.ephemeral())
    with Simulator(config) as sim:
        url = sim.endpoints[1].url
        assert url.startswith("udpout:127.0.0.1:")
        conn = mavutil.mavlink_connection(url, source_system=255, source_component=190)
        try:
            conn.mav.heartbeat_send(6, 8, 0, 0, 0)  # udpout: the vehicle learns us from this
            hb = conn.wait_heartbeat(timeout=5)
            assert hb is not None and hb.get_srcSystem() == 2
        finally:
            conn.close()
