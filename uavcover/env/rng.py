"""Counter-based random numbers: a value is a pure function of (seed, step, agent, stream).

Per-environment `np.random.Generator`s would need a Python loop over environments each
step; hashing the counters instead draws a whole batch at once and gives each environment
the same numbers whatever the batch size E (splitmix64 finalizer, Steele et al. 2014).
"""

from __future__ import annotations

import numpy as np

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_K_STEP = np.uint64(0xD1B54A32D192ED03)
_K_AGENT = np.uint64(0xABC98388FB8FAC03)
_K_STREAM = np.uint64(0x8CB92BA72F3D8DD7)

#: Stream ids, one per random process in the environment.
STREAM_WIND = 1
STREAM_WIND_SIDE = 2
STREAM_DROPOUT = 3
STREAM_DROP_TIME = 4


def _mix(z: np.ndarray) -> np.ndarray:
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    return z ^ (z >> np.uint64(31))


def uniform(seeds: np.ndarray, step: int, n_agents: int, stream: int) -> np.ndarray:
    """Uniform floats in [0, 1) of shape (E, n_agents), one stream per (seed, step, agent).

    seeds: uint64 per-environment seeds, shape (E,).
    """
    with np.errstate(over="ignore"):
        base = _mix(seeds.astype(np.uint64) * _GOLDEN + np.uint64(stream) * _K_STREAM)
        base = base + np.uint64(step) * _K_STEP
        agents = np.arange(n_agents, dtype=np.uint64) * _K_AGENT
        z = _mix(_mix(base[:, None] + agents[None, :] + _GOLDEN))
    return (z >> np.uint64(11)).astype(np.float64) * (1.0 / 9007199254740992.0)
