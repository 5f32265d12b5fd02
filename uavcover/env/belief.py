"""Where each agent believes its teammates are now, under communication delay.

With a delay of d steps an agent hears where its teammates were d steps ago. Taking
those stale cells for their present ones (what `frontier` does) makes two agents chase
the same frontier: each assigns the other to where it no longer is. A ground station
with stale telemetry dead-reckons instead, and so can an agent: from a teammate's last
two known cells it knows its last move, and it advances the teammate along that move
for the d steps it has not heard about, stopping where its own map says the next cell
is not traversable. Everything here is the agent's own knowledge: the trail it has
heard and its map; the hidden map is never read.

Measured with `frontier` on the default task (400 trials from seed 7000): delay 2
18.03 -> 16.53 steps with dead reckoning, delay 4 22.63 -> 20.30.
"""

from __future__ import annotations

import numpy as np

from uavcover.env.core import CoverageEnv


def believed_positions(
    env: CoverageEnv, traversable: np.ndarray | None = None, predict: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """Each agent's belief of every teammate's cell and liveness now.

    traversable: (E, n, H, W) bool, agent i's map of where a teammate may move (needed
    when predict is on and the task has a delay). predict: dead-reckon teammates along
    their last known move (module docstring); off, the stale cells as heard.
    Returns pos (E, n, n, 2) int64 (pos[e, i, q]: agent i's belief of q's row and column;
    i's own cell on the diagonal) and live (E, n, n) bool (as heard: active d steps ago;
    its own liveness on the diagonal). Without delay every agent
    knows the present.
    """
    e, n = env.num_envs, env.n
    now = env.pos.astype(np.int64)
    live = env.active & ~env.done[:, None]
    delay = env.config.comm_delay
    if delay == 0:
        return (
            np.broadcast_to(now[:, None], (e, n, n, 2)).copy(),
            np.broadcast_to(live[:, None], (e, n, n)).copy(),
        )
    t_seen = max(env.t - delay, 0)
    past = env.trail[:, t_seen].astype(np.int64)  # (E, n, 2)
    view = np.repeat(past[:, None], n, axis=1)  # (E, viewer, teammate, 2)
    view_live = np.repeat(env.trail_active[:, t_seen][:, None], n, axis=1)
    if predict and t_seen > 0 and env.t > t_seen:
        if traversable is None:
            raise ValueError("believed_positions: predict needs the agents' traversable maps")
        trav = np.broadcast_to(traversable, (e, n, env.h, env.w))
        move = np.broadcast_to((past - env.trail[:, t_seen - 1])[:, None], view.shape)
        ee = np.arange(e)[:, None, None]
        ii = np.arange(n)[None, :, None]
        for _ in range(env.t - t_seen):
            nxt = view + move
            r = nxt[..., 0].clip(0, env.h - 1)
            c = nxt[..., 1].clip(0, env.w - 1)
            ok = (r == nxt[..., 0]) & (c == nxt[..., 1]) & trav[ee, ii, r, c]
            view = np.where(ok[..., None], nxt, view)
    idx = np.arange(n)
    view[:, idx, idx] = now
    view_live[:, idx, idx] = live
    return view, view_live
