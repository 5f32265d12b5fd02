"""A tiny stand-in planner for mission tests: a seeded random walk over valid moves."""

from __future__ import annotations

import numpy as np


class WalkPlanner:
    name = "walk"
    learned = False

    def __init__(self, seed: int = 0) -> None:
        self.rng = np.random.default_rng(seed)

    def reset(self, env) -> None:
        self.rng = np.random.default_rng(0)

    def __call__(self, env) -> np.ndarray:
        mask = env.action_mask()  # (E, n, 9)
        mask[..., 0] = ~mask[..., 1:].any(axis=-1)
        keys = np.where(mask, self.rng.random(mask.shape), -1.0)
        return keys.argmax(axis=-1)


def walk_factory(name: str) -> WalkPlanner:
    return WalkPlanner()
