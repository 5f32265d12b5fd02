"""A slow, obviously-correct observation, written from the spec with loops (for tests)."""

from __future__ import annotations

import numpy as np


def reference_obs(env, e: int, i: int, done: np.ndarray) -> np.ndarray:
    """Observation of agent i in env e from first principles.

    done: (H, W) bool map the agent knows needs nothing more.
    """
    cfg = env.config
    h, w = env.h, env.w
    k = int(env.sensor_k[i])
    j, m = cfg.near_field, cfg.far_field
    r, c = env.pos[e, i]
    blocked = env.blocked_map()[e]

    def cell(rr, cc, inside_map, outside):
        if 0 <= rr < h and 0 <= cc < w:
            return inside_map[rr, cc]
        return outside

    terrain = [
        cell(r + dr, c + dc, blocked, True)
        for dr in range(-(k // 2), k // 2 + 1)
        for dc in range(-(k // 2), k // 2 + 1)
    ]
    near = [
        cell(r + dr, c + dc, done, True)
        for dr in range(-(j // 2), j // 2 + 1)
        for dc in range(-(j // 2), j // 2 + 1)
    ]
    far = []

    def bins(length):  # torch.nn.AdaptiveAvgPool2d's bins
        return [((a * length) // m, -(-((a + 1) * length) // m)) for a in range(m)]

    for y0, y1 in bins(2 * h):
        for x0, x1 in bins(2 * w):
            vals = [
                cell(r - h + y, c - w + x, done, True) for y in range(y0, y1) for x in range(x0, x1)
            ]
            far.append(np.mean(vals))
    act = np.zeros(9)
    act[env.last_action[e, i]] = 1
    return np.concatenate([np.array(terrain, float), np.array(near, float), far, act])
