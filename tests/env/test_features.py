"""The per-action planner features (`uavcover.env.features`)."""

from __future__ import annotations

import numpy as np
import pytest

from uavcover.env.config import TaskConfig
from uavcover.env.core import CoverageEnv
from uavcover.env.features import FEATURES, NUM_FEATURES, action_features
from uavcover.planners.frontier import frontier_plus

ASSIGNED = FEATURES.index("assigned")


def test_shape_and_zeros_where_nothing_can_be_done() -> None:
    env = CoverageEnv(TaskConfig(size=(10, 14), agents=4, sensors=(3, 5, 5, 7)), 6)
    env.reset(11)
    env.active[0, 1] = False  # a dropped agent has no features
    f = action_features(env)
    assert f.shape == (6, 4, 9, NUM_FEATURES) and f.dtype == np.float32
    assert not f[0, 1].any()
    mask = env.action_mask()
    assert not f[~mask].any()
    assert np.isfinite(f).all()
    # the size does not depend on the grid or the team
    other = CoverageEnv(TaskConfig(size=8, agents=1), 2)
    other.reset(0)
    assert action_features(other).shape[-1] == NUM_FEATURES


@pytest.mark.parametrize(("delay", "wind"), [(0, 0.0), (2, 0.0), (0, 0.2)])
def test_assigned_moves_are_what_frontier_decides(delay: int, wind: float) -> None:
    """The `assigned` feature reproduces frontier's coordinated assignment: frontier's own
    move is one of the assigned moves in (nearly) every state of its episodes; under wind
    by the same wind-priced way to the target, under delay with the teammates where the
    agent believes they are now (`env.belief`); the assignment is frontier-plus's, whose
    gains count isolated cells more (`env.isolation`)."""
    env = CoverageEnv(TaskConfig(collision="deactivate", comm_delay=delay, wind=wind), 32)
    env.reset(4321)
    planner = frontier_plus()
    planner.reset(env)
    agree = total = 0
    for _ in range(10):
        f = action_features(env)
        actions = planner(env)
        live = env.active & ~env.done[:, None]
        e_idx, i_idx = np.nonzero(live)
        agree += int((f[e_idx, i_idx, actions[e_idx, i_idx], ASSIGNED] > 0.5).sum())
        total += len(e_idx)
        env.step(actions)
    assert total > 500
    assert agree / total >= 0.98, (agree, total)


def test_features_see_only_the_agents_knowledge() -> None:
    """An obstacle nobody has sensed does not change any feature: the hidden map stays
    hidden (unknown cells are assumed free)."""
    task = TaskConfig(size=16, agents=2, obstacle_density=0.0)
    a = CoverageEnv(task, 1)
    a.reset(5)
    base = action_features(a)
    known = a.knowledge_map()[0, 0]
    near = np.zeros_like(known)
    for r, c in a.pos[0]:
        near[max(r - 1, 0) : r + 2, max(c - 1, 0) : c + 2] = True
    r, c = np.argwhere(~known & ~near)[0]
    b = CoverageEnv(task, 1)
    b.reset(5)
    grid = b.code.reshape(1, b.hp, b.wp)
    grid[0, r + b.pad, c + b.pad] |= 4  # blocked, still unseen
    assert np.array_equal(action_features(b), base)


def test_wind_priced_search_near_the_agent_is_exact_there() -> None:
    """`kernels.risk_near` (Dijkstra that stops once the agent's 3 x 3 block is settled)
    gives the full search's (`risk_plane`) costs on that block."""
    from uavcover.env.actions import DELTAS, WIND_NEIGHBOURS
    from uavcover.env.kernels import risk_near, risk_plane

    rng = np.random.default_rng(3)
    h, w = 20, 17
    full = np.empty((h, w))
    near = np.empty((h, w))
    settled = np.empty((h, w), dtype=bool)
    queue = np.empty(h * w + 1, dtype=np.int64)
    inq = np.empty(h * w, dtype=bool)
    checked = 0
    for _ in range(40):
        free = rng.random((h, w)) > 0.2
        sr, sc, ar, ac = (int(v) for v in rng.integers(0, [h, w, h, w]))
        free[sr, sc] = True
        src = np.zeros((h, w), dtype=bool)
        src[sr, sc] = True
        risk_plane(free, src, full, queue, inq, DELTAS, WIND_NEIGHBOURS, 0.1, 40.0)
        risk_near(free, sr, sc, ar, ac, near, settled, DELTAS, WIND_NEIGHBOURS, 0.1, 40.0)
        block = (slice(max(ar - 1, 0), ar + 2), slice(max(ac - 1, 0), ac + 2))
        np.testing.assert_allclose(near[block][free[block]], full[block][free[block]])
        checked += int(np.isfinite(full[block]).sum())
    assert checked > 100
