"""A conflict shield for learned team policies: no two agents pick colliding moves.

The action mask already rules out blocked cells, corner cutting and cells held by a
teammate; what it cannot rule out is two agents choosing moves that collide with each
other (one target cell, or diagonals crossing at one corner). In agent order, each agent
takes its best action (by the policy's scores) that collides with none of the moves its
teammates already took this step; stay never collides. The classical planners resolve
the same conflicts in their steering, so both meet the evaluation rule (a collision
deactivates the agent) on equal terms.
"""

from __future__ import annotations

import numpy as np
import torch

from uavcover.env.actions import DELTAS
from uavcover.env.core import CoverageEnv


def shielded_actions(
    env: CoverageEnv,
    scores: torch.Tensor,
    sample: bool = False,
    generator: torch.Generator | None = None,
) -> np.ndarray:
    """Actions (E, n) from scores (E, n, 9) (masked logits; -inf-like = invalid).

    greedy: each agent's highest-scoring action that does not collide with earlier agents'
    chosen moves; sample=True draws from softmax(scores) restricted the same way.
    """
    e, n, _ = scores.shape
    deltas = torch.from_numpy(DELTAS)  # (9, 2)
    pos = torch.from_numpy(env.pos)  # (E, n, 2)
    target = pos[:, :, None, :] + deltas[None, None]  # (E, n, 9, 2)
    mid2 = 2 * pos[:, :, None, :] + deltas[None, None]  # doubled midpoints of the moves
    width = env.w + 2
    t_key = (target[..., 0] + 1) * width + target[..., 1] + 1  # (E, n, 9)
    m_key = (mid2[..., 0] + 2) * (2 * width + 2) + mid2[..., 1] + 2
    chosen = torch.zeros((e, n), dtype=torch.long)
    taken_t = torch.full((e, n), -1, dtype=torch.long)
    taken_m = torch.full((e, n), -1, dtype=torch.long)
    neg = torch.finfo(scores.dtype).min
    for i in range(n):
        s = scores[:, i].clone()  # (E, 9)
        if i > 0:
            clash_t = (t_key[:, i, :, None] == taken_t[:, None, :i]).any(-1)
            clash_m = (m_key[:, i, :, None] == taken_m[:, None, :i]).any(-1)
            clash = clash_t | clash_m
            clash[:, 0] = False  # staying put never collides with a teammate's move
            s = torch.where(clash, torch.full_like(s, neg), s)
        if sample:
            a = torch.multinomial(torch.softmax(s, -1), 1, generator=generator).squeeze(-1)
        else:
            a = s.argmax(-1)
        chosen[:, i] = a
        moving = a != 0
        row = torch.arange(e)
        taken_t[:, i] = torch.where(moving, t_key[row, i, a], torch.full_like(a, -2))
        taken_m[:, i] = torch.where(moving, m_key[row, i, a], torch.full_like(a, -2))
    return chosen.numpy()
