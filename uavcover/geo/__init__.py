"""WGS84 <-> a local metric frame, and the geo-referenced grid (docs/architecture.md, layer geo)."""

from uavcover.geo.frame import LocalFrame
from uavcover.geo.grid import GridFrame, auto_heading_deg, grid_over, rasterize, sensor_cells

__all__ = ["GridFrame", "LocalFrame", "auto_heading_deg", "grid_over", "rasterize", "sensor_cells"]
