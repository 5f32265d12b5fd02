"""Draw one trial's paths to a PNG: area, obstacles, seen cells, each agent's path."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from uavcover.planners.evaluate import EvalResult


def plot_paths(result: EvalResult, path: str | Path, trial: int = 0) -> Path:
    """Write trial `trial` of `result` to `path` (PNG, matplotlib Agg); returns the path.

    Light grey: outside the area; black: obstacles; pale green: seen; white: never seen.
    Each agent's cell path in its own colour, a circle at its start, a cross where it ended.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    inst, ep = result.instances, result.episodes
    area, obstacles, seen = inst.area[trial], inst.obstacles[trial], result.seen[trial]
    # 0 outside, 1 unseen, 2 seen, 3 obstacle
    code = np.where(~area, 0, np.where(obstacles, 3, np.where(seen, 2, 1)))
    cmap = ListedColormap(["#cfcfcf", "#ffffff", "#d8f0d0", "#202020"])
    h, w = area.shape
    fig, ax = plt.subplots(figsize=(6, 6 * h / max(w, 1) + 0.4))
    ax.imshow(code, cmap=cmap, vmin=0, vmax=3, interpolation="nearest")
    colours = plt.get_cmap("tab10")
    for i, cells in enumerate(ep.paths(trial)):
        c = colours(i % 10)
        ax.plot(
            cells[:, 1], cells[:, 0], "-", color=c, lw=2, label=f"agent {i} (k={result.sensors[i]})"
        )
        ax.plot(cells[0, 1], cells[0, 0], "o", color=c, ms=8)
        ax.plot(cells[-1, 1], cells[-1, 0], "x", color=c, ms=9, mew=2)
    s = result.summary
    ax.set_title(
        f"{s['planner']}  seed {s['seeds'][trial]}  T = {s['completion_times'][trial]}"
        f"  LB = {s['lower_bounds'][trial]}  coverage {s['coverages'][trial]:.3f}"
    )
    ax.set_xticks([])
    ax.set_yticks([])
    ax.legend(
        loc="upper center",
        bbox_to_anchor=(0.5, -0.01),
        ncol=min(4, len(result.sensors)),
        fontsize=8,
    )
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100, bbox_inches="tight")
    plt.close(fig)
    return out
