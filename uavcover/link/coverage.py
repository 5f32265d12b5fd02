"""Coverage measured from telemetry: each reported position's sensor footprint marks cells.

The footprint of a nadir camera at altitude h is 2 h tan(hfov / 2) wide (or the vehicle's
`footprint_m`, scaled by h over the mission altitude); as in the planning task it is a
k x k window of cells, k the largest odd count that fits, centred on the vehicle's
continuous grid position: a cell counts as seen when its centre lies within k / 2 cells
of the vehicle along both grid axes. A vehicle exactly over a cell centre sees exactly
the k x k cells the planner assumed; wind drift of up to half a cell loses nothing.
Within 10 % below the mission altitude the footprint is the planned one (altitude hold
is that good; without the tolerance 19.99 m of a 20 m plan would lose a row). Between
two fixes the track is sampled every half cell, so a slow telemetry rate does
not leave gaps.
"""

from __future__ import annotations

import math

import numpy as np

from uavcover.geo import sensor_cells
from uavcover.link.telemetry import Fix
from uavcover.mission.load import Mission
from uavcover.mission.site import Site

#: Fraction below the mission altitude still counted as flying at it.
ALT_TOLERANCE = 0.1


class CoverageTracker:
    """The team's covered cells, from fixes. needed: (H, W) bool cells that must be seen."""

    def __init__(self, mission: Mission, site: Site, needed: np.ndarray) -> None:
        self.mission, self.site = mission, site
        self.needed = needed.copy()
        self.covered = np.zeros_like(needed)
        self.needed_cells = int(needed.sum())
        self._last: dict[int, Fix] = {}
        self.path_m: dict[int, float] = {}

    @property
    def covered_cells(self) -> int:
        return int((self.covered & self.needed).sum())

    @property
    def fraction(self) -> float:
        return self.covered_cells / max(self.needed_cells, 1)

    @property
    def complete(self) -> bool:
        return self.covered_cells >= self.needed_cells

    def uncovered(self) -> np.ndarray:
        """(H, W) bool needed cells nobody has seen yet."""
        return self.needed & ~self.covered

    def k_at(self, team_index: int, alt_rel_m: float) -> int:
        """Footprint side in cells of vehicle `team_index` at `alt_rel_m` (0 below 1 m)."""
        if alt_rel_m < 1.0:
            return 0
        planned = self.mission.altitude_m
        if planned * (1 - ALT_TOLERANCE) <= alt_rel_m <= planned:
            alt_rel_m = planned  # altitude hold is this good; a metre low loses no row
        v, cell = self.mission.team[team_index], self.site.grid.cell_m
        if v.footprint_m is not None:
            return sensor_cells(
                cell, footprint_m=v.footprint_m * alt_rel_m / self.mission.altitude_m
            )
        return sensor_cells(cell, alt_rel_m, v.hfov_deg)

    def position(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        """Fractional (row, col) grid position of a point."""
        e, n = self.site.frame.to_local(lat_deg, lon_deg)
        r, c = self.site.grid.local_to_grid(e, n)
        return float(r), float(c)

    def add(self, team_index: int, fixes: list[Fix]) -> None:
        """Mark the footprints along a vehicle's new fixes; add to its path length."""
        if not fixes:
            return
        grid = self.site.grid
        prev = self._last.get(team_index)
        pts = ([prev] if prev is not None else []) + fixes
        lat = np.array([f.lat_deg for f in pts])
        lon = np.array([f.lon_deg for f in pts])
        alt = np.array([f.alt_rel_m for f in pts])
        e, n = self.site.frame.to_local(lat, lon)
        e, n = np.asarray(e, float), np.asarray(n, float)
        if len(pts) > 1:
            self.path_m[team_index] = self.path_m.get(team_index, 0.0) + float(
                np.sum(np.hypot(np.diff(e), np.diff(n)))
            )
        # sample the track every half cell
        samples_e, samples_n, samples_a = [e[:1]], [n[:1]], [alt[:1]]
        for i in range(1, len(pts)):
            d = math.hypot(e[i] - e[i - 1], n[i] - n[i - 1])
            m = max(1, math.ceil(d / (0.5 * grid.cell_m)))
            f = np.arange(1, m + 1) / m
            samples_e.append(e[i - 1] + f * (e[i] - e[i - 1]))
            samples_n.append(n[i - 1] + f * (n[i] - n[i - 1]))
            samples_a.append(alt[i - 1] + f * (alt[i] - alt[i - 1]))
        se, sn, sa = np.concatenate(samples_e), np.concatenate(samples_n), np.concatenate(samples_a)
        rows, cols = grid.local_to_grid(se, sn)
        for r, c, a in zip(np.asarray(rows), np.asarray(cols), sa, strict=True):
            self._mark(r, c, self.k_at(team_index, float(a)))
        self._last[team_index] = fixes[-1]

    def _mark(self, row: float, col: float, k: int) -> None:
        if k <= 0:
            return
        half = k / 2.0
        h, w = self.covered.shape
        # cells whose centre (i + 0.5) lies within half of (row, col)
        r0 = max(0, math.ceil(row - half - 0.5))
        r1 = min(h - 1, math.floor(row + half - 0.5))
        c0 = max(0, math.ceil(col - half - 0.5))
        c1 = min(w - 1, math.floor(col + half - 0.5))
        if r0 <= r1 and c0 <= c1:
            self.covered[r0 : r1 + 1, c0 : c1 + 1] = True
