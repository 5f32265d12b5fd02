"""The shipped policies load by name and act on their tasks (and on others: the EMAC
observation does not depend on the grid or the team)."""

from __future__ import annotations

import pytest

from uavcover.env import CoverageEnv, TaskConfig
from uavcover.learn.policy import LearnedPlanner, builtin_names, resolve_policy
from uavcover.planners import get_planner, rollout


def test_the_shipped_policies_are_listed() -> None:
    assert {"emac-16", "emac-het20", "iac-16", "iql-16"} <= set(builtin_names())
    assert resolve_policy("builtin") == resolve_policy("builtin:emac-16")


@pytest.mark.parametrize(
    ("name", "task"),
    [
        ("emac-16", TaskConfig()),
        ("emac-het20", TaskConfig(size=20, sensors=(7, 9, 9), max_steps=156)),
        ("iac-16", TaskConfig()),
        ("iql-16", TaskConfig()),
        ("emac-16", TaskConfig(size=(12, 30), agents=6, sensors=(5, 5, 7, 7, 9, 11))),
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
