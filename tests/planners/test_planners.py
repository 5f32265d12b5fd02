"""The classical planners: coverage, NRL's partition, co-located starts, LB, frontier, strips."""

from __future__ import annotations

import numpy as np
import pytest

from uavcover.env.config import TaskConfig
from uavcover.env.core import CoverageEnv
from uavcover.env.instances import MapSpec
from uavcover.planners import get_planner, lower_bounds, planner_names, rollout
from uavcover.planners.frontier import FrontierPlanner
from uavcover.planners.grid import window
from uavcover.planners.lawnmower import plan_strips
from uavcover.planners.nrl import NRLPlanner

CLASSICAL = ["nrl", "frontier", "lawnmower"]


def test_registry_names_and_unknown_planner():
    assert {"nrl", "frontier", "lawnmower", "random", "optimal"} <= set(planner_names())
    from uavcover.errors import ConfigError

    with pytest.raises(ConfigError, match="unknown planner"):
        get_planner("nope")


@pytest.mark.parametrize("name", CLASSICAL)
def test_planner_covers_small_open_grid(name):
    cfg = TaskConfig(size=10, agents=2, sensors=(3, 3), obstacle_density=0.0, max_steps=200)
    env = CoverageEnv(cfg, 8)
    ep = rollout(env, get_planner(name), 0)
    assert ep.completed.all(), ep.coverage
    assert ep.collisions.sum() == 0


def test_random_covers_small_open_grid():
    cfg = TaskConfig(size=6, agents=1, sensors=(3,), obstacle_density=0.0, max_steps=600)
    env = CoverageEnv(cfg, 4)
    ep = rollout(env, get_planner("random", seed=1), 0)
    assert ep.completed.all()


def test_optimal_covers_small_open_grid():
    pytest.importorskip("ortools")
    cfg = TaskConfig(
        size=5, agents=2, sensors=(3, 3), obstacle_density=0.0, max_steps=30, far_field=4
    )
    env = CoverageEnv(cfg, 2)
    ep = rollout(env, get_planner("optimal"), 0)
    assert ep.completed.all() and ep.collisions.sum() == 0


def test_nrl_voronoi_regions_partition_the_free_cells():
    cfg = TaskConfig(size=(16, 20), agents=4, sensors=(5, 7, 7, 9))
    env = CoverageEnv(cfg, 12)
    env.reset(5)
    planner = NRLPlanner()
    planner.reset(env)
    regions = planner.regions  # (E, H, W)
    inst = env.instances
    free = inst.area & ~inst.obstacles
    # every free cell belongs to exactly one agent's region, every needed cell too
    assert (regions[free] >= 0).all() and (regions[free] < cfg.agents).all()
    assert ((regions >= 0) == inst.needed).all()
    one_hot = np.stack([regions == i for i in range(cfg.agents)])
    assert (one_hot.sum(axis=0)[free] == 1).all()
    for e in range(env.num_envs):  # each region is nonempty and holds its own seed's start
        for i in range(cfg.agents):
            r, c = inst.starts[e, i]
            assert regions[e, r, c] == i


CO_LOCATED = np.array([[0, 0], [0, 1], [1, 0]])


def test_nrl_co_located_starts_use_kmeans_and_cover():
    cfg = TaskConfig(size=16, agents=3, max_steps=150)
    env = CoverageEnv(cfg, 10, MapSpec(starts=CO_LOCATED))
    planner = NRLPlanner()
    ep = rollout(env, planner, 0)
    assert all(p.kmeans for p in planner.plans)
    sizes = np.stack([(planner.regions == i).sum(axis=(1, 2)) for i in range(3)])
    assert (sizes.max(axis=0) <= 2 * sizes.min(axis=0)).all()  # balanced, not wedges
    assert ep.completed.all() and ep.collisions.sum() == 0
    # the start-seeded partition is what the fallback replaces
    plain = NRLPlanner(seeding="starts")
    plain.reset(env)
    assert not any(p.kmeans for p in plain.plans)


@pytest.mark.parametrize("name", ["frontier", "lawnmower"])
def test_co_located_starts_work_for_every_planner(name):
    cfg = TaskConfig(size=16, agents=3, obstacle_density=0.1, max_steps=150)
    env = CoverageEnv(cfg, 10, MapSpec(starts=CO_LOCATED))
    ep = rollout(env, get_planner(name), 0)
    assert ep.collisions.sum() == 0
    assert ep.coverage.mean() > 0.99


FACTORS = [
    {},
    {"wind": 0.2},
    {"drop_agents": 1},
    {"comm_delay": 2},
    {"dropout_prob": 0.05},
    {"sensors": (5, 7, 9)},
]


@pytest.mark.parametrize("factors", FACTORS, ids=[str(f) for f in FACTORS])
@pytest.mark.parametrize("name", [*CLASSICAL, "random"])
def test_no_episode_finishes_below_its_lower_bound(name, factors):
    cfg = TaskConfig(size=12, agents=3, **factors)
    env = CoverageEnv(cfg, 12)
    ep = rollout(env, get_planner(name), 100)
    lb = lower_bounds(env.instances, env.sensor_k)
    done = ep.completed
    assert (ep.completion_time[done] >= lb[done]).all()
    assert (lb >= 1).all()


def test_lower_bound_is_tight_for_a_single_step_case():
    # one 3 x 3 sensor in a 3 x 4 open grid starting in a corner: one move east sees it all
    cfg = TaskConfig(size=(3, 4), agents=1, sensors=(3,), far_field=2, near_field=3)
    env = CoverageEnv(cfg, 1, MapSpec(obstacles=np.zeros((3, 4), bool), starts=np.array([[1, 1]])))
    env.reset(0)
    assert lower_bounds(env.instances, env.sensor_k)[0] == 1


def test_frontier_never_assigns_two_agents_one_frontier():
    cfg = TaskConfig(size=16, agents=4, sensors=(5, 5, 7, 9), max_steps=60)
    env = CoverageEnv(cfg, 16, MapSpec(starts=np.array([[0, 0], [0, 1], [1, 0], [1, 1]])))
    planner = FrontierPlanner()
    env.reset(0)
    planner.reset(env)
    steps = 0
    while not env.done.all():
        actions = planner(env)
        targets = planner.targets
        for e in np.nonzero(~env.done)[0]:
            live = np.nonzero(env.active[e])[0]
            # agents sent somewhere (not told to stay) all have different frontiers
            sent = [i for i in live if (targets[e, i] != env.pos[e, i]).any()]
            cells = {tuple(targets[e, i]) for i in sent}
            assert len(cells) == len(sent)
            if env.coverage()[e] < 0.9:  # while much is unseen, every agent has a target
                assert len(sent) == len(live)
        env.step(actions)
        steps += 1
    assert steps > 3


def _covered(cells: np.ndarray, k: int, shape) -> np.ndarray:
    seen = np.zeros(shape, dtype=bool)
    for r, c in cells:
        seen[window(shape, int(r), int(c), k)] = True
    return seen


def _disk(h, w):
    rr, cc = np.mgrid[:h, :w]
    return (rr - h / 2 + 0.5) ** 2 + (cc - w / 2 + 0.5) ** 2 <= (min(h, w) / 2) ** 2


def _l_shape(h, w):
    a = np.ones((h, w), dtype=bool)
    a[: h // 2, w // 2 :] = False
    return a


AREAS = [
    ("square", np.ones((16, 16), dtype=bool), (7, 7, 7)),
    ("wide", np.ones((12, 30), dtype=bool), (5, 7)),
    ("tall", np.ones((25, 9), dtype=bool), (3, 5, 5, 7)),
    ("disk", _disk(21, 21), (5, 5, 7)),
    ("l-shape", _l_shape(20, 24), (7, 9)),
]


@pytest.mark.parametrize("label,area,sensors", AREAS, ids=[a[0] for a in AREAS])
def test_lawnmower_strips_cover_the_area(label, area, sensors):
    n = len(sensors)
    cells = np.argwhere(area)
    starts = cells[np.linspace(0, len(cells) - 1, n).astype(int)]
    plans, strips = plan_strips(area, starts, np.array(sensors))
    # strips partition the area among the agents
    assert ((strips >= 0) == area).all()
    assert set(np.unique(strips[area])) == set(range(n))
    union = np.zeros(area.shape, dtype=bool)
    for i, p in enumerate(plans):
        assert len(p) and area[p[:, 0], p[:, 1]].all()  # waypoints stay in the area
        own = _covered(p, sensors[i], area.shape)
        assert own[strips == i].all(), f"agent {i} misses cells of its strip"
        union |= own
    assert union[area].all()


def test_lawnmower_flies_a_non_rectangular_area():
    area = _disk(16, 16)
    cfg = TaskConfig(size=16, agents=3, obstacle_density=0.0, max_steps=150)
    env = CoverageEnv(cfg, 2, MapSpec(area=area))
    ep = rollout(env, get_planner("lawnmower"), 0)
    assert ep.completed.all() and ep.collisions.sum() == 0


def test_nrl_agent_that_finished_makes_way_in_a_corridor():
    # seed 67 of the default task: agent 1 ends its plan on the cell agent 2's plan runs
    # through; it must step aside instead of blocking the episode to the timeout
    env = CoverageEnv(TaskConfig(), 1)
    ep = rollout(env, NRLPlanner(), 67)
    assert ep.completed.all() and ep.collisions.sum() == 0


def test_wind_risk_makes_moves_along_an_edge_dearer():
    from uavcover.planners.steer import add_wind_risk

    cfg = TaskConfig(size=5, agents=1, sensors=(3,), wind=0.2, far_field=4)
    env = CoverageEnv(cfg, 1, MapSpec(obstacles=np.zeros((5, 5), bool), starts=np.array([[0, 2]])))
    env.reset(0)
    cost = np.zeros((1, 1, 9))
    add_wind_risk(env, cost)
    # E along the north edge can be blown NE (off the map); S can only become SE or SW
    assert cost[0, 0, 3] > 0 and cost[0, 0, 7] > 0
    assert cost[0, 0, 5] == 0 and cost[0, 0, 0] == 0


def test_nrl_gives_no_agent_cells_it_can_never_see():
    # a 1 x 1 sensor never sees an obstacle cell: those go to teammates with larger sensors
    cfg = TaskConfig(size=12, agents=3, sensors=(1, 5, 7), obstacle_density=0.15, max_steps=300)
    env = CoverageEnv(cfg, 6)
    planner = NRLPlanner()
    ep = rollout(env, planner, 0)
    assert not (planner.regions[env.instances.obstacles] == 0).any()
    assert ep.completed.all()


def test_frontier_works_with_one_cell_sensors():
    cfg = TaskConfig(size=8, agents=2, sensors=(1, 1), obstacle_density=0.0, max_steps=200)
    env = CoverageEnv(cfg, 4)
    ep = rollout(env, get_planner("frontier"), 0)
    assert ep.completed.all() and ep.collisions.sum() == 0


def test_agents_meeting_head_on_in_a_corridor_let_each_other_pass():
    from uavcover.planners.steer import Steerer

    # a corridor along row 1 with one side pocket at (0, 3); the agents want to swap ends
    obstacles = np.ones((3, 7), dtype=bool)
    obstacles[1, :] = False
    obstacles[0, 3] = False
    cfg = TaskConfig(size=(3, 7), agents=2, sensors=(3, 3), far_field=4, near_field=3)
    spec = MapSpec(obstacles=obstacles, starts=np.array([[1, 2], [1, 4]]))
    env = CoverageEnv(cfg, 1, spec)
    env.reset(0)
    goals = np.array([[[1, 6], [1, 0]]])
    free = env.instances.area & ~env.instances.obstacles
    steer = Steerer(env)
    for _ in range(12):
        if env.done.all():  # every cell seen: the env froze, which is fine once they passed
            break
        env.step(steer.step(env, goals, free, (goals == env.pos).all(axis=-1)))
    assert env.pos[0, 0, 1] > env.pos[0, 1, 1]  # they have passed each other
    assert env.collisions.sum() == 0
