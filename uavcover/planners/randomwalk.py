"""`random`: every active agent picks uniformly among its valid actions (a floor, not a plan).

Valid means `env.action_mask()`: no blocked target, no corner cutting, no teammate's
cell. Two agents may still pick the same free cell and collide; that is part of the floor.
"""

from __future__ import annotations

import numpy as np

from uavcover.env.core import CoverageEnv


class RandomPlanner:
    """Uniform over valid actions; `seed` and the env's seeds fix the draws."""

    name = "random"
    learned = False

    def __init__(self, seed: int = 0) -> None:
        self.seed = seed
        self.rng = np.random.default_rng(seed)

    def reset(self, env: CoverageEnv) -> None:
        """Reseed from (seed, first env seed, batch size) so reruns repeat exactly."""
        self.rng = np.random.default_rng([self.seed, int(env.seeds[0]), env.num_envs])

    def __call__(self, env: CoverageEnv) -> np.ndarray:
        mask = env.action_mask()  # (E, n, 9)
        keys = np.where(mask, self.rng.random(mask.shape), -1.0)
        return keys.argmax(axis=2)
