"""The optimal planner against brute force on tiny grids, and flown in the env."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

pytest.importorskip("ortools")

from uavcover.env.actions import DELTAS
from uavcover.env.config import TaskConfig
from uavcover.env.core import CoverageEnv
from uavcover.env.instances import MapSpec
from uavcover.planners import lower_bounds, rollout
from uavcover.planners.optimal import OptimalPlanner, solve_instance


def brute_force(free: np.ndarray, needed: np.ndarray, starts, sensors, t_max: int = 30) -> int:
    """Fewest steps to see every needed cell, by BFS over joint states (env collision rules)."""
    h, w = free.shape
    idx = {(r, c): r * w + c for r in range(h) for c in range(w)}
    goal = sum(1 << idx[tuple(c)] for c in np.argwhere(needed))

    def seen(i, cell):
        k = sensors[i] // 2
        r, c = cell
        return sum(
            1 << idx[(rr, cc)]
            for rr in range(max(r - k, 0), min(r + k + 1, h))
            for cc in range(max(c - k, 0), min(c + k + 1, w))
        )

    def moves(cell):
        r, c = cell
        out = [(cell, (0, 0))]
        for dr, dc in DELTAS[1:]:
            rr, cc = r + int(dr), c + int(dc)
            if not (0 <= rr < h and 0 <= cc < w) or not free[rr, cc]:
                continue
            if dr and dc and not (free[r + dr, c] and free[r, c + dc]):
                continue
            out.append(((rr, cc), (int(dr), int(dc))))
        return out

    start = tuple(tuple(int(v) for v in s) for s in starts)
    cov = 0
    for i, s in enumerate(start):
        cov |= seen(i, s)
    level = {(start, cov)}
    for t in range(t_max + 1):
        if any(c & goal == goal for _, c in level):
            return t
        nxt = set()
        for pos, cov in level:
            for combo in itertools.product(*(moves(p) for p in pos)):
                targets = [m[0] for m in combo]
                if len(set(targets)) < len(targets):
                    continue
                ok = True
                for i, (tgt, d) in enumerate(combo):
                    if d == (0, 0):
                        continue
                    if any(tgt == pos[j] for j in range(len(pos)) if j != i):
                        ok = False
                        break
                if not ok:
                    continue
                mids = [
                    (2 * pos[i][0] + d[0], 2 * pos[i][1] + d[1])
                    for i, (_, d) in enumerate(combo)
                    if d[0] and d[1]
                ]
                if len(set(mids)) < len(mids):
                    continue
                c2 = cov
                for i, tgt in enumerate(targets):
                    c2 |= seen(i, tgt)
                nxt.add((tuple(targets), c2))
        level = nxt
    raise AssertionError("brute force found no plan")


CASES = [
    # (size, sensors, starts, obstacle cells)
    ((3, 4), (1, 1), [(0, 0), (0, 1)], []),
    ((3, 4), (1, 1), [(0, 0), (2, 3)], [(1, 1)]),
    ((4, 4), (1,), [(0, 0)], [(1, 1), (2, 2)]),
    ((5, 5), (3, 3), [(0, 0), (0, 1)], [(2, 2)]),
    ((4, 5), (3, 1), [(1, 1), (1, 2)], [(0, 3)]),
]


def _env(size, sensors, starts, obstacles, e=1):
    obs = np.zeros(size, dtype=bool)
    for r, c in obstacles:
        obs[r, c] = True
    cfg = TaskConfig(
        size=size, agents=len(sensors), sensors=sensors, far_field=2, near_field=3, max_steps=30
    )
    return CoverageEnv(cfg, e, MapSpec(obstacles=obs, starts=np.array(starts)))


@pytest.mark.parametrize("case", CASES, ids=[f"case{i}" for i in range(len(CASES))])
def test_optimal_matches_brute_force(case):
    size, sensors, starts, obstacles = case
    env = _env(size, sensors, starts, obstacles)
    env.reset(0)
    inst = env.instances
    free = inst.area[0] & ~inst.obstacles[0]
    expected = brute_force(free, inst.needed[0], starts, sensors)
    plan = solve_instance(free, inst.needed[0], np.array(starts), np.array(sensors), 0, 30, 20.0)
    assert plan is not None and plan.proven
    assert plan.horizon == expected
    # flown in the env, the plan finishes at T* without a collision, never below LB
    planner = OptimalPlanner(time_limit_s=20.0)
    ep = rollout(env, planner, 0)
    assert ep.completed.all() and ep.collisions.sum() == 0
    assert int(ep.completion_time[0]) == expected
    assert expected >= int(lower_bounds(env.instances, env.sensor_k)[0])


def test_optimal_refuses_large_grids():
    from uavcover.errors import ConfigError

    env = CoverageEnv(TaskConfig(size=16), 1)
    env.reset(0)
    with pytest.raises(ConfigError, match="small grids"):
        OptimalPlanner().reset(env)


@settings(max_examples=8, deadline=None)
@given(
    h=st.integers(2, 4),
    w=st.integers(3, 4),
    n=st.integers(1, 2),
    k=st.sampled_from([1, 3]),
    seed=st.integers(0, 10_000),
)
def test_lower_bound_and_optimum_agree_with_brute_force_on_random_tiny_maps(h, w, n, k, seed):
    rng = np.random.default_rng(seed)
    cfg = TaskConfig(
        size=(h, w),
        agents=n,
        sensors=(k,) * n,
        obstacle_density=0.15,
        far_field=2,
        near_field=3,
        max_steps=30,
    )
    env = CoverageEnv(cfg, 1)
    env.reset(int(rng.integers(1 << 30)))
    inst = env.instances
    free = inst.area[0] & ~inst.obstacles[0]
    starts = inst.starts[0]
    exact = brute_force(free, inst.needed[0], starts, cfg.sensors)
    lb = int(lower_bounds(inst, env.sensor_k)[0])
    assert lb <= exact
    plan = solve_instance(free, inst.needed[0], starts, env.sensor_k, lb, 30, 20.0)
    assert plan is not None and plan.horizon == exact
