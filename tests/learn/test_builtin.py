"""The shipped policies load by name and act on their tasks (and on others: the EMAC
observation does not depend on the grid or the team)."""

from __future__ import annotations

import pytest

from uavcover.env import CoverageEnv, TaskConfig
from uavcover.learn.policy import LearnedPlanner, builtin_names, resolve_policy
from uavcover.planners import get_planner, rollout


def test_the_shipped_policies_are_listed() -> None:
    assert {"emac", "emac-16", "iac-16", "iql-16"} <= set(builtin_names())
    assert resolve_policy("builtin") == resolve_policy("builtin:emac")
    assert resolve_policy("builtin:emac").suffix == ".npz"  # plans without torch


def test_the_generalist_completes_a_64x64_instance_with_8_agents() -> None:
    import uavcover.learn  # noqa: F401  (registers the learned planners)
    from uavcover.planners.families import timeout_for

    task = TaskConfig(size=64, agents=8, max_steps=timeout_for(64, 64, (7,) * 8))
    ep = rollout(CoverageEnv(task, 2), get_planner("emac"), seeds=5000)
    assert ep.coverage.min() == 1.0 and ep.collisions.sum() == 0


def test_the_generalist_covers_a_u_shaped_area() -> None:
    import uavcover.learn  # noqa: F401  (registers the learned planners)
    from uavcover.env.instances import MapSpec
    from uavcover.planners.families import timeout_for, u_area

    task = TaskConfig(size=24, max_steps=timeout_for(24, 24, (7, 7, 7)))
    env = CoverageEnv(task, 4, MapSpec(area=u_area(24, 24)))
    ep = rollout(env, get_planner("emac"), seeds=5000)
    assert ep.coverage.min() == 1.0 and ep.collisions.sum() == 0


@pytest.mark.parametrize(
    ("name", "task"),
    [
        ("emac-16", TaskConfig()),
        ("emac", TaskConfig(size=20, sensors=(7, 9, 9), max_steps=156)),
        ("iac-16", TaskConfig()),
        ("iql-16", TaskConfig()),
        ("emac-16", TaskConfig(size=(12, 30), agents=6, sensors=(5, 5, 7, 7, 9, 11))),
        ("emac", TaskConfig(size=24, sensors=(5, 5, 7), max_steps=225)),
        ("emac", TaskConfig(size=(20, 30), agents=5, sensors=(3, 5, 5, 7, 9))),
    ],
)
def test_builtin_policies_load_and_act(name: str, task: TaskConfig) -> None:
    import uavcover.learn  # noqa: F401  (registers the learned planners)

    planner = get_planner(name.split("-")[0], policy=f"builtin:{name}")
    assert isinstance(planner, LearnedPlanner) and planner.learned
    env = CoverageEnv(task, 8)
    ep = rollout(env, planner, seeds=0)
    assert ep.coverage.mean() > 0.8
    assert ep.collisions.sum() == 0  # moves-first + shield: no two agents collide


def test_the_shipped_emac_beats_random_walks_on_the_default_task() -> None:
    task = TaskConfig()
    emac = rollout(CoverageEnv(task, 50), LearnedPlanner("builtin:emac-16"), seeds=0)
    walk = rollout(CoverageEnv(task, 50), get_planner("random", seed=0), seeds=0)
    assert emac.completion_time.mean() < 0.5 * walk.completion_time.mean()
    assert emac.coverage.min() == 1.0


def test_the_shipped_emac_beats_nrl_and_iac_beats_iql_on_paired_seeds() -> None:
    """Table 1's ordering on 30 paired trials of the default task (the 100-trial figures
    are in docs/learning.md); deterministic: greedy policies, fixed seeds."""
    import uavcover.learn  # noqa: F401  (registers the learned planners)

    task = TaskConfig()

    def mean_time(name: str, **options) -> float:
        ep = rollout(CoverageEnv(task, 30), get_planner(name, **options), seeds=0)
        return float(ep.completion_time.mean())

    emac = mean_time("emac", policy="builtin:emac-16")
    iac = mean_time("iac", policy="builtin:iac-16")
    iql = mean_time("iql", policy="builtin:iql-16")
    assert emac < mean_time("nrl") and emac < iac < iql
