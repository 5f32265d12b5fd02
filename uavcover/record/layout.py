"""A Foxglove layout for a log, built from the log's own topics: `layout.json`.

Foxglove's *Import layout* reads the layout format the app itself exports: `configById`
(panel id -> the panel's settings), `layout` (the panel arrangement, a binary tree of
splits with panel ids at its leaves), `globalVariables`, `userNodes`, `playbackConfig`.
A panel id is `<panel type>!<any suffix>`. The settings keys below are the app's own:

- **Map** (`map!...`): every `foxglove.LocationFix` topic (one colour per vehicle, its
  track drawn up to the playhead) and every `foxglove.GeoJSON` topic (area, no-fly
  zones, plans), centred on the area. The Map panel shows every eligible topic not in
  `disabledTopics`; a plan log's other planners' vehicles are listed there, so they
  start hidden and can be switched on in the panel's settings.
- **3D** (`3D!...`): the `foxglove.Grid` coverage topics in frame `map`, seen from
  above, shaded by the cell value (0 no need: clear, 1 not seen: pale, 2 seen: solid).
- **Plot** (`Plot!...`): `covered_fraction` of every `uavcover.CoverageStats` topic.
- **Log** (`RosOut!...`): `/log`.

The layout names only topics given to it, so a layout built from a log's topics names
only topics that exist in that log. `SHIPPED` (package data, `uavcover/record/layout.json`)
is the layout of any flight, for `fly --live` before a log exists: it names the
flight's fixed topics, and the Map panel shows the vehicles' fix topics by itself.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

FIX = "foxglove.LocationFix"
GEOJSON = "foxglove.GeoJSON"
GRID = "foxglove.Grid"
LOG = "foxglove.Log"
STATS = "uavcover.CoverageStats"

MAP_ID = "map!uavcover"
THREE_D_ID = "3D!uavcover"
PLOT_ID = "Plot!uavcover"
LOG_ID = "RosOut!uavcover"

#: The topics every flight log has besides its vehicles' fixes (see `link/flightlog.py`).
FLIGHT_TOPICS: dict[str, str] = {
    "/mission/geojson": GEOJSON,
    "/fly/coverage": GRID,
    "/fly/stats": STATS,
    "/log": LOG,
}

# distinct on the light map tiles; vehicles beyond the list get Foxglove's own colours
_COLOURS = ["#e6194b", "#3cb44b", "#4363d8", "#f58231", "#911eb4", "#42d4f4", "#f032e6"]


@dataclass(frozen=True)
class View:
    """Where the panels look: the area's centre (the origin of frame `map`) and size."""

    lat_deg: float
    lon_deg: float
    extent_m: float

    def zoom(self, panel_px: float = 500.0) -> int:
        """The web-map zoom level at which the area, with a margin, fits panel_px."""
        m_per_px = 1.5 * self.extent_m / panel_px
        z = math.log2(156_543.03 * math.cos(math.radians(self.lat_deg)) / max(m_per_px, 1e-3))
        return max(3, min(19, math.floor(z)))


def build_layout(
    topics: Mapping[str, str],
    view: View | None = None,
    hidden: Iterable[str] = (),
) -> dict[str, Any]:
    """The layout of a log whose topics (topic -> schema name) are given.

    view centres the Map and frames the 3D panel; hidden topics start switched off (the
    Map's `disabledTopics`, a 3D topic not visible, a plot series disabled).
    """
    hidden = set(hidden)
    of = {schema: [t for t, s in topics.items() if s == schema] for schema in set(topics.values())}
    fixes, geojson = of.get(FIX, []), of.get(GEOJSON, [])
    grids, stats, logs = of.get(GRID, []), of.get(STATS, []), of.get(LOG, [])
    shown_fixes = [t for t in fixes if t not in hidden]
    map_config: dict[str, Any] = {
        "layer": "map",
        "customTileUrl": "",
        "disabledTopics": [t for t in fixes + geojson if t in hidden],
        "followTopic": "",
        "topicColors": {t: _COLOURS[i % len(_COLOURS)] for i, t in enumerate(shown_fixes)},
        # newer Foxglove: a vehicle's track up to the playhead; of the GeoJSON (republished
        # after every re-plan) only the latest
        "topicConfig": {t: {"historyMode": "previous"} for t in fixes}
        | {t: {"historyMode": "none"} for t in geojson},
        "maxNativeZoom": 18,
    }
    if view is not None:
        map_config["center"] = {"lat": view.lat_deg, "lon": view.lon_deg}
        map_config["zoomLevel"] = view.zoom()
    distance = 1.6 * view.extent_m if view is not None else 800.0
    three_d = {
        "cameraState": {
            "perspective": False,  # top-down, like the map
            "distance": distance,
            "phi": 0,
            "thetaOffset": 0,
            "target": [0, 0, 0],
            "targetOffset": [0, 0, 0],
            "targetOrientation": [0, 0, 0, 1],
            "fovy": 45,
            "near": 0.5,
            "far": max(5000.0, 4 * distance),
        },
        "followMode": "follow-none",
        "followTf": "map",
        "scene": {},
        "transforms": {},
        "layers": {},
        "publish": {"type": "point", "poseTopic": "", "pointTopic": "", "poseEstimateTopic": ""},
        "topics": {
            t: {
                "visible": t not in hidden,
                "frameLocked": True,
                # 0 (no need) transparent, 1 (not seen) pale, 2 (seen) solid: the area
                # fills in as it is covered
                "colorMode": "gradient",
                "colorField": "coverage",
                "gradient": ["#ffffff00", "#1f77b4ff"],
                "minValue": 0,
                "maxValue": 2,
            }
            for t in grids
        },
    }
    plot = {
        "title": "covered fraction",
        "paths": [
            {
                "value": f"{t}.covered_fraction",
                "enabled": t not in hidden,
                "timestampMethod": "receiveTime",
                "label": _series_label(t),
            }
            for t in stats
        ],
        "minYValue": 0,
        "maxYValue": 1,
        "showXAxisLabels": True,
        "showYAxisLabels": True,
        "showLegend": True,
        "legendDisplay": "floating",
        "showPlotValuesInLegend": True,
        "isSynced": True,
        "xAxisVal": "timestamp",
        "sidebarDimension": 240,
    }
    log_panel = {
        "searchTerms": [],
        "minLogLevel": 1,
        "topicToRender": logs[0] if logs else "/log",
        "nameFilter": {},
    }
    if not logs:
        log_panel.pop("topicToRender")
    return {
        "configById": {MAP_ID: map_config, THREE_D_ID: three_d, PLOT_ID: plot, LOG_ID: log_panel},
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1},
        "layout": {
            "direction": "row",
            "first": MAP_ID,
            "second": {
                "direction": "column",
                "first": THREE_D_ID,
                "second": {
                    "direction": "column",
                    "first": PLOT_ID,
                    "second": LOG_ID,
                    "splitPercentage": 50,
                },
                "splitPercentage": 45,
            },
            "splitPercentage": 55,
        },
    }


def _series_label(stats_topic: str) -> str:
    """`/plan/nrl/stats` -> `nrl`, `/fly/stats` -> `flight`."""
    parts = stats_topic.strip("/").split("/")
    return parts[1] if len(parts) == 3 and parts[0] == "plan" else "flight"


def write_layout(
    path: str | Path,
    topics: Mapping[str, str],
    view: View | None = None,
    hidden: Iterable[str] = (),
) -> Path:
    """Write `build_layout(...)` as JSON at path (written whole, then renamed into place,
    so a reader never sees half of it); returns path."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(build_layout(topics, view, hidden), indent=2) + "\n")
    tmp.replace(path)
    return path


def layout_topics(layout: Mapping[str, Any]) -> set[str]:
    """Every topic a layout of this module names (map colours, settings and disabled
    topics, 3D topics, plot series, the log topic)."""
    panels = layout["configById"]
    m, d3, plot, log = panels[MAP_ID], panels[THREE_D_ID], panels[PLOT_ID], panels[LOG_ID]
    names = set(m["disabledTopics"]) | set(m["topicColors"]) | set(m.get("topicConfig", {}))
    names |= set(d3["topics"])
    names |= {p["value"].rsplit(".", 1)[0] for p in plot["paths"]}
    if "topicToRender" in log:
        names.add(log["topicToRender"])
    return names


def shipped_layout() -> dict[str, Any]:
    """The layout shipped in the package (any flight; import it before a live flight)."""
    text = resources.files("uavcover.record").joinpath("layout.json").read_text()
    return json.loads(text)
