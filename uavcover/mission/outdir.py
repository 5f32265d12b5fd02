"""The output folder rule every run shares: a run writes only into a new or empty folder."""

from __future__ import annotations

from pathlib import Path

from uavcover.errors import MissionError


def require_empty_dir(out_dir: Path, flag: str = "--out") -> None:
    """MissionError unless `out_dir` is absent or an empty folder (a run never mixes its
    files with an earlier run's, nor overwrites them)."""
    if out_dir.exists() and (not out_dir.is_dir() or any(out_dir.iterdir())):
        raise MissionError(f"{flag}: {out_dir} exists and is not empty; choose another")
