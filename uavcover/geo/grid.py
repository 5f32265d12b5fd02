"""The geo-referenced grid: a rotated square-cell grid laid over a local metric frame.

Conventions (shared with `uavcover.env`): row 0 is the grid's "north" edge and rows grow
"southward", columns grow "eastward" -- in the grid's own rotated axes. `heading_deg` is
the compass bearing (clockwise from true north) of the grid's up axis (the direction of
decreasing row). With heading 0 rows run due south and columns due east.

In the local east/north frame (metres), with theta = heading_deg in radians:

    up    = ( sin theta,  cos theta)       (row - 1)
    right = ( cos theta, -sin theta)       (col + 1)
    centre(row, col) = corner + (col + 0.5) * cell * right - (row + 0.5) * cell * up

where `corner` is the outer corner of cell (0, 0) (the grid's "north-west" corner).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from uavcover.geo.frame import LocalFrame


@dataclass(frozen=True)
class GridFrame:
    """A rows x cols grid of square cells of side cell_m, rotated by heading_deg.

    frame:      the local metric frame (aeqd) the grid lies in.
    corner_e_m, corner_n_m: the outer corner of cell (0, 0), in the local frame (metres).
    """

    frame: LocalFrame
    corner_e_m: float
    corner_n_m: float
    cell_m: float
    heading_deg: float
    rows: int
    cols: int

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, cols)."""
        return (self.rows, self.cols)

    def _axes(self) -> tuple[np.ndarray, np.ndarray]:
        th = math.radians(self.heading_deg)
        return np.array([math.sin(th), math.cos(th)]), np.array([math.cos(th), -math.sin(th)])

    # -- grid (fractional row/col) <-> local metres --------------------------------------
    def grid_to_local(
        self, row: np.ndarray | float, col: np.ndarray | float
    ) -> tuple[np.ndarray, np.ndarray]:
        """(east_m, north_m) of fractional grid coordinates; cell centres are at i + 0.5.

        Here `row` and `col` are continuous: (0, 0) is the corner, (r + 0.5, c + 0.5) the
        centre of cell (r, c).
        """
        up, right = self._axes()
        row = np.asarray(row, float)
        col = np.asarray(col, float)
        e = self.corner_e_m + self.cell_m * (col * right[0] - row * up[0])
        n = self.corner_n_m + self.cell_m * (col * right[1] - row * up[1])
        return e, n

    def local_to_grid(
        self, east_m: np.ndarray | float, north_m: np.ndarray | float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Fractional (row, col) of local points (inverse of `grid_to_local`)."""
        up, right = self._axes()
        de = np.asarray(east_m, float) - self.corner_e_m
        dn = np.asarray(north_m, float) - self.corner_n_m
        col = (de * right[0] + dn * right[1]) / self.cell_m
        row = -(de * up[0] + dn * up[1]) / self.cell_m
        return row, col

    # -- cells <-> WGS84 -----------------------------------------------------------------
    def cell_centre_local(self, cells: np.ndarray) -> np.ndarray:
        """(N, 2) east/north metres of the centres of (N, 2) int (row, col) cells."""
        cells = np.asarray(cells)
        e, n = self.grid_to_local(cells[..., 0] + 0.5, cells[..., 1] + 0.5)
        return np.stack([e, n], axis=-1)

    def cell_to_geo(self, cells: np.ndarray) -> np.ndarray:
        """(N, 2) lat/lon degrees of the centres of (N, 2) int (row, col) cells."""
        cells = np.asarray(cells)
        e, n = self.grid_to_local(cells[..., 0] + 0.5, cells[..., 1] + 0.5)
        lat, lon = self.frame.to_geo(e, n)
        return np.stack([lat, lon], axis=-1)

    def geo_to_cell(self, lat_deg: np.ndarray | float, lon_deg: np.ndarray | float) -> np.ndarray:
        """(..., 2) int (row, col) of the cells holding the given points (may be off-grid)."""
        e, n = self.frame.to_local(lat_deg, lon_deg)
        row, col = self.local_to_grid(e, n)
        return np.stack([np.floor(row), np.floor(col)], axis=-1).astype(np.int64)

    def to_grid_geometry(self, geom: BaseGeometry) -> BaseGeometry:
        """A local-frame geometry expressed in grid units (x = col, y = row)."""

        def fn(xy: np.ndarray) -> np.ndarray:
            row, col = self.local_to_grid(xy[:, 0], xy[:, 1])
            return np.stack([col, row], axis=1)

        return shapely.transform(geom, fn)

    def cell_polygons_geo(self, cells: np.ndarray) -> np.ndarray:
        """(N, 5, 2) closed lat/lon rings of the cells' outlines."""
        cells = np.asarray(cells, float)
        corners = np.array([(0, 0), (0, 1), (1, 1), (1, 0), (0, 0)], float)
        rows = cells[:, None, 0] + corners[None, :, 0]
        cols = cells[:, None, 1] + corners[None, :, 1]
        e, n = self.grid_to_local(rows, cols)
        lat, lon = self.frame.to_geo(e, n)
        return np.stack([lat, lon], axis=-1)


def auto_heading_deg(area_local: BaseGeometry) -> float:
    """Heading (degrees, in [-45, 45)) aligning the grid with the minimum rotated rectangle."""
    rect = shapely.minimum_rotated_rectangle(area_local)
    xy = np.asarray(rect.exterior.coords)
    if len(xy) < 4:
        return 0.0
    edges = np.diff(xy[:4], axis=0)
    longest = edges[np.argmax(np.hypot(edges[:, 0], edges[:, 1]))]
    # Bearing of that edge (clockwise from north), folded onto the grid's 90-degree symmetry.
    bearing = math.degrees(math.atan2(longest[0], longest[1]))
    return float((bearing + 45.0) % 90.0 - 45.0)


def grid_over(
    frame: LocalFrame, area_local: BaseGeometry, cell_m: float, heading_deg: float
) -> GridFrame:
    """The smallest grid of cell_m cells at heading_deg whose cells cover area_local's bounds."""
    probe = GridFrame(frame, 0.0, 0.0, cell_m, heading_deg, 1, 1)
    col0, row0, col1, row1 = probe.to_grid_geometry(area_local).bounds
    eps = 1e-6  # bounds that sit on a cell edge up to float error do not add a cell
    r0, c0 = math.floor(row0 + eps), math.floor(col0 + eps)
    rows = max(1, math.ceil(row1 - eps) - r0)
    cols = max(1, math.ceil(col1 - eps) - c0)
    e, n = probe.grid_to_local(r0, c0)
    return GridFrame(frame, float(e), float(n), cell_m, heading_deg, int(rows), int(cols))


def rasterize(grid: GridFrame, geom_local: BaseGeometry) -> np.ndarray:
    """(rows, cols) bool: True where the cell centre lies inside geom_local (local metres)."""
    g = grid.to_grid_geometry(geom_local)
    rows, cols = np.meshgrid(np.arange(grid.rows) + 0.5, np.arange(grid.cols) + 0.5, indexing="ij")
    return shapely.contains_xy(g, cols, rows)


def sensor_cells(
    cell_m: float,
    altitude_m: float | None = None,
    hfov_deg: float | None = None,
    footprint_m: float | None = None,
) -> int:
    """Sensor side k in cells: the largest odd k with k * cell_m <= footprint, at least 1.

    footprint = 2 * altitude_m * tan(hfov_deg / 2) unless footprint_m is given.
    """
    if footprint_m is None:
        if altitude_m is None or hfov_deg is None:
            raise ValueError("give footprint_m, or altitude_m and hfov_deg")
        footprint_m = 2.0 * altitude_m * math.tan(math.radians(hfov_deg) / 2.0)
    # A tiny tolerance so that a footprint of exactly k cells (up to float error) gives k.
    n = math.floor(footprint_m / cell_m + 1e-9)
    k = n if n % 2 == 1 else n - 1
    return max(1, k)
