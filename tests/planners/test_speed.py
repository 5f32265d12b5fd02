"""Planning speed the issue asks for (slow: timing on a shared machine is noisy)."""

from __future__ import annotations

import time

import pytest

from uavcover.env.config import TaskConfig
from uavcover.env.core import CoverageEnv
from uavcover.planners.frontier import FrontierPlanner
from uavcover.planners.nrl import plan_team


@pytest.mark.slow
@pytest.mark.parametrize("seeding", ["starts", "kmeans"])
def test_nrl_plans_64x64_with_8_agents_under_a_second(seeding):
    env = CoverageEnv(TaskConfig(size=64, agents=8, max_steps=400), 3)
    env.reset(0)
    inst = env.instances
    for e in range(3):
        t0 = time.perf_counter()
        plan = plan_team(
            inst.area[e], inst.obstacles[e], inst.needed[e], inst.starts[e], env.sensor_k, seeding
        )
        assert time.perf_counter() - t0 < 1.0
        assert (plan.regions >= 0).sum() == inst.needed[e].sum()


@pytest.mark.slow
def test_frontier_step_for_a_batch_of_100_is_fast():
    env = CoverageEnv(TaskConfig(), 100)
    env.reset(0)
    planner = FrontierPlanner()
    planner.reset(env)
    t0 = time.perf_counter()
    for _ in range(10):
        env.step(planner(env))
    assert (time.perf_counter() - t0) / 10 < 0.25
