"""A conflict shield for learned team policies: no two agents pick colliding moves.

The action mask already rules out blocked cells, corner cutting and cells held by a
teammate; what it cannot rule out is two agents choosing moves that collide with each
other (one target cell, or diagonals crossing at one corner). In an agent order that
rotates with the step (so that no agent always yields), each agent takes its best action
(by the policy's scores) that collides with none of the moves its teammates already took
this step; stay never collides. The classical planners resolve
the same conflicts in their steering, so both meet the evaluation rule (a collision
deactivates the agent) on equal terms.

Under wind the shield can also price each move by the chance that a gust turns it into
a collision (`gust_penalty`): a gust turns a move 45 degrees to either side, and the
turned move collides where the action mask rules it out (a known obstacle, a corner, a
teammate's cell) or where it meets a move a teammate already took this step.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from uavcover.env.actions import DELTAS, WIND_NEIGHBOURS
from uavcover.env.core import CoverageEnv
from uavcover.learn.inputs import NEG_INF

#: The learned planner's price of a gust collision under wind, in logit units per unit
#: probability. The policy trains under the no-move rule, where a collision costs a
#: penalty, but is judged under the evaluation rule, where it ends the agent; the shield
#: makes up for it. 40 was the largest of 0, 5, 10, 20, 30, 40, 50, 60, 80 on the wind 0.2
#: tuning seeds (7000-7399) with the completion time unchanged (collisions 0.235 -> 0.210,
#: 18.89 -> 18.85 steps); from 50 up the greedy policy loops along walls (22.6 steps,
#: 4.5 % of the trials unfinished). docs/learning.md has the held-out figures.
GUST_PENALTY = 40.0
#: ... and the wind probability it is priced at is at most this: above it the same price
#: per unit probability outweighs the policy's own preferences and the greedy policy
#: loops (wind 0.3, tuning seeds: 27.99 steps against 22.84 unpriced, 7.5 % of the trials
#: unfinished; priced at 0.2, 22.30 steps and collisions 0.358 against 0.375).
GUST_PRICED_UP_TO = 0.2


def gumbel_argmax(scores: np.ndarray, generator: np.random.Generator) -> np.ndarray:
    """A draw from softmax(scores) over the last axis, torch-free: the argmax of the
    scores plus Gumbel noise. scores (..., 9) -> (...) int."""
    return (scores - np.log(-np.log(generator.random(scores.shape)))).argmax(-1)


def shielded_actions(
    env: CoverageEnv,
    scores: Any,
    sample: bool = False,
    generator: Any = None,
    greedy_rows: np.ndarray | None = None,
    gust_penalty: float = 0.0,
) -> np.ndarray:
    """Actions (E, n) from scores (E, n, 9) (masked logits; -inf-like = invalid), a numpy
    array or a torch tensor.

    greedy: in an agent order that rotates with the step, each agent's highest-scoring
    action that does not collide with the moves chosen before it; sample=True draws from
    softmax(scores) restricted the same way, with `generator`: a numpy Generator
    (Gumbel-max, no torch) or a torch.Generator (torch is imported only then).
    greedy_rows: (E,) bool, environments that act greedily even when sampling.
    gust_penalty: under wind, lowers each move's score by this much per unit probability
    that a gust makes it collide (logit units; the wind priced at most GUST_PRICED_UP_TO;
    0: off; the learned planner uses GUST_PENALTY).
    """
    if not isinstance(scores, np.ndarray):
        scores = scores.detach().cpu().numpy()
    scores = scores.astype(np.float32, copy=False)
    e, n, _ = scores.shape
    pos = env.pos  # (E, n, 2)
    target = pos[:, :, None, :] + DELTAS[None, None]  # (E, n, 9, 2)
    mid2 = 2 * pos[:, :, None, :] + DELTAS[None, None]  # doubled midpoints of the moves
    width = env.w + 2
    t_key = (target[..., 0] + 1) * width + target[..., 1] + 1  # (E, n, 9)
    m_key = (mid2[..., 0] + 2) * (2 * width + 2) + mid2[..., 1] + 2
    chosen = np.zeros((e, n), dtype=np.int64)
    taken_t = np.full((e, n), -1, dtype=np.int64)
    taken_m = np.full((e, n), -1, dtype=np.int64)
    neg = np.finfo(np.float32).min
    row = np.arange(e)
    wind = float(env.config.wind) if gust_penalty > 0 else 0.0
    turned = WIND_NEIGHBOURS[1:]  # (8, 2): the two actions a gust turns move 1..8 into
    # the order rotates with the step, so that no agent always yields (as planners/steer)
    for rank in range(n):
        i = (rank + env.t) % n
        s = scores[:, i].copy()  # (E, 9)
        clash = np.zeros((e, 9), dtype=bool)
        if rank > 0:
            clash_t = (t_key[:, i, :, None] == taken_t[:, None, :]).any(-1)
            clash_m = (m_key[:, i, :, None] == taken_m[:, None, :]).any(-1)
            clash = clash_t | clash_m
            clash[:, 0] = False  # staying put never collides with a teammate's move
        if wind > 0:
            # a turned move collides where the mask rules it out (its score is NEG_INF-
            # like) or where it meets a teammate's move; stay has no gust
            bad = (scores[:, i] < NEG_INF / 2) | clash
            bad[:, 0] = False
            risk = 0.5 * min(wind, GUST_PRICED_UP_TO) * bad[:, turned].sum(-1)  # (E, 8)
            s[:, 1:] -= np.float32(gust_penalty) * risk.astype(np.float32)
        if rank > 0:
            s = np.where(clash, neg, s)
        if sample and isinstance(generator, np.random.Generator):
            a = gumbel_argmax(s, generator)
        elif sample:
            import torch

            probs = torch.softmax(torch.from_numpy(s), -1)
            a = torch.multinomial(probs, 1, generator=generator).squeeze(-1).numpy()
        else:
            a = s.argmax(-1)
        if greedy_rows is not None:
            a = np.where(greedy_rows, s.argmax(-1), a)
        chosen[:, i] = a
        moving = a != 0
        taken_t[:, i] = np.where(moving, t_key[row, i, a], -2)
        taken_m[:, i] = np.where(moving, m_key[row, i, a], -2)
    return chosen
