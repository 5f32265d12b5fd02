"""Dead reckoning of teammates under communication delay (`env.belief`)."""

from __future__ import annotations

import numpy as np

from uavcover.env import CoverageEnv, TaskConfig
from uavcover.env.belief import believed_positions
from uavcover.env.instances import MapSpec

EAST, STAY = 3, 0


def _env(delay: int) -> CoverageEnv:
    cfg = TaskConfig(size=12, agents=2, sensors=(3, 3), obstacle_density=0.0, comm_delay=delay)
    env = CoverageEnv(cfg, 1, MapSpec(starts=np.array([[2, 1], [8, 1]])))
    env.reset(0)
    for _ in range(4):  # agent 1 flies east one cell a step, agent 0 waits
        env.step(np.array([[STAY, EAST]]))
    return env


def test_teammate_is_dead_reckoned_along_its_last_heard_move() -> None:
    env = _env(delay=2)
    free = np.ones((1, 2, 12, 12), dtype=bool)
    assert env.pos[0, 1].tolist() == [8, 5]
    heard, _ = believed_positions(env, free, predict=False)
    assert heard[0, 0, 1].tolist() == [8, 3]  # where it was 2 steps ago
    believed, live = believed_positions(env, free)
    assert believed[0, 0, 1].tolist() == [8, 5]  # two more steps east: where it is
    assert believed[0, 1, 1].tolist() == [8, 5] and believed[0, 0, 0].tolist() == [2, 1]
    assert live.all()


def test_reckoning_stops_where_the_agents_map_is_blocked() -> None:
    env = _env(delay=2)
    free = np.ones((1, 2, 12, 12), dtype=bool)
    free[0, 0, 8, 5] = False  # agent 0 knows (8, 5) cannot be entered
    believed, _ = believed_positions(env, free)
    assert believed[0, 0, 1].tolist() == [8, 4]
    assert believed[0, 1, 0].tolist() == [2, 1]  # a waiting teammate stays put


def test_without_delay_everyone_knows_the_present() -> None:
    env = _env(delay=0)
    believed, live = believed_positions(env)
    assert (believed[0, :, 1] == env.pos[0, 1]).all() and live.all()
