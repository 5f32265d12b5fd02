"""The simulator driven by an independent MAVLink client: MAVSDK's C++ core (the wheel).

Real-time mode at 20x: MAVSDK's own timers (0.5 s command/mission timeouts, 3 s heartbeat
timeout) run on the wall clock, as they would against PX4 SITL.
"""

from __future__ import annotations

import math
import socket
import time
from collections.abc import Callable

import pytest

from sim import PortPlan, SimConfig, Simulator

mavsdk = pytest.importorskip("mavsdk")
from mavsdk import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.plugins.action import Action  # noqa: E402
from mavsdk.plugins.mission_raw import MissionItem, MissionRaw  # noqa: E402
from mavsdk.plugins.param import Param  # noqa: E402
from mavsdk.plugins.telemetry import FlightMode, Telemetry  # noqa: E402


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _until(pred: Callable[[], bool], timeout_s: float) -> bool:
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        if pred():
            return True
        time.sleep(0.05)
    return pred()


@pytest.mark.timeout(90)
def test_mavsdk_connects_uploads_flies_and_returns() -> None:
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
    with Simulator(config) as sim:
        v = sim.vehicles[0]
        sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        try:
            sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
            system = sdk.first_autopilot(10.0)
            assert system is not None, "MAVSDK did not discover the vehicle"
            tel, act, mr = Telemetry(system), Action(system), MissionRaw(system)
            assert _until(
                lambda: tel.health().is_home_position_ok and tel.health().is_global_position_ok,
                10.0,
            )
            assert tel.health().is_armable
            param = Param(system)
            assert param.get_param_float("MIS_TAKEOFF_ALT") == pytest.approx(2.5)
            param.set_param_int("NAV_DLL_ACT", 2)  # byte-wise int on the wire
            assert param.get_param_int("NAV_DLL_ACT") == 2 and v.params["NAV_DLL_ACT"] == 2
            param.set_param_float("RTL_RETURN_ALT", 15.0)  # a shorter test
            assert not tel.armed() and not tel.in_air()

            lat, lon = v.home_lat_deg, v.home_lon_deg
            d = 30.0 / 111_320.0
            corners = [(lat + d, lon), (lat + d, lon + d), (lat, lon + d), (lat, lon)]
            items = [
                MissionItem(
                    seq=i,
                    frame=6,
                    command=16,
                    current=int(i == 0),
                    autocontinue=1,
                    param1=0.0,
                    param2=2.0,
                    param3=0.0,
                    param4=math.nan,
                    x=round(a * 1e7),
                    y=round(b * 1e7),
                    z=12.0,
                    mission_type=0,
                )
                for i, (a, b) in enumerate(corners)
            ]
            mr.upload_mission(items)
            back = mr.download_mission()
            assert [(it.seq, it.command, it.x, it.y) for it in back] == [
                (it.seq, it.command, it.x, it.y) for it in items
            ]

            act.arm()
            assert _until(tel.armed, 3.0)
            mr.start_mission()
            assert _until(lambda: tel.in_air(), 10.0)
            assert _until(mr.is_mission_finished, 40.0), f"reached {v.reached}"
            assert v.reached == [0, 1, 2, 3]
            pos = tel.position()
            assert abs(pos.relative_altitude_m - 12.0) < 1.5

            act.return_to_launch()
            assert _until(lambda: not tel.armed(), 60.0)
            assert _until(lambda: not tel.in_air(), 5.0)
            assert math.hypot(v.body.east_m, v.body.north_m) < 0.5
        finally:
            sdk.destroy()


@pytest.mark.timeout(90)
def test_mavsdk_takeoff_goto_and_land() -> None:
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
    with Simulator(config) as sim:
        v = sim.vehicles[0]
        sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        try:
            sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
            system = sdk.first_autopilot(10.0)
            assert system is not None
            tel, act = Telemetry(system), Action(system)
            assert _until(lambda: tel.health().is_home_position_ok, 10.0)
            act.set_takeoff_altitude(8.0)  # MIS_TAKEOFF_ALT
            act.arm()
            act.takeoff()  # PX4 style: NAV_TAKEOFF without an altitude
            assert _until(lambda: tel.position().relative_altitude_m > 7.0, 20.0)
            assert _until(lambda: tel.flight_mode() == FlightMode.HOLD, 5.0), tel.flight_mode()
            lat, lon = (float(x) for x in v.frame.to_geo(40.0, 30.0))
            act.goto_location(lat, lon, v.home_alt_amsl_m + 12.0, math.nan)  # DO_REPOSITION
            assert _until(
                lambda: math.hypot(v.body.east_m - 40.0, v.body.north_m - 30.0) < 1.0, 30.0
            )
            assert abs(tel.position().relative_altitude_m - 12.0) < 1.0
            act.land()
            assert _until(lambda: not tel.armed(), 40.0)
            assert v.body.on_ground and _until(lambda: not tel.in_air(), 5.0)
            assert math.hypot(v.body.east_m - 40.0, v.body.north_m - 30.0) < 1.0
        finally:
            sdk.destroy()
