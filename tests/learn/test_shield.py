"""The conflict shield: the learned planner's agents never pick moves that collide."""

from __future__ import annotations

import numpy as np
import torch

from uavcover.env import CoverageEnv, MapSpec, TaskConfig
from uavcover.learn.shield import shielded_actions


def test_same_target_and_crossing_are_resolved_in_agent_order() -> None:
    cfg = TaskConfig(size=6, agents=3, sensors=(3, 3, 3), obstacle_density=0.0)
    env = CoverageEnv(cfg, 1, MapSpec(starts=np.array([[0, 0], [0, 2], [3, 3]])))
    env.reset(0)
    scores = torch.full((1, 3, 9), -5.0)
    scores[0, 0, 3] = 5.0  # agent 0: E -> (0, 1)
    scores[0, 1, 7] = 5.0  # agent 1: W -> (0, 1) as well; its second choice is S
    scores[0, 1, 5] = 4.0
    scores[0, 2, 0] = 5.0
    a = shielded_actions(env, scores)
    assert a.tolist() == [[3, 5, 0]]
    # crossing diagonals (1,1) NE and (1,2) NW: the second agent falls back to stay
    env = CoverageEnv(cfg, 1, MapSpec(starts=np.array([[1, 1], [1, 2], [4, 4]])))
    env.reset(0)
    scores = torch.full((1, 3, 9), -5.0)
    scores[0, 0, 2] = 5.0
    scores[0, 1, 8] = 5.0
    scores[0, 2, 0] = 5.0
    assert shielded_actions(env, scores).tolist() == [[2, 0, 0]]


def test_shielded_random_policies_never_collide_with_each_other() -> None:
    cfg = TaskConfig(size=8, agents=6, sensors=(3,) * 6, obstacle_density=0.1)
    env = CoverageEnv(cfg, 32)
    env.reset(0)
    gen = torch.Generator().manual_seed(0)
    for _ in range(40):
        scores = torch.randn((32, 6, 9), generator=gen)
        mask = torch.from_numpy(env.action_mask())
        scores = torch.where(mask, scores, torch.full_like(scores, -1e9))
        env.step(shielded_actions(env, scores, sample=True, generator=gen))
    assert env.collisions.sum() == 0
