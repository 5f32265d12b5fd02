"""The mission's area on the grid: local frame, grid frame, masks, launch cells, sensor sizes.

- The local frame is a pyproj aeqd centred on the area's centroid.
- `area` marks cells whose centre lies inside the area polygon (holes respected).
- `obstacles` marks in-area cells whose square touches a no-fly zone. This is stricter than
  "centre inside the zone" on purpose: a leg between two neighbouring free cell centres
  (diagonals never cut a blocked corner in the env) then stays inside the free cells'
  squares, so no planned leg can clip a zone. No-fly cells still need coverage: a camera
  sees into the zone from outside it.
- Launch cells: each vehicle starts on the free in-area cell nearest its launch point; a
  vehicle whose nearest cell is taken by an earlier vehicle (co-located launches) takes
  the next nearest free one, in team order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from uavcover.errors import MissionError
from uavcover.geo import GridFrame, LocalFrame, auto_heading_deg, grid_over, rasterize, sensor_cells
from uavcover.mission.load import Mission


@dataclass(frozen=True, eq=False)
class Site:
    """The rasterized mission area.

    area_local, no_fly_local: geometries in local east/north metres.
    area:      (H, W) bool cells inside the area.
    obstacles: (H, W) bool in-area cells the vehicles may not enter (no-fly).
    starts:    (n, 2) int launch cell per vehicle (distinct, free).
    sensors:   (n,) odd sensor side k per vehicle, in cells.
    """

    frame: LocalFrame
    grid: GridFrame
    area_local: BaseGeometry
    no_fly_local: tuple[BaseGeometry, ...]
    area: np.ndarray
    obstacles: np.ndarray
    starts: np.ndarray
    sensors: tuple[int, ...]

    @property
    def free(self) -> np.ndarray:
        """(H, W) bool cells a vehicle may be on: in the area and not blocked."""
        return self.area & ~self.obstacles


def build_site(mission: Mission) -> Site:
    """Rasterize the mission's area and no-fly zones; place the launch cells; size sensors."""
    c = mission.area.centroid
    frame = LocalFrame(float(c.y), float(c.x))
    area_local = frame.geometry_to_local(mission.area)
    no_fly_local = tuple(frame.geometry_to_local(z) for z in mission.no_fly)
    heading = mission.heading_deg
    if heading is None:
        heading = auto_heading_deg(area_local)
    grid = grid_over(frame, area_local, mission.cell_size_m, heading)
    area = rasterize(grid, area_local)
    obstacles = np.zeros_like(area)
    if no_fly_local:
        obstacles = _touching(grid, shapely.union_all(no_fly_local)) & area
    free = area & ~obstacles
    if not free.any():
        raise MissionError(f"{mission.path}: no free cell left in the area at this cell size")
    sensors = tuple(
        sensor_cells(mission.cell_size_m, mission.altitude_m, v.hfov_deg, v.footprint_m)
        for v in mission.team
    )
    starts = launch_cells(grid, free, [v.launch for v in mission.team])
    return Site(frame, grid, area_local, no_fly_local, area, obstacles, starts, sensors)


def _touching(grid: GridFrame, zone_local: BaseGeometry) -> np.ndarray:
    """(H, W) bool: cells whose square intersects zone_local (tested near the zone only)."""
    g = grid.to_grid_geometry(zone_local)
    x0, y0, x1, y1 = g.bounds
    r0, r1 = max(0, int(np.floor(y0)) - 1), min(grid.rows, int(np.ceil(y1)) + 1)
    c0, c1 = max(0, int(np.floor(x0)) - 1), min(grid.cols, int(np.ceil(x1)) + 1)
    out = np.zeros(grid.shape, dtype=bool)
    if r0 >= r1 or c0 >= c1:
        return out
    rows, cols = np.meshgrid(np.arange(r0, r1), np.arange(c0, c1), indexing="ij")
    boxes = shapely.box(cols, rows, cols + 1, rows + 1)
    shapely.prepare(g)
    # Touching only along an edge or at a corner does not count: the leg keeps its distance.
    hit = shapely.intersects(boxes, g) & ~shapely.touches(boxes, g)
    out[r0:r1, c0:c1] = hit
    return out


def launch_cells(
    grid: GridFrame, free: np.ndarray, launches: list[tuple[float, float]]
) -> np.ndarray:
    """(n, 2) distinct free cells, each the nearest not yet taken to its launch (lat, lon)."""
    if int(free.sum()) < len(launches):
        raise MissionError(f"{len(launches)} vehicles do not fit on {int(free.sum())} free cells")
    points = []
    for lat, lon in launches:
        row, col = grid.local_to_grid(*grid.frame.to_local(lat, lon))
        points.append((float(row), float(col)))
    return nearest_free_cells(free, np.asarray(points))


def nearest_free_cells(free: np.ndarray, points_rc: np.ndarray) -> np.ndarray:
    """(n, 2) int distinct free cells: for each point in turn, the free cell not yet taken
    whose centre is nearest to it (straight-line distance).

    free:      (H, W) bool cells a vehicle may be on (at least n of them).
    points_rc: (n, 2) float (row, col) in fractional grid coordinates: a cell (r, c) spans
               [r, r + 1) x [c, c + 1), so its centre is (r + 0.5, c + 0.5).

    The one placement rule of the project: launch cells at planning, and the cells a
    flight's vehicles are put on for a re-plan or a decision (a vehicle off the grid or
    over a blocked cell goes to the nearest free one; two on one cell are split).
    """
    cells = np.argwhere(free)
    centres = cells + 0.5
    taken = np.zeros(len(cells), dtype=bool)
    out = []
    for r, c in np.asarray(points_rc, dtype=float):
        d = np.hypot(centres[:, 0] - r, centres[:, 1] - c)
        d[taken] = np.inf
        i = int(np.argmin(d))
        taken[i] = True
        out.append(cells[i])
    return np.asarray(out, dtype=np.int64).reshape(-1, 2)
