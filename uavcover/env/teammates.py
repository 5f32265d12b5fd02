"""Where an agent's teammates are, as two more observation maps (not in the paper).

The paper's observation shows the team only through the shared visit history, so two
agents side by side see almost the same thing and, sharing one actor, choose almost the
same move: they fly together and cover the same cells twice. This view adds, per agent:

  near  j x j   1 where an active teammate is, centred on the agent (the near field's frame)
  far   m x m   1 where a far-field bin holds an active teammate (the far field's bins)

so its length j^2 + m^2 does not depend on the grid or the team either. Under a
communication delay d an agent knows where its teammates were d steps ago (the same rule
as for their coverage). Agents that have dropped or crashed are not shown.
"""

from __future__ import annotations

import numpy as np

from uavcover.env.core import CoverageEnv
from uavcover.env.observe import far_field_bins


def teammate_dim(near_field: int, far_field: int) -> int:
    """Length of one agent's teammate view."""
    return near_field * near_field + far_field * far_field


def teammate_view(env: CoverageEnv) -> np.ndarray:
    """(E, n, j*j + m*m) float32 in {0, 1}: each agent's near and far teammate maps."""
    cfg = env.config
    j, m = cfg.near_field, cfg.far_field
    e, n, h, w = env.num_envs, env.n, env.h, env.w
    delay = cfg.comm_delay
    if delay > 0:
        t_seen = max(env.t - delay, 0)
        other_pos = env.trail[:, t_seen].astype(np.int64)
        other_live = env.trail_active[:, t_seen] & env.active
    else:
        other_pos = env.pos.astype(np.int64)
        other_live = env.active.copy()
    me = env.pos.astype(np.int64)
    # rel[e, i, q] = teammate q's cell relative to agent i
    rel = other_pos[:, None, :, :] - me[:, :, None, :]  # (E, n, n, 2)
    shown = other_live[:, None, :] & ~np.eye(n, dtype=bool)[None]  # (E, n, n)
    out = np.zeros((e, n, j * j + m * m), np.float32)

    half = j // 2
    near_ok = shown & (np.abs(rel[..., 0]) <= half) & (np.abs(rel[..., 1]) <= half)
    ee, ii, qq = np.nonzero(near_ok)
    cell = (rel[ee, ii, qq, 0] + half) * j + rel[ee, ii, qq, 1] + half
    out[ee, ii, cell] = 1.0

    # far-field bins over the 2H x 2W window whose corner is (r - H, c - W)
    bins, _ = far_field_bins(h, w, m)
    wr = rel[..., 0] + h  # row inside the window, 0..2H-1
    wc = rel[..., 1] + w
    in_r = (wr[..., None] >= bins[0]) & (wr[..., None] < bins[1])  # (E, n, n, m)
    in_c = (wc[..., None] >= bins[2]) & (wc[..., None] < bins[3])
    in_r &= shown[..., None]
    far = np.einsum("einr,einc->eirc", in_r.astype(np.float32), in_c.astype(np.float32))
    out[..., j * j :] = (far > 0).reshape(e, n, m * m)
    return out
