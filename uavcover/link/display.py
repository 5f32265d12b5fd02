"""The live display of `uavcover fly`: per vehicle mode, progress, battery, link; coverage."""

from __future__ import annotations

import math
from typing import Any

from rich.live import Live
from rich.table import Table


class LiveDisplay:
    """A rich Live table, refreshed by `update` (called from the flight's monitor loop)."""

    def __init__(self, title: str) -> None:
        self.title = title
        self._live = Live(Table(), refresh_per_second=4, transient=False)

    def __enter__(self) -> LiveDisplay:
        self._live.__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        self._live.__exit__(None, None, None)

    def update(self, rows: list[dict[str, Any]], coverage: float, flight_s: float) -> None:
        t = Table(title=f"{self.title}: coverage {coverage:.1%}, flight {flight_s:.0f} s")
        for col in (
            "vehicle",
            "sysid",
            "status",
            "mode",
            "armed",
            "alt m",
            "item",
            "battery",
            "link",
        ):
            t.add_column(col)
        for r in rows:
            alt = r["alt_rel_m"]
            bat = r["battery_pct"]
            age = r["heartbeat_age_s"]
            link = "-" if math.isinf(age) else f"{r['link_quality']:.0%} ({age:.1f} s)"
            t.add_row(
                str(r["vehicle"]),
                str(r["system_id"]),
                str(r["status"]),
                str(r["mode"]),
                "yes" if r["armed"] else "no",
                "-" if alt is None else f"{alt:.0f}",
                f"{r['mission_seq']}/{r['mission_total']}" if r["mission_total"] < 65535 else "-",
                "-" if math.isnan(bat) else f"{bat:.0f}%",
                link,
            )
        self._live.update(t)
