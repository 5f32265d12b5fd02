"""`uavcover bench sim`: N vehicles flying missions with full telemetry, as fast as one
thread can run them; prints the real-time factor (simulated seconds per wall second).

Everything a real run does happens: physics with wind, the navigator, telemetry packed
(and signed, if asked) and sent over loopback UDP to a ground socket that drains it.
Missions are installed in-process so that the figure measures the simulator, not a
ground station.
"""

from __future__ import annotations

import math
import socket
import time

from sim.config import PortPlan, SimConfig, WindConfig
from sim.mav import mavlink
from sim.mission_server import MISSION, MissionItem
from sim.modes import Mode
from sim.server import Simulator

__all__ = ["bench_sim", "print_report", "square_mission"]


def square_mission(
    lat_deg: float, lon_deg: float, side_m: float, alt_m: float, laps: int = 1
) -> list[MissionItem]:
    """Takeoff, `laps` squares of `side_m` north-east of the point, RTL (relative-alt items)."""
    dlat = side_m / 111_320.0
    dlon = dlat / math.cos(math.radians(lat_deg))
    corners = [(dlat, 0.0), (dlat, dlon), (0.0, dlon), (0.0, 0.0)] * laps
    items = [
        MissionItem(
            0,
            mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            mavlink.MAV_CMD_NAV_TAKEOFF,
            1,
            1,
            0.0,
            0.0,
            0.0,
            math.nan,
            round(lat_deg * 1e7),
            round(lon_deg * 1e7),
            alt_m,
            MISSION,
        )
    ]
    for a, b in corners:
        items.append(
            MissionItem(
                len(items),
                mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                mavlink.MAV_CMD_NAV_WAYPOINT,
                0,
                1,
                0.0,
                0.0,
                0.0,
                math.nan,
                round((lat_deg + a) * 1e7),
                round((lon_deg + b) * 1e7),
                alt_m,
                MISSION,
            )
        )
    frame, rtl = mavlink.MAV_FRAME_MISSION, mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH
    items.append(MissionItem(len(items), frame, rtl, 0, 1, 0.0, 0.0, 0.0, 0.0, 0, 0, 0.0, MISSION))
    return items


def bench_sim(
    vehicles: int = 8,
    sim_seconds: float = 300.0,
    telemetry_hz: float = 10.0,
    wind_speed_m_s: float = 4.0,
    signing_key: bytes | None = None,
    seed: int = 0,
) -> dict:
    """Run the benchmark; a dict of figures (`realtime_factor`, `vehicles`, ...)."""
    sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sink.bind(("127.0.0.1", 0))
    sink.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 23)
    sink.setblocking(False)
    sink_port = sink.getsockname()[1]
    config = SimConfig(
        vehicles=vehicles,
        lockstep=True,
        telemetry_hz=telemetry_hz,
        seed=seed,
        wind=WindConfig(speed_m_s=wind_speed_m_s, from_deg=270.0, turbulence=0.2),
        ports=PortPlan(
            offboard_bind_base=0,
            offboard_remote_base=None,
            gcs_bind_base=0,
            gcs_remote_port=sink_port,
        ),
        signing_key=signing_key,
    )
    received = 0
    received_bytes = 0
    with Simulator(config) as sim:
        for v in sim.vehicles:
            v.mission.install(
                MISSION, square_mission(v.home_lat_deg, v.home_lon_deg, 200.0, 30.0, laps=10)
            )
            v.arm()
            v.set_mode(Mode.MISSION)
        chunk_s = 0.25  # drain the ground socket often enough that it never overflows
        wall0 = time.perf_counter()
        cpu0 = time.process_time()
        done_s = 0.0
        while done_s < sim_seconds:
            sim.advance(chunk_s)
            done_s += chunk_s
            while True:
                try:
                    data = sink.recv(65536)
                except BlockingIOError:
                    break
                received += 1
                received_bytes += len(data)
        wall_s = time.perf_counter() - wall0
        cpu_s = time.process_time() - cpu0
        sent = sim.datagrams_sent
        reached = sum(len(v.reached) for v in sim.vehicles)
        airborne = sum(not v.body.on_ground for v in sim.vehicles)
    sink.close()
    return {
        "realtime_factor": sim_seconds / wall_s,
        # the same per CPU second of this process: less sensitive to a busy machine
        "cpu_realtime_factor": sim_seconds / max(cpu_s, 1e-9),
        "vehicles": vehicles,
        "telemetry_hz": telemetry_hz,
        "sim_seconds": sim_seconds,
        "wall_seconds": wall_s,
        "cpu_seconds": cpu_s,
        "datagrams_sent": sent,
        "datagrams_received": received,
        "bytes_received": received_bytes,
        "datagrams_per_wall_second": received / wall_s,
        "items_reached": reached,
        "airborne_at_end": airborne,
        "signed": signing_key is not None,
    }


def print_report(result: dict) -> None:
    """Print the figures for a person."""
    print(
        f"sim benchmark: {result['vehicles']} vehicles, {result['telemetry_hz']:g} Hz "
        f"position/attitude telemetry, {result['sim_seconds']:g} simulated s"
        f"{' (signed)' if result['signed'] else ''}"
    )
    print(
        f"  wall time          {result['wall_seconds']:.2f} s "
        f"(cpu {result['cpu_seconds']:.2f} s, one thread)"
    )
    print(
        f"  real-time factor   {result['realtime_factor']:.1f}x wall, "
        f"{result['cpu_realtime_factor']:.1f}x per cpu second (goal: >= 50x for 8 vehicles)"
    )
    print(
        f"  datagrams sent {result['datagrams_sent']}, received "
        f"{result['datagrams_received']} ({result['datagrams_per_wall_second']:.0f}/s wall)"
    )
    print(
        f"  mission items reached {result['items_reached']}, "
        f"airborne at end {result['airborne_at_end']}"
    )
