"""A PNG map of the plans side by side: area, no-fly zones, each vehicle's path per planner."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from uavcover.mission.exports import PALETTE
from uavcover.mission.items import VehicleMission, waypoint_track
from uavcover.mission.site import Site


def _outline(ax, geom, **kw) -> None:
    polys = list(geom.geoms) if hasattr(geom, "geoms") else [geom]
    for p in polys:
        x, y = p.exterior.xy
        ax.fill(x, y, **kw)
        for hole in p.interiors:
            hx, hy = hole.xy
            ax.fill(hx, hy, color="white")


def plot_plans(
    path: str | Path, site: Site, plans: Mapping[str, Sequence[VehicleMission]], title: str
) -> None:
    """Write the side-by-side map (local east/north metres around the area centre) to path."""
    from matplotlib.figure import Figure  # no pyplot: no GUI backend, faster start-up

    n = max(1, len(plans))
    fig = Figure(figsize=(5 * n, 5))
    axes = fig.subplots(1, n, squeeze=False)
    for ax, (planner, missions) in zip(axes[0], plans.items(), strict=False):
        _outline(ax, site.area_local, facecolor="#dbe9f6", edgecolor="#1f77b4", lw=1.5)
        for z in site.no_fly_local:
            _outline(ax, z, facecolor="#f4b6b6", edgecolor="#d62728", lw=1, hatch="//")
        for m in missions:
            track = waypoint_track(m)
            e, nn = site.frame.to_local(track[:, 0], track[:, 1])
            color = PALETTE[(m.sysid - 1) % len(PALETTE)]
            ax.plot(np.asarray(e), np.asarray(nn), "-", color=color, lw=1.2, label=m.vehicle_id)
            ax.plot(float(e[0]), float(nn[0]), "^", color=color, ms=7)
        ax.set_title(planner)
        ax.set_aspect("equal")
        ax.set_xlabel("east (m)")
        ax.set_ylabel("north (m)")
        ax.legend(loc="best", fontsize=7)
    fig.suptitle(title)
    fig.subplots_adjust(left=0.16 / n, right=1 - 0.02 / n, bottom=0.1, top=0.88, wspace=0.3)
    fig.savefig(path, dpi=100)


def plot_coverage(path: str | Path, summary: dict) -> None:
    """Coverage over steps per planner, from a log summary (`uavcover inspect --plot`)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6, 4))
    ax = fig.subplots()
    for p in summary.get("planners", []):
        curve = np.asarray(p["coverage_curve"], dtype=float).reshape(-1, 2)
        ax.plot(curve[:, 0], curve[:, 1], label=p["name"])
    ax.set_xlabel("step")
    ax.set_ylabel("covered fraction")
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    if summary.get("planners"):
        ax.legend(loc="lower right")
    title = Path(summary["file"]).name + (" (recovered)" if summary.get("recovered") else "")
    ax.set_title(title)
    fig.subplots_adjust(left=0.12, right=0.97, bottom=0.13, top=0.9)
    fig.savefig(path, dpi=100)
