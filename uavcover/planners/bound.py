"""A per-instance lower bound on completion time, LB = max(reachability, sensor throughput).

Derived below for heterogeneous sensors (agent i senses the
k_i x k_i window centred on it). F is the set of needed cells (`Instances.needed`).

- Reachability: D_i = BFS steps from agent i's start over the free cells (the env's move
  rule); cell c can first be seen at S(c) = min_i min over the k_i-window around c of D_i.
  LB_1 = max over c in F of S(c).
- Throughput: a straight move reveals at most k_i new cells and a diagonal one at most
  2 k_i - 1, staying reveals none, so after t steps at most |U_0| + t * sum_i (2 k_i - 1)
  cells are seen (U_0: cells seen at t = 0). LB_2 = ceil((|F| - |U_0|) / sum_i (2 k_i - 1)).

Wind, dropout and delay only slow a team down, so LB holds under every factor.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from uavcover.env.instances import Instances
from uavcover.planners.grid import UNREACHED, bfs_distance


def lower_bounds(instances: Instances, sensors: tuple[int, ...] | np.ndarray) -> np.ndarray:
    """LB per instance, (E,) int64 steps. sensors: k per agent, (n,)."""
    return np.maximum(*_bounds(instances, np.asarray(sensors, dtype=np.int64)))


def bound_parts(
    instances: Instances, sensors: tuple[int, ...] | np.ndarray
) -> dict[str, np.ndarray]:
    """The two bounds separately: {"reachability": (E,), "throughput": (E,)} int64."""
    reach, thru = _bounds(instances, np.asarray(sensors, dtype=np.int64))
    return {"reachability": reach, "throughput": thru}


def _bounds(inst: Instances, ks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    e, h, w = inst.area.shape
    n = len(ks)
    free = inst.area & ~inst.obstacles
    src = np.zeros((e, n, h, w), dtype=bool)
    env = np.arange(e)[:, None]
    src[env, np.arange(n)[None, :], inst.starts[..., 0], inst.starts[..., 1]] = True
    free_b = np.broadcast_to(free[:, None], (e, n, h, w)).reshape(e * n, h, w)
    dist = bfs_distance(free_b, src.reshape(e * n, h, w)).reshape(e, n, h, w).astype(np.float64)
    dist[dist >= UNREACHED] = np.inf
    first_seen = np.full((e, h, w), np.inf)
    seen0 = np.zeros((e, h, w), dtype=bool)
    for i, k in enumerate(ks):
        s_i = ndimage.minimum_filter(dist[:, i], size=(1, k, k), mode="constant", cval=np.inf)
        first_seen = np.minimum(first_seen, s_i)
        seen0 |= s_i == 0
    need = inst.needed
    reach = np.where(need, first_seen, 0.0).reshape(e, -1).max(axis=1)
    reach = np.where(np.isfinite(reach), reach, 0).astype(np.int64)
    left = (need & ~seen0).reshape(e, -1).sum(axis=1)
    rate = int((2 * ks - 1).sum())
    thru = -(-left // rate)
    return reach, thru.astype(np.int64)
