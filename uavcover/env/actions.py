"""The nine actions, in their fixed index order (the README's task table), and wind's
neighbour table.

Rows grow southwards (row 0 is the north edge); columns grow eastwards.
"""

from __future__ import annotations

import numpy as np

ACTION_NAMES: tuple[str, ...] = ("stay", "N", "NE", "E", "SE", "S", "SW", "W", "NW")
NUM_ACTIONS = 9

#: (d_row, d_col) per action, shape (9, 2).
DELTAS = np.array(
    [(0, 0), (-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1)],
    dtype=np.int64,
)

#: True for the four diagonal moves, shape (9,).
IS_DIAGONAL = np.abs(DELTAS).sum(axis=1) == 2

#: Cell-unit length of each move (diagonals are sqrt 2), shape (9,).
STEP_LENGTH = np.sqrt((DELTAS**2).sum(axis=1)).astype(np.float64)

#: The two neighbouring directions of each move (N -> NE, NW); stay has none (stays), (9, 2).
WIND_NEIGHBOURS = np.array(
    [(0, 0)] + [(1 + (i + 1) % 8, 1 + (i - 1) % 8) for i in range(8)], dtype=np.int64
)

#: Cost of a move per unit probability that a gust turns it into a collision (which ends
#: the agent in the evaluation task), in steps. 40 was the best of 10..160 for frontier
#: on the default task with wind 0.1, 0.2 and 0.4 (seeds 0..99). Frontier's steering and
#: the per-action features (`features.assigned` under wind) both price moves with it.
WIND_RISK_WEIGHT = 40.0


def action_from_delta(d_row: int, d_col: int) -> int:
    """The action index that moves by (d_row, d_col), each in {-1, 0, 1}."""
    for a, (dr, dc) in enumerate(DELTAS):
        if dr == d_row and dc == d_col:
            return a
    raise ValueError(f"no action moves by ({d_row}, {d_col})")
