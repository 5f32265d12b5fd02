"""Builders of the messages both logs write (plan and flight): one function per message.

Each returns the JSON object of one message of its schema (`record.schemas`), so a plan
log and a flight log cannot drift apart in what a LocationFix or a /log line holds.
"""

from __future__ import annotations

from typing import Any

from uavcover.record.schemas import LOG_LEVEL, stamp

#: An unknown position covariance (position_covariance_type 0 = unknown).
_UNKNOWN_COVARIANCE = [0.0] * 9


def log_line(text: str, t_ns: int, name: str, level: str = "info") -> dict[str, Any]:
    """A foxglove.Log message: `text` from `name` at `t_ns` (ns); level debug..fatal."""
    return {
        "timestamp": stamp(t_ns),
        "level": LOG_LEVEL[level],
        "message": text,
        "name": name,
        "file": "",
        "line": 0,
    }


def location_fix(
    frame_id: str, lat_deg: float, lon_deg: float, alt_m: float, t_ns: int
) -> dict[str, Any]:
    """A foxglove.LocationFix at (lat_deg, lon_deg), altitude alt_m (above home), at t_ns."""
    return {
        "timestamp": stamp(t_ns),
        "frame_id": frame_id,
        "latitude": float(lat_deg),
        "longitude": float(lon_deg),
        "altitude": float(alt_m),
        "position_covariance": _UNKNOWN_COVARIANCE,
        "position_covariance_type": 0,
    }


def coverage_stats(
    planner: str,
    step: int,
    covered_fraction: float,
    covered_cells: int,
    needed_cells: int,
    path_length_m: float,
    completed: bool,
    t_ns: int,
) -> dict[str, Any]:
    """A uavcover.CoverageStats message (fraction clamped to 0..1, path rounded to mm)."""
    return {
        "timestamp": stamp(t_ns),
        "planner": planner,
        "step": int(step),
        "covered_fraction": min(1.0, max(0.0, float(covered_fraction))),
        "covered_cells": int(covered_cells),
        "needed_cells": int(needed_cells),
        "path_length_m": round(float(path_length_m), 3),
        "completed": bool(completed),
    }
