"""WGS84 <-> a local metric frame, and the geo-referenced grid (see DESIGN.md, layer geo)."""

from uavcover.geo.frame import LocalFrame

__all__ = ["LocalFrame"]
