"""`uavcover bench families`: every planner on every task family, paired seeds.

The families are the scales and conditions a mission brings (the default task, larger and
heterogeneous teams, large grids, wind, communication delay, a lost vehicle, a U-shaped
area). Each family runs `trials` paired trials from `seed` (held-out seeds: the
default 5000 is far from the training and tuning seeds 0-99 and 10,000,000...), through
the same harness as `uavcover eval`, so a row of the table is what
`uavcover eval --planner P --seed S --trials N <the family's flags>` prints.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from uavcover.env.config import TaskConfig
from uavcover.env.instances import MapSpec
from uavcover.planners.evaluate import evaluate


def timeout_for(height: int, width: int, sensors: tuple[int, ...]) -> int:
    """A timeout the task needs: three times the cells over the team's swath per step,
    plus a crossing of the grid, at least 100 steps."""
    return int(max(100, 3 * height * width / sum(sensors) + height + width))


def u_area(height: int, width: int) -> np.ndarray:
    """(H, W) bool: a U-shaped area, a wall across the middle with a gap at the west end."""
    area = np.ones((height, width), dtype=bool)
    r = height // 2
    area[r : r + max(1, height // 10), max(3, width // 5) :] = False
    return area


@dataclass(frozen=True)
class Family:
    """One task family: a name, its task, an optional fixed area, and its eval flags."""

    name: str
    task: TaskConfig
    flags: str
    area: np.ndarray | None = None


def _family(name: str, flags: str, area: np.ndarray | None = None, **task: Any) -> Family:
    size = task.get("size", 16)
    h, w = (size, size) if isinstance(size, int) else size
    sensors = task.get("sensors") or (7,) * task.get("agents", 3)
    task.setdefault("agents", len(sensors))
    task.setdefault("max_steps", timeout_for(h, w, tuple(sensors)))
    return Family(name, TaskConfig(collision="deactivate", **task), flags, area)


def families() -> list[Family]:
    """The task families of the learned planner's acceptance bar."""
    return [
        _family("default 16x16, 3 x k7", "", max_steps=100),
        _family("24x24, k 5,5,7", "--size 24 --sensors 5,5,7", size=24, sensors=(5, 5, 7)),
        _family(
            "32x32, k 5,7,7,9", "--size 32 --sensors 5,7,7,9", size=32, sensors=(5, 7, 7, 9)
        ),
        _family("48x48, 6 x k7", "--size 48 --agents 6", size=48, agents=6),
        _family("16x16, wind 0.2", "--wind 0.2", wind=0.2, max_steps=100),
        _family("16x16, delay 2", "--comm-delay 2", comm_delay=2, max_steps=100),
        _family("22x22, 2 x k7", "--size 22 --agents 2", size=22, agents=2),
        _family("22x22, 8 x k7", "--size 22 --agents 8", size=22, agents=8),
        _family("20x20, k 7,7,7", "--size 20 --sensors 7,7,7", size=20, sensors=(7, 7, 7)),
        _family("20x20, k 9,9,9", "--size 20 --sensors 9,9,9", size=20, sensors=(9, 9, 9)),
        _family("16x16, drop 1", "--drop-agents 1", drop_agents=1, max_steps=100),
        _family("64x64, 8 x k7", "--size 64 --agents 8", size=64, agents=8),
        _family("24x24 U-shaped area, 3 x k7", "(area: u_area(24, 24))", u_area(24, 24), size=24),
    ]


def run_families(
    planners: list[str],
    trials: int = 100,
    seed: int = 5000,
    options: dict[str, dict[str, Any]] | None = None,
    only: list[str] | None = None,
) -> list[dict[str, Any]]:
    """One row per (family, planner): mean completion time, its 95 % interval, coverage,
    completed fraction, collisions per trial, and the family's settings."""
    rows = []
    for fam in families():
        if only and not any(o in fam.name for o in only):
            continue
        for name in planners:
            res = evaluate(
                name,
                fam.task,
                trials,
                seed,
                (options or {}).get(name),
                MapSpec(area=fam.area) if fam.area is not None else None,
            )
            s = res.summary
            rows.append(
                {
                    "family": fam.name,
                    "flags": fam.flags,
                    "max_steps": fam.task.max_steps,
                    "planner": name,
                    "completion_time_mean": s["completion_time_mean"],
                    "completion_time_ci95": s["completion_time_ci95"],
                    "coverage_mean": s["coverage_mean"],
                    "completed_fraction": s["completed_fraction"],
                    "collisions_mean": s["collisions_mean"],
                    "trials": trials,
                    "seed": seed,
                    "wall_s": s["wall_s"],
                }
            )
    return rows


def markdown_table(rows: list[dict[str, Any]]) -> str:
    """The rows as a Markdown table: one line per family, one column per planner (mean
    completion time; coverage when below 1; and the ratio of the first planner to
    frontier when both ran)."""
    planners = list(dict.fromkeys(r["planner"] for r in rows))
    by = {(r["family"], r["planner"]): r for r in rows}
    head = "| family | max steps | " + " | ".join(planners)
    ratio = len(planners) > 1 and "frontier" in planners and planners[0] != "frontier"
    head += f" | {planners[0]} / frontier |" if ratio else " |"
    lines = [head, "|" + "---|" * (len(planners) + 2 + (1 if ratio else 0))]
    for fam in dict.fromkeys(r["family"] for r in rows):
        cells = []
        for p in planners:
            r = by.get((fam, p))
            if r is None:
                cells.append("")
                continue
            cell = f"{r['completion_time_mean']:.2f}"
            if r["coverage_mean"] < 1.0:
                cell += f" (cov {r['coverage_mean']:.4f})"
            if r["collisions_mean"] > 0:
                cell += f" [coll {r['collisions_mean']:.2f}]"
            cells.append(cell)
        first = next(r for r in rows if r["family"] == fam)
        line = f"| {fam} | {first['max_steps']} | " + " | ".join(cells)
        if ratio and (fam, "frontier") in by and (fam, planners[0]) in by:
            q = (
                by[(fam, planners[0])]["completion_time_mean"]
                / by[(fam, "frontier")]["completion_time_mean"]
            )
            line += f" | {q:.3f} |"
        else:
            line += " |"
        lines.append(line)
    return "\n".join(lines)
