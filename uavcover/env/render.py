"""Pictures of an episode: an RGB array and a PNG, in the spirit of the paper's path figures.

Obstacles are dark, cells outside the area white, seen cells light, unseen cells grey, and
each agent's path is drawn in its own colour from its start (circle) to its end (square).
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np

from uavcover.env.core import CoverageEnv

AGENT_COLOURS = np.array(
    [
        (31, 119, 180),
        (214, 39, 40),
        (44, 160, 44),
        (255, 127, 14),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (23, 190, 207),
        (188, 189, 34),
        (127, 127, 127),
    ],
    dtype=np.uint8,
)
_OBSTACLE = (60, 60, 60)
_OUTSIDE = (255, 255, 255)
_SEEN = (222, 235, 247)
_UNSEEN = (170, 170, 170)


def render_rgb(env: CoverageEnv, index: int = 0, cell_px: int = 12) -> np.ndarray:
    """An (H*cell_px, W*cell_px, 3) uint8 image of environment `index` now, with trails."""
    inst = env.instances
    if inst is None:
        raise RuntimeError("reset the environment before rendering it")
    h, w = env.h, env.w
    base = np.empty((h, w, 3), dtype=np.uint8)
    base[:] = _UNSEEN
    base[env.seen_map()[index]] = _SEEN
    base[~inst.area[index]] = _OUTSIDE
    base[inst.obstacles[index]] = _OBSTACLE
    img = np.repeat(np.repeat(base, cell_px, axis=0), cell_px, axis=1)
    trail = env.trail[index, : env.t + 1]  # (T+1, n, 2)
    half = cell_px // 2
    for i in range(env.n):
        colour = AGENT_COLOURS[i % len(AGENT_COLOURS)]
        pts = trail[:, i].astype(np.int64) * cell_px + half
        for (r0, c0), (r1, c1) in itertools.pairwise(pts):
            _line(img, r0, c0, r1, c1, colour)
        _dot(img, *pts[0], colour, radius=max(2, cell_px // 3), square=False)
        _dot(img, *pts[-1], colour, radius=max(2, cell_px // 3), square=True)
    return img


def save_png(env: CoverageEnv, path: str | Path, index: int = 0, title: str | None = None) -> Path:
    """Write environment `index`'s picture to a PNG (with a legend) and return its path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    img = render_rgb(env, index)
    fig, ax = plt.subplots(figsize=(5, 5 * env.h / env.w + 0.4), dpi=120)
    ax.imshow(img, interpolation="nearest")
    ax.set_xticks([])
    ax.set_yticks([])
    cov = float(env.coverage()[index])
    if env.remaining[index] == 0:
        default = f"covered in {int(env.completion_step[index])} steps"
    else:
        default = f"step {env.t}, coverage {cov:.0%}"
    ax.set_title(title or default, fontsize=10)
    for i in range(env.n):
        c = AGENT_COLOURS[i % len(AGENT_COLOURS)] / 255.0
        ax.plot([], [], color=c, label=f"uav_{i} (k={env.sensor_k[i]})")
    ax.legend(
        loc="upper center",
        bbox_to_anchor=(0.5, -0.01),
        ncol=min(env.n, 4),
        fontsize=7,
        frameon=False,
    )
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, bbox_inches="tight")
    plt.close(fig)
    return path


def _line(img: np.ndarray, r0: int, c0: int, r1: int, c1: int, colour: np.ndarray) -> None:
    n = max(abs(r1 - r0), abs(c1 - c0), 1)
    rr = np.round(np.linspace(r0, r1, n + 1)).astype(np.int64)
    cc = np.round(np.linspace(c0, c1, n + 1)).astype(np.int64)
    for d in (-1, 0, 1):
        img[np.clip(rr + d, 0, img.shape[0] - 1), cc] = colour
        img[rr, np.clip(cc + d, 0, img.shape[1] - 1)] = colour


def _dot(img: np.ndarray, r: int, c: int, colour: np.ndarray, radius: int, square: bool) -> None:
    rr, cc = np.mgrid[-radius : radius + 1, -radius : radius + 1]
    keep = np.ones_like(rr, dtype=bool) if square else rr**2 + cc**2 <= radius**2
    rows = np.clip(r + rr[keep], 0, img.shape[0] - 1)
    cols = np.clip(c + cc[keep], 0, img.shape[1] - 1)
    img[rows, cols] = colour
