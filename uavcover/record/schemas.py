"""The JSON schemas of the channels uavcover writes (Foxglove well-known and uavcover.*).

These are the project's own definitions of the fields it emits; tests validate every
message against the official Foxglove schemas as well. Foxglove reads a JSON channel as a
well-known type when the schema name is exactly `foxglove.<Name>` with encoding
`jsonschema` and messages are `json`.
"""

from __future__ import annotations

from typing import Any

_TIME = {
    "type": "object",
    "title": "time",
    "properties": {
        "sec": {"type": "integer", "minimum": 0},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999},
    },
    "required": ["sec", "nsec"],
}
_VEC3 = {
    "type": "object",
    "properties": {k: {"type": "number"} for k in "xyz"},
    "required": ["x", "y", "z"],
}
_QUAT = {
    "type": "object",
    "properties": {k: {"type": "number"} for k in "xyzw"},
    "required": ["x", "y", "z", "w"],
}


def _obj(title: str, description: str, props: dict[str, Any]) -> dict[str, Any]:
    return {
        "title": title,
        "description": description,
        "type": "object",
        "properties": props,
        "required": list(props),
    }


GEOJSON = _obj(
    "foxglove.GeoJSON",
    "GeoJSON data for annotating maps",
    {"geojson": {"type": "string", "description": "a FeatureCollection (UTF-8)"}},
)

LOCATION_FIX = _obj(
    "foxglove.LocationFix",
    "A navigation satellite fix (WGS84)",
    {
        "timestamp": _TIME,
        "frame_id": {"type": "string"},
        "latitude": {"type": "number", "description": "degrees"},
        "longitude": {"type": "number", "description": "degrees"},
        "altitude": {"type": "number", "description": "metres (above home for planned paths)"},
        "position_covariance": {
            "type": "array",
            "items": {"type": "number"},
            "minItems": 9,
            "maxItems": 9,
        },
        "position_covariance_type": {"type": "integer", "enum": [0, 1, 2, 3]},
    },
)

GRID = _obj(
    "foxglove.Grid",
    "A 2D grid of data (coverage state per cell)",
    {
        "timestamp": _TIME,
        "frame_id": {"type": "string"},
        "pose": {
            "type": "object",
            "properties": {"position": _VEC3, "orientation": _QUAT},
            "required": ["position", "orientation"],
        },
        "column_count": {"type": "integer", "minimum": 0},
        "cell_size": {
            "type": "object",
            "properties": {"x": {"type": "number"}, "y": {"type": "number"}},
            "required": ["x", "y"],
        },
        "row_stride": {"type": "integer", "minimum": 0},
        "cell_stride": {"type": "integer", "minimum": 0},
        "fields": {
            "type": "array",
            "items": {
                "type": "object",
                "properties": {
                    "name": {"type": "string"},
                    "offset": {"type": "integer", "minimum": 0},
                    "type": {"type": "integer", "minimum": 0, "maximum": 8},
                },
                "required": ["name", "offset", "type"],
            },
        },
        "data": {"type": "string", "contentEncoding": "base64"},
    },
)

LOG = _obj(
    "foxglove.Log",
    "A log message",
    {
        "timestamp": _TIME,
        "level": {"type": "integer", "enum": [0, 1, 2, 3, 4, 5]},
        "message": {"type": "string"},
        "name": {"type": "string"},
        "file": {"type": "string"},
        "line": {"type": "integer", "minimum": 0},
    },
)

COVERAGE_STATS = _obj(
    "uavcover.CoverageStats",
    "Coverage of one planner's rollout at a step",
    {
        "timestamp": _TIME,
        "planner": {"type": "string"},
        "step": {"type": "integer", "minimum": 0},
        "covered_fraction": {"type": "number", "minimum": 0, "maximum": 1},
        "covered_cells": {"type": "integer", "minimum": 0},
        "needed_cells": {"type": "integer", "minimum": 0},
        "path_length_m": {
            "type": "number",
            "minimum": 0,
            "description": "team path length flown up to this step",
        },
        "completed": {"type": "boolean"},
    },
)

MAVLINK_FRAME = _obj(
    "uavcover.MavlinkFrame",
    "One raw MAVLink frame as sent or received by the ground (signature included)",
    {
        "timestamp": _TIME,
        "direction": {"type": "string", "enum": ["rx", "tx"]},
        "system_id": {"type": "integer", "minimum": 0, "description": "the vehicle (0: all)"},
        "link": {"type": "string", "description": "the connection URL"},
        "data": {"type": "string", "contentEncoding": "base64"},
    },
)

#: Schema name -> schema, for the writer.
SCHEMAS: dict[str, dict[str, Any]] = {
    s["title"]: s for s in (GEOJSON, LOCATION_FIX, GRID, LOG, COVERAGE_STATS, MAVLINK_FRAME)
}

LOG_LEVEL = {"debug": 1, "info": 2, "warning": 3, "error": 4, "fatal": 5}


def stamp(ns: int) -> dict[str, int]:
    """A Foxglove time {sec, nsec} from integer nanoseconds."""
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}
