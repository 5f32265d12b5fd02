"""A local east/north metric frame centred on a point (azimuthal equidistant, WGS84).

pyproj's aeqd projection centred on the mission keeps geodesic errors below a millimetre
over tens of kilometres, where flat-earth shortcuts (metres per degree at the centre's
latitude) drift by metres.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import shapely
from pyproj import CRS, Transformer
from shapely.geometry.base import BaseGeometry


@dataclass(frozen=True)
class LocalFrame:
    """East/north metres around an origin (lat_deg, lon_deg)."""

    lat_deg: float
    lon_deg: float
    _to_local: Transformer = field(init=False, repr=False, compare=False)
    _to_geo: Transformer = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        crs = CRS.from_proj4(
            f"+proj=aeqd +lat_0={self.lat_deg!r} +lon_0={self.lon_deg!r} +ellps=WGS84 +units=m"
        )
        object.__setattr__(
            self, "_to_local", Transformer.from_crs("EPSG:4326", crs, always_xy=True)
        )
        object.__setattr__(self, "_to_geo", Transformer.from_crs(crs, "EPSG:4326", always_xy=True))

    def to_local(
        self, lat_deg: np.ndarray | float, lon_deg: np.ndarray | float
    ) -> tuple[np.ndarray, np.ndarray]:
        """(east_m, north_m) of points given in degrees (arrays of any equal shape)."""
        east, north = self._to_local.transform(
            np.asarray(lon_deg, float), np.asarray(lat_deg, float)
        )
        return np.asarray(east), np.asarray(north)

    def to_geo(
        self, east_m: np.ndarray | float, north_m: np.ndarray | float
    ) -> tuple[np.ndarray, np.ndarray]:
        """(lat_deg, lon_deg) of points given in local metres."""
        lon, lat = self._to_geo.transform(np.asarray(east_m, float), np.asarray(north_m, float))
        return np.asarray(lat), np.asarray(lon)

    def geometry_to_local(self, geom: BaseGeometry) -> BaseGeometry:
        """A shapely geometry in (lon, lat) degrees (GeoJSON order), in local (east, north) m."""

        def fn(xy: np.ndarray) -> np.ndarray:
            east, north = self.to_local(xy[:, 1], xy[:, 0])
            return np.stack([east, north], axis=1)

        return shapely.transform(geom, fn)
