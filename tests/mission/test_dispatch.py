"""Dispatch rows of a plan search: one vehicle is pulled to the far end of the area first."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from uavcover.env import CoverageEnv, MapSpec
from uavcover.mission import load_mission
from uavcover.mission.dispatch import PULL, Dispatch, dispatch_classes
from uavcover.mission.plan import search_rows, search_size, task_config
from uavcover.mission.site import build_site

ROOT = Path(__file__).resolve().parents[2]


def test_one_vehicle_per_class_of_interchangeable_vehicles() -> None:
    home, other = (47.0, 8.0), (47.1, 8.0)
    kinds = [(home, 5), (home, 5), (other, 5), (home, 7), (home, 5)]
    assert dispatch_classes(kinds) == [0, 2, 3]


def test_search_rows_share_the_rollouts_out_in_blocks() -> None:
    rows = search_rows(8, [0, 2])
    assert rows.tolist() == [-1, -1, -1, 0, 0, 0, 2, 2]
    assert search_rows(2, [0, 3]).tolist() == [-1, 0]  # row 0, the greedy plan, is plain
    rows = search_rows(128, [1, 4, 5])
    assert rows[0] == -1 and sorted(set(rows.tolist())) == [-1, 1, 4, 5]
    assert np.bincount(rows + 1).max() - np.bincount(rows + 1)[[0, 2, 5, 6]].min() <= 1


def test_auto_search_size_shrinks_with_the_area_and_team() -> None:
    assert search_size(570, 3) == 128  # a small area: the widest search
    assert search_size(988, 3) == 256_000 // (988 * 3)
    assert search_size(14_289, 6) == 8  # the large mission: the narrowest
    assert search_size(0, 3) == 128


def test_the_dispatched_vehicle_is_pulled_beyond_the_wall_then_released() -> None:
    """On the walled example the far cell lies beyond the wall: following the pull alone
    takes the vehicle round by the gap to within its sensor's reach of that cell, within
    as many steps as the way there takes, and then the bias is gone."""
    mission = load_mission(ROOT / "missions/worlds/example-wall.yaml")
    site = build_site(mission)
    config = task_config(mission, site)
    spec = MapSpec(area=site.area, obstacles=site.obstacles, starts=site.starts)
    free = site.free
    reach = np.asarray(site.sensors) // 2
    pull = Dispatch(free, site.starts, np.array([-1, 0]), reach)
    env = CoverageEnv(config, num_envs=2, map_spec=spec)
    env.reset(0)
    start = tuple(site.starts[0])
    assert pull.to_far[0][start] == pull.steps[0] > 0  # the way there, in moves
    straight = np.hypot(*np.subtract(np.unravel_index(pull.to_far[0].argmin(), free.shape), start))
    assert pull.steps[0] > straight + 2  # the far cell is reached the long way round
    for _ in range(int(pull.steps[0]) + 1):
        bias = pull(env)
        assert not bias[0].any() and not bias[1, 1:].any()  # only row 1's vehicle 0
        if not bias[1, 0].any():
            break
        assert set(np.unique(bias[1, 0]).tolist()) <= {-PULL, 0.0, PULL}
        mask = env.action_mask()
        actions = np.zeros((2, env.n), dtype=np.int64)  # everyone else stays
        actions[1, 0] = np.where(mask[1, 0], bias[1, 0], -np.inf).argmax()
        before = pull.to_far[0][tuple(env.pos[1, 0])]
        env.step(actions)
        assert pull.to_far[0][tuple(env.pos[1, 0])] == before - 1  # one move nearer
    else:
        raise AssertionError("the pull never released the vehicle")
    assert pull.to_far[0][tuple(env.pos[1, 0])] <= reach[0]
    assert env.t <= pull.steps[0]
    env.reset(0)  # a new episode pulls again
    assert pull(env)[1, 0].any()
