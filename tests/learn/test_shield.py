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


def _edge_scores(env: CoverageEnv) -> torch.Tensor:
    """Agent 0 on the top edge prefers E (a gust turns it NE, off the grid) to SE by a
    little; the other agents stay."""
    scores = torch.full((1, 3, 9), -5.0)
    scores[0, 0, 3] = 5.0  # E: its gust sides are NE (off the grid) and SE
    scores[0, 0, 4] = 4.9  # SE: its gust sides are E and S, both free
    scores[0, 1:, 0] = 5.0
    mask = torch.from_numpy(env.action_mask())
    return torch.where(mask, scores, torch.full_like(scores, -1e9))


def test_gust_penalty_prices_moves_a_gust_turns_into_a_collision() -> None:
    starts = MapSpec(starts=np.array([[0, 2], [5, 0], [5, 5]]))
    windy = CoverageEnv(
        TaskConfig(size=6, agents=3, sensors=(3, 3, 3), obstacle_density=0.0, wind=0.2), 1, starts
    )
    windy.reset(0)
    assert shielded_actions(windy, _edge_scores(windy))[0, 0] == 3
    # 40 per unit probability: E loses 40 * 0.2 / 2 = 4 and falls below SE
    assert shielded_actions(windy, _edge_scores(windy), gust_penalty=40.0)[0, 0] == 4
    assert shielded_actions(windy, _edge_scores(windy), gust_penalty=1.0)[0, 0] == 3
    calm = CoverageEnv(
        TaskConfig(size=6, agents=3, sensors=(3, 3, 3), obstacle_density=0.0), 1, starts
    )
    calm.reset(0)  # no wind, no gusts: the penalty changes nothing
    assert shielded_actions(calm, _edge_scores(calm), gust_penalty=40.0)[0, 0] == 3


def test_gust_penalty_counts_a_teammate_move_the_gust_would_meet() -> None:
    cfg = TaskConfig(size=6, agents=3, sensors=(3, 3, 3), obstacle_density=0.0, wind=0.2)
    env = CoverageEnv(cfg, 1, MapSpec(starts=np.array([[1, 3], [2, 1], [5, 5]])))
    env.reset(0)  # step 0: agent 0 chooses first
    scores = torch.full((1, 3, 9), -5.0)
    scores[0, 0, 7] = 5.0  # agent 0: W to (1, 2)
    scores[0, 1, 3] = 5.0  # agent 1: E to (2, 2); a gust turns it NE, into (1, 2)
    scores[0, 1, 5] = 4.9  # or S to (3, 1), whose gust sides (3, 0), (3, 2) meet nobody
    scores[0, 2, 0] = 5.0
    assert shielded_actions(env, scores)[0].tolist() == [7, 3, 0]
    assert shielded_actions(env, scores, gust_penalty=40.0)[0].tolist() == [7, 5, 0]
