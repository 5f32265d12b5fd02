"""The server: real-time pacing at a speedup, lockstep-only advance, clean start/stop."""

from __future__ import annotations

import time

import pytest

from sim import PortPlan, SimConfig, Simulator


def test_real_time_mode_runs_at_the_speedup() -> None:
    with Simulator(SimConfig(vehicles=2, speedup=20.0, ports=PortPlan.ephemeral())) as sim:
        t0_wall, t0_sim = time.monotonic(), sim.sim_time_s
        time.sleep(1.0)
        ratio = (sim.sim_time_s - t0_sim) / (time.monotonic() - t0_wall)
        with pytest.raises(RuntimeError, match="lockstep"):
            sim.advance(1.0)
    assert 10.0 < ratio < 21.0  # loose below: the machine may be busy


def test_lockstep_time_is_exact_and_stop_frees_the_ports() -> None:
    sim = Simulator(SimConfig(lockstep=True, ports=PortPlan.ephemeral())).start()
    port = sim.endpoints[0].ports[0]
    sim.advance(10.0)
    assert sim.sim_time_ns == 10_000_000_000 and sim.vehicles[0].sim_time_s == 10.0
    sim.stop()
    again = Simulator(
        SimConfig(
            lockstep=True,
            ports=PortPlan(
                offboard_bind_base=port,
                offboard_remote_base=None,
                gcs_bind_base=None,
                gcs_remote_port=None,
            ),
        )
    ).start()
    assert again.endpoints[0].ports == (port,)
    again.stop()


def test_px4_port_plan_of_vehicle_i() -> None:
    plan = PortPlan()
    assert (plan.offboard_bind_base, plan.offboard_remote_base) == (14580, 14540)
    assert (plan.gcs_bind_base, plan.gcs_remote_port) == (18570, 14550)
