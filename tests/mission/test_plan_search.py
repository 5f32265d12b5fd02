"""A learned planner plans with a search: the best of its greedy plan and sampled ones."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from uavcover.env import CoverageEnv, MapSpec
from uavcover.env.rollout import Episodes
from uavcover.mission import load_mission
from uavcover.mission.plan import (
    best_row,
    default_planner_factory,
    plan_mission,
    search_rollout,
    task_config,
)
from uavcover.mission.site import build_site

ROOT = Path(__file__).resolve().parents[2]


def _setup():
    mission = load_mission(ROOT / "missions/example.yaml")
    site = build_site(mission)
    spec = MapSpec(area=site.area, obstacles=site.obstacles, starts=site.starts)
    return mission, task_config(mission, site), spec


def test_search_keeps_the_fastest_rollout_and_row_zero_is_the_greedy_plan() -> None:
    mission, config, spec = _setup()
    greedy = default_planner_factory(mission)("emac")
    env = CoverageEnv(config, 1, spec)
    from uavcover.planners import rollout

    alone = rollout(env, greedy, 0)
    episodes, snaps = search_rollout(config, spec, greedy.searching(), 6, 5)
    assert episodes.completed[0]
    assert episodes.completion_time[0] <= alone.completion_time[0]
    # the kept row's arrays end at its own last step, and its snapshots with them
    end = int(episodes.end_step[0])
    assert episodes.trail.shape[:2] == (1, end + 1) and snaps[-1][0] == end
    assert (snaps[-1][1] | ~env.needed_map()[0]).all()  # the last snapshot: all covered
    # one rollout of the search is the greedy plan: same first row as planning alone
    one, _ = search_rollout(config, spec, greedy.searching(), 1, 5)
    np.testing.assert_array_equal(one.trail[0], alone.trail[0])


def test_plan_reports_the_rollouts_and_is_reproducible(tmp_path: Path) -> None:
    text = (ROOT / "missions/example.yaml").read_text()
    path = tmp_path / "m.yaml"
    path.write_text(text.replace("planners: [emac, nrl, frontier, lawnmower]", "planners: [emac]")
                    + "plan_rollouts: 4\n")  # fmt: skip
    mission = load_mission(path)
    assert mission.plan_rollouts == 4
    rows = []
    for out in ("a", "b"):
        plan_mission(mission, tmp_path / out)
        rows.append(json.loads((tmp_path / out / "summary.json").read_text())["planners"][0])
    assert rows[0]["rollouts"] == 4 and rows[0]["plan_objective"] == "last_landing"
    assert rows[0] == rows[1]  # the same plan twice: the search is seeded


def test_best_row_prefers_full_coverage_then_the_shortest_longest_path() -> None:
    def batch(completed, time, lengths) -> Episodes:
        e = len(completed)
        z = np.zeros(e)
        return Episodes(
            completion_time=np.array(time),
            completed=np.array(completed),
            coverage=z,
            coverage_curve=np.zeros((e, 1)),
            path_length=np.array(lengths, dtype=float),
            redundant=z,
            collisions=z,
            dropouts=z,
            trail=np.zeros((e, 1, 2, 2), dtype=int),
            trail_active=np.ones((e, 1, 2), dtype=bool),
            end_step=np.array(time),
        )

    # row 1 is fastest but does not cover; rows 2 and 3 tie on time, 3 has the shorter
    # longest path; row 4 ties 3 exactly and loses on its index
    eps = batch([True, False, True, True, True], [40, 30, 35, 35, 35],
                [[10, 10], [5, 5], [20, 4], [12, 12], [12, 12]])  # fmt: skip
    assert best_row(eps) == 3
    assert best_row(batch([False, False], [60, 60], [[9, 9], [8, 9]])) == 1
    partial = batch([False, False], [60, 60], [[9, 9], [8, 9]])
    partial.coverage[:] = [0.99, 0.98]  # neither covers: the one that covers more
    assert best_row(partial) == 0


def test_best_row_with_landing_times_ranks_full_coverages_by_their_last_landing() -> None:
    e = 4
    z = np.zeros(e)
    eps = Episodes(
        completion_time=np.array([40, 30, 35, 50]),
        completed=np.array([True, False, True, True]),
        coverage=z,
        coverage_curve=np.zeros((e, 1)),
        path_length=np.ones((e, 2)),
        redundant=z,
        collisions=z,
        dropouts=z,
        trail=np.zeros((e, 1, 2, 2), dtype=int),
        trail_active=np.ones((e, 1, 2), dtype=bool),
        end_step=np.array([40, 30, 35, 50]),
    )
    # row 1 lands first but does not cover; row 3 covers last and lands first
    assert best_row(eps, np.array([300.0, 100.0, 310.0, 290.0])) == 3
    # equal landings: the one that covers first
    assert best_row(eps, np.array([300.0, 100.0, 300.0, 300.0])) == 2
    assert best_row(eps) == 2  # without landing times: the first full coverage


def test_a_last_landing_search_keeps_the_plan_whose_last_vehicle_lands_first(
    monkeypatch,
) -> None:
    from uavcover.mission import plan

    mission = load_mission(ROOT / "missions/worlds/example-wall.yaml")
    site = build_site(mission)
    config = task_config(mission, site)
    emac = default_planner_factory(mission)("emac")
    seen: list[np.ndarray] = []

    def landing_times(mission, site, episodes):
        seen.append(plan_landing_times(mission, site, episodes))
        return seen[-1]

    plan_landing_times = plan.landing_times
    monkeypatch.setattr(plan, "landing_times", landing_times)
    kept, _ = plan.plan_search(mission, site, config, emac.searching, 12, 10)
    assert len(seen) == 1 and seen[0].shape == (12,)
    assert kept.completed[0]
    assert plan_landing_times(mission, site, kept)[0] == pytest.approx(seen[0].min())
    # full_coverage: the policy alone, the first full coverage, no landing times asked for
    first = replace(mission, plan_objective="full_coverage")
    covered, _ = plan.plan_search(first, site, config, emac.searching, 12, 10)
    assert len(seen) == 1
    spec = MapSpec(area=site.area, obstacles=site.obstacles, starts=site.starts)
    alone, _ = search_rollout(config, spec, emac.searching(), 12, 10)
    np.testing.assert_array_equal(covered.trail, alone.trail)
