"""Mission files every ground station opens: QGC `.plan`, `QGC WPL 110` `.waypoints`, GeoJSON.

- `.plan` (QGroundControl, also MAVSDK's importer): fileType Plan, version 1, mission
  version 2, SimpleItems with the non-INT frame and plain degrees (QGC's convention),
  plannedHomePosition, a geoFence (`uavcover.mission.fence`: one inclusion polygon around
  the area, the home and launch point and every item, so the takeoff and the transits lie
  inside it; each no-fly zone as an exclusion polygon). `read_plan` reads it back into
  `MissionItem`s.
- `.waypoints` (Mission Planner, MAVProxy `wp load`): index 0 is home (the ArduPilot
  convention), then the mission items. NaN parameters are written as 0, which both read
  as "default".
- GeoJSON: one FeatureCollection with the area, no-fly zones, the grid's in-area cells
  (one MultiPolygon) and every planner's paths (one LineString per vehicle).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from pymavlink.dialects.v20 import common as _mav
from shapely.geometry import mapping
from shapely.geometry.base import BaseGeometry

from uavcover.mission.fence import Fence, mission_fence
from uavcover.mission.items import (
    PLAIN_FRAME_OF,
    MissionItem,
    VehicleMission,
    waypoint_track,
)
from uavcover.mission.site import Site

MAV_AUTOPILOT_PX4 = _mav.MAV_AUTOPILOT_PX4
MAV_TYPE_QUADROTOR = _mav.MAV_TYPE_QUADROTOR
#: A mission's `autopilot` -> the .plan's firmwareType (MAV_AUTOPILOT): QGroundControl
#: reads it to offer that firmware's commands and conventions.
FIRMWARE_TYPE = {"px4": MAV_AUTOPILOT_PX4, "ardupilot": _mav.MAV_AUTOPILOT_ARDUPILOTMEGA}
_PLAIN_TO_INT = {v: k for k, v in PLAIN_FRAME_OF.items()}


def _rings(geom: BaseGeometry) -> list[list[list[float]]]:
    """Exterior rings as [lat, lon] lists (QGC fence polygons are open rings)."""
    polys = list(geom.geoms) if hasattr(geom, "geoms") else [geom]
    out = []
    for p in polys:
        xy = list(p.exterior.coords)[:-1]
        out.append([[round(lat, 9), round(lon, 9)] for lon, lat in xy])
    return out


def _param(v: float) -> float | None:
    return None if math.isnan(v) else v


def _number(v: float) -> int | float:
    """A whole number as an int: Mission Planner's .plan reader declares cruiseSpeed and
    hoverSpeed as integers and refuses `8.0`; QGroundControl reads either."""
    return int(v) if float(v).is_integer() else float(v)


def plan_document(
    mission: VehicleMission,
    area: BaseGeometry,
    no_fly: Sequence[BaseGeometry],
    speed_m_s: float,
    altitude_m: float,
    fence: Fence | None = None,
    autopilot: str = "px4",
) -> dict[str, Any]:
    """The QGC .plan JSON object of one vehicle's mission.

    fence: the geofence to carry; default the mission fence around the area, the
    vehicle's home and every positional item (what `fly` uploads is built the same way).
    autopilot: px4 or ardupilot, written as firmwareType (12 or 3).
    """
    if fence is None:
        points = [mission.home] + [
            (it.lat_deg, it.lon_deg) for it in mission.items if it.is_positional
        ]
        fence = mission_fence(area, no_fly, points)
    items = []
    for it in mission.items:
        positional = it.frame in PLAIN_FRAME_OF
        lat = it.x / 1e7 if positional else 0.0
        lon = it.y / 1e7 if positional else 0.0
        item: dict[str, Any] = {
            "type": "SimpleItem",
            "command": it.command,
            "frame": PLAIN_FRAME_OF.get(it.frame, it.frame),
            "params": [
                _param(it.param1),
                _param(it.param2),
                _param(it.param3),
                _param(it.param4),
                lat,
                lon,
                it.z if positional else 0.0,
            ],
            "autoContinue": bool(it.autocontinue),
            "doJumpId": it.seq + 1,
        }
        if positional:
            item.update({"Altitude": it.z, "AltitudeMode": 1, "AMSLAltAboveTerrain": None})
        items.append(item)
    polygons = [{"inclusion": True, "polygon": [list(p) for p in fence.inclusion], "version": 1}]
    polygons += [
        {"inclusion": False, "polygon": [list(p) for p in z], "version": 1}
        for z in fence.exclusions
    ]
    return {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "uavcover",
        "mission": {
            "version": 2,
            "firmwareType": FIRMWARE_TYPE[autopilot],
            "vehicleType": MAV_TYPE_QUADROTOR,
            "globalPlanAltitudeMode": 1,
            "cruiseSpeed": _number(speed_m_s),
            "hoverSpeed": _number(speed_m_s),
            "items": items,
            # AMSL of home is unknown to the planner: 0, altitudes are relative to home.
            "plannedHomePosition": [mission.home[0], mission.home[1], 0],
        },
        "geoFence": {"version": 2, "polygons": polygons, "circles": []},
        "rallyPoints": {"version": 2, "points": []},
    }


def read_plan(path: str | Path) -> tuple[list[MissionItem], tuple[float, float], dict[str, Any]]:
    """(items, home (lat, lon), geoFence) of a .plan file; frames back to the INT frames."""
    doc = json.loads(Path(path).read_text(encoding="utf-8"))
    if doc.get("fileType") != "Plan" or doc.get("version") != 1:
        raise ValueError(f"{path}: not a QGC plan (fileType Plan, version 1)")
    mission = doc["mission"]
    if mission.get("version") != 2:
        raise ValueError(f"{path}: mission version {mission.get('version')} is not 2")
    items = []
    for i, d in enumerate(mission["items"]):
        p = [math.nan if v is None else float(v) for v in d["params"]]
        frame = int(d["frame"])
        positional = frame in _PLAIN_TO_INT
        items.append(
            MissionItem(
                seq=i,
                frame=_PLAIN_TO_INT.get(frame, frame),
                command=int(d["command"]),
                current=int(i == 0),
                autocontinue=int(d.get("autoContinue", True)),
                param1=p[0],
                param2=p[1],
                param3=p[2],
                param4=p[3],
                x=round(p[4] * 1e7) if positional else 0,
                y=round(p[5] * 1e7) if positional else 0,
                z=p[6] if positional else 0.0,
            )
        )
    home = mission["plannedHomePosition"]
    return items, (float(home[0]), float(home[1])), doc.get("geoFence", {})


def _wpl_param(v: float) -> str:
    return "NaN" if math.isnan(v) else f"{v:.8f}"


def waypoints_text(mission: VehicleMission) -> str:
    """`QGC WPL 110` text: home at index 0, then every item (lat/lon in plain degrees).

    A parameter the mission leaves unset (NaN: the yaw of takeoff and waypoints) is
    written `NaN`, not 0. MAVLink reads a NaN yaw as "keep the yaw behaviour" (PX4: face
    the next waypoint, MPC_YAW_MODE; ArduCopter ignores a waypoint's yaw and follows
    WP_YAW_BEHAVIOR either way), while 0 on PX4 means "face north" at every waypoint.
    MAVProxy and pymavlink read `NaN` as float NaN, Mission Planner and QGroundControl
    parse it as a number (invariant culture / C locale).
    """
    lines = ["QGC WPL 110"]
    home = (0, 1, 0, 16, 0.0, 0.0, 0.0, 0.0, mission.home[0], mission.home[1], 0.0, 1)
    rows = [home]
    for it in mission.items:
        positional = it.frame in PLAIN_FRAME_OF
        lat = it.x / 1e7 if positional else 0.0
        lon = it.y / 1e7 if positional else 0.0
        params = [it.param1, it.param2, it.param3, it.param4]
        rows.append(
            (
                it.seq + 1,
                0,
                it.frame if not positional else PLAIN_FRAME_OF[it.frame],
                it.command,
                *params,
                lat,
                lon,
                it.z,
                it.autocontinue,
            )
        )
    for r in rows:
        idx, cur, frame, cmd, p1, p2, p3, p4, lat, lon, alt, auto = r
        lines.append(
            "\t".join(
                [
                    str(idx),
                    str(cur),
                    str(frame),
                    str(cmd),
                    _wpl_param(p1),
                    _wpl_param(p2),
                    _wpl_param(p3),
                    _wpl_param(p4),
                    f"{lat:.8f}",
                    f"{lon:.8f}",
                    f"{alt:.6f}",
                    str(auto),
                ]
            )
        )
    return "\n".join(lines) + "\n"


def _feature(geom: Any, **props: Any) -> dict[str, Any]:
    g = mapping(geom) if isinstance(geom, BaseGeometry) else geom
    return {"type": "Feature", "properties": props, "geometry": g}


def _round_geom(geom: BaseGeometry) -> dict[str, Any]:
    return json.loads(shapely.to_geojson(shapely.set_precision(geom, 1e-9)))


def geojson_collection(
    site: Site,
    area: BaseGeometry,
    no_fly: Sequence[BaseGeometry],
    plans: Mapping[str, Sequence[VehicleMission]],
    with_cells: bool = True,
) -> dict[str, Any]:
    """The mission's FeatureCollection (lon, lat). Styles follow Foxglove's Map panel."""
    feats = [
        _feature(
            _round_geom(area),
            name="area",
            kind="area",
            style={"color": "#1f77b4", "weight": 2, "fillOpacity": 0.05},
        )
    ]
    for i, z in enumerate(no_fly):
        feats.append(
            _feature(
                _round_geom(z),
                name=f"no_fly[{i}]",
                kind="no_fly",
                style={"color": "#d62728", "dashArray": "4 4", "fillOpacity": 0.3},
            )
        )
    if with_cells:
        cells = np.argwhere(site.free)
        rings = np.round(site.grid.cell_polygons_geo(cells)[..., ::-1], 8)  # (N, 5, lon/lat)
        coords = rings[:, None].tolist()
        feats.append(
            _feature(
                {
                    "type": "MultiPolygon",
                    "coordinates": coords,
                },
                name="grid cells",
                kind="grid",
                cell_size_m=site.grid.cell_m,
                heading_deg=site.grid.heading_deg,
                rows=site.grid.rows,
                cols=site.grid.cols,
                style={"color": "#7f7f7f", "weight": 0.3, "fillOpacity": 0.0},
            )
        )
    for p_i, (planner, missions) in enumerate(plans.items()):
        for m in missions:
            track = waypoint_track(m)
            feats.append(
                _feature(
                    {
                        "type": "LineString",
                        "coordinates": [[round(lon, 8), round(lat, 8)] for lat, lon in track],
                    },
                    name=f"{planner}/{m.vehicle_id}",
                    kind="path",
                    planner=planner,
                    vehicle=m.vehicle_id,
                    waypoints=len(track) - 2,
                    style={"color": PALETTE[(p_i * 3 + m.sysid - 1) % len(PALETTE)], "weight": 2},
                )
            )
    return {"type": "FeatureCollection", "features": feats}


PALETTE = [
    "#1f77b4",
    "#ff7f0e",
    "#2ca02c",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#17becf",
    "#bcbd22",
    "#7f7f7f",
    "#d62728",
]
