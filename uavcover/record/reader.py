"""Read an MCAP log back: a summary like `mcap info`, the mission outcome, crash recovery.

The file is read by one linear scan of its records (the same path for a finished log and
for a crashed one): a log whose scan ends without a footer -- killed while writing, or
truncated -- is reported as `recovered`, with the messages of every complete chunk, and
the error the scan stopped at. Half-written records are never returned by the mcap
stream reader.
"""

from __future__ import annotations

import itertools
import json
import math
import struct
from collections import defaultdict
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from mcap.exceptions import McapError
from mcap.records import Attachment, Channel, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from uavcover.errors import LogError

STATS_SCHEMA = "uavcover.CoverageStats"
FLIGHT = "flight"  # the planner name of a flight's stats (their step is flight seconds)
FIX_SCHEMA = "foxglove.LocationFix"


def read_summary(path: str | Path) -> dict[str, Any]:
    """Scan the log at path; return its summary (see `uavcover inspect --json`)."""
    path = Path(path)
    try:
        f = open(path, "rb")  # noqa: SIM115 (closed below)
    except OSError as err:
        raise LogError(f"{path}: cannot open the log ({err.strerror})") from None
    header: Header | None = None
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    counts: dict[int, int] = defaultdict(int)
    first: dict[int, int] = {}
    last: dict[int, int] = {}
    stats: dict[str, list[dict[str, Any]]] = defaultdict(list)
    fixes: dict[int, list[tuple[float, float]]] = defaultdict(list)
    attachments: list[dict[str, Any]] = []
    metadata: list[dict[str, Any]] = []
    footer = False
    error = ""
    with f:
        try:
            for rec in StreamReader(f, emit_chunks=False).records:
                if isinstance(rec, Message):
                    cid = rec.channel_id
                    counts[cid] += 1
                    first.setdefault(cid, rec.log_time)
                    last[cid] = rec.log_time
                    ch = channels.get(cid)
                    schema = schemas.get(ch.schema_id) if ch else None
                    if schema is not None and schema.name == STATS_SCHEMA:
                        msg = json.loads(rec.data)
                        stats[msg["planner"]].append(msg)
                    elif schema is not None and schema.name == FIX_SCHEMA:
                        msg = json.loads(rec.data)
                        fixes[cid].append((msg["latitude"], msg["longitude"]))
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec
                elif isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Header):
                    header = rec
                elif isinstance(rec, Attachment):
                    attachments.append(
                        {
                            "name": rec.name,
                            "media_type": rec.media_type,
                            "size": len(rec.data),
                            "log_time_ns": rec.log_time,
                        }
                    )
                elif isinstance(rec, Metadata):
                    metadata.append({"name": rec.name, "data": dict(rec.metadata)})
                elif isinstance(rec, Footer):
                    footer = True
        except (McapError, struct.error, EOFError, ValueError, OSError) as err:
            error = f"{type(err).__name__}: {err}" if str(err) else type(err).__name__
    if header is None:
        raise LogError(f"{path}: not an MCAP log, or nothing readable ({error or 'empty'})")
    total = sum(counts.values())
    start = min(first.values()) if first else 0
    end = max(last.values()) if last else 0
    chans = []
    for cid, ch in sorted(channels.items()):
        n = counts.get(cid, 0)
        dur_s = (last.get(cid, 0) - first.get(cid, 0)) / 1e9
        schema = schemas.get(ch.schema_id)
        chans.append(
            {
                "id": cid,
                "topic": ch.topic,
                "schema": schema.name if schema else "",
                "schema_encoding": schema.encoding if schema else "",
                "message_encoding": ch.message_encoding,
                "count": n,
                "hz_min": (n - 1) / dur_s if dur_s > 0 else None,
                "hz_max": n / dur_s if dur_s > 0 else None,
            }
        )
    return {
        "file": str(path),
        "library": header.library,
        "profile": header.profile,
        "messages": total,
        "start_ns": start,
        "end_ns": end,
        "duration_s": (end - start) / 1e9,
        "channels": chans,
        "attachments": attachments,
        "metadata": metadata,
        "planners": _planners(stats, fixes, channels),
        "flight": _flight(metadata),
        "recovered": not footer,
        "recovery_error": error if not footer else "",
    }


def _planners(stats, fixes, channels) -> list[dict[str, Any]]:
    out = []
    for name, msgs in stats.items():
        msgs = sorted(msgs, key=lambda m: m["step"])
        done = [m["step"] for m in msgs if m.get("completed")]
        vehicles = {}
        prefix = "/fly/" if name == FLIGHT else f"/plan/{name}/"
        for cid, pts in fixes.items():
            topic = channels[cid].topic
            if topic.startswith(prefix) and topic.endswith("/fix"):
                vid = topic[len(prefix) : -len("/fix")]
                vehicles[vid] = round(_track_length_m(pts), 2)
        out.append(
            {
                "name": name,
                "steps": msgs[-1]["step"],
                "coverage_final": msgs[-1]["covered_fraction"],
                "completion_step": done[0] if done else None,
                "path_length_m": msgs[-1]["path_length_m"],
                "vehicle_path_length_m": vehicles,
                "coverage_curve": [[m["step"], m["covered_fraction"]] for m in msgs],
            }
        )
    return out


def _flight(metadata: list[dict[str, Any]]) -> dict[str, Any] | None:
    """A flight log's outcome (its `uavcover.flight_outcome` metadata), or None."""
    for m in metadata:
        if m["name"] == "uavcover.flight_outcome":
            out: dict[str, Any] = {}
            for k, v in m["data"].items():
                try:
                    out[k] = json.loads(v)
                except ValueError:
                    out[k] = v
            return out
    return None


def _track_length_m(pts: list[tuple[float, float]]) -> float:
    # Haversine on the mean Earth radius: a summary figure (0.3 % scale), not geodesy.
    total = 0.0
    for (la0, lo0), (la1, lo1) in itertools.pairwise(pts):
        p0, p1 = math.radians(la0), math.radians(la1)
        a = (
            math.sin((p1 - p0) / 2) ** 2
            + math.cos(p0) * math.cos(p1) * math.sin(math.radians(lo1 - lo0) / 2) ** 2
        )
        total += 2 * 6_371_008.8 * math.asin(min(1.0, math.sqrt(a)))
    return total


def _time(ns: int) -> str:
    if ns >= 946_684_800 * 10**9:
        dt = datetime.fromtimestamp(ns // 10**9, tz=UTC)
        return dt.strftime("%Y-%m-%dT%H:%M:%S") + f".{ns % 10**9:09d}Z"
    return f"{ns // 10**9}.{ns % 10**9:09d}"


def _duration(s: float) -> str:
    if s >= 60:
        m, sec = divmod(s, 60)
        return f"{int(m)}m{sec:.3f}".rstrip("0").rstrip(".") + "s"
    return f"{s:.3f}".rstrip("0").rstrip(".") + "s" if s >= 1 else f"{s * 1000:.0f}ms"


def _short(value: str, limit: int = 60) -> str:
    return value if len(value) <= limit else f"{value[: limit - 3]}... ({len(value)} chars)"


def _curve_lines(p: dict[str, Any]) -> list[str]:
    curve = p["coverage_curve"]
    marks = [curve[int(i * (len(curve) - 1) / 4)] for i in range(5)] if curve else []
    return [
        "\t  coverage: " + "  ".join(f"{st}s:{c:.2f}" for st, c in marks),
        "\t  paths: "
        + ", ".join(f"{v} {m / 1000:.2f} km" for v, m in p["vehicle_path_length_m"].items()),
    ]


def format_summary(s: dict[str, Any]) -> str:
    """The summary as `mcap info`-style text, plus the mission outcome."""
    lines = [
        f"library:     {s['library']}",
        f"profile:     {s['profile']}",
        f"messages:    {s['messages']}",
        f"duration:    {_duration(s['duration_s'])}",
        f"start:       {_time(s['start_ns'])}",
        f"end:         {_time(s['end_ns'])}",
        "channels:",
    ]
    width = max((len(c["topic"]) for c in s["channels"]), default=0)
    for c in s["channels"]:
        hz = f"({c['hz_min']:.2f}..{c['hz_max']:.2f}Hz)" if c["hz_min"] is not None else ""
        schema = f"{c['schema']} [{c['schema_encoding']}]" if c["schema"] else "<no schema>"
        lines.append(f"\t({c['id']}) {c['topic']:<{width}}  {c['count']:>6} msgs {hz} : {schema}")
    lines.append(f"attachments: {len(s['attachments'])}")
    for a in s["attachments"]:
        lines.append(f"\t{a['name']} ({a['media_type']}, {a['size']} B)")
    lines.append(f"metadata:    {len(s['metadata'])}")
    for m in s["metadata"]:
        lines.append(
            f"\t{m['name']}: " + ", ".join(f"{k}={_short(v)}" for k, v in m["data"].items())
        )
    if s["planners"]:
        lines.append("mission outcome:")
        for p in s["planners"]:
            done = p["completion_step"] if p["completion_step"] is not None else "not completed"
            if p["name"] == FLIGHT:
                lines.append(
                    f"\tflight: coverage {p['coverage_final']:.3f} after {p['steps']} s, "
                    f"full coverage at {done} s, team distance {p['path_length_m'] / 1000:.2f} km"
                )
                lines.extend(_curve_lines(p))
                continue
            lines.append(
                f"\t{p['name']}: coverage {p['coverage_final']:.3f} after {p['steps']} steps, "
                f"full coverage at step {done}, team path {p['path_length_m'] / 1000:.2f} km"
            )
            curve = p["coverage_curve"]
            marks = [curve[int(i * (len(curve) - 1) / 4)] for i in range(5)] if curve else []
            lines.append("\t  coverage: " + "  ".join(f"{st}:{c:.2f}" for st, c in marks))
            lines.append(
                "\t  paths: "
                + ", ".join(f"{v} {m / 1000:.2f} km" for v, m in p["vehicle_path_length_m"].items())
            )
    f = s.get("flight")
    if f:
        lines.append(
            f"flight:      {f.get('mode')} ({f.get('planner')}), {f.get('end_reason')}; "
            f"completion {f.get('completion_s')} s, flight {f.get('flight_s')} s, "
            f"{len(f.get('losses', []))} lost, {f.get('replans')} re-plans"
        )
        lost_at = {d.get("vehicle"): d.get("at_s") for d in f.get("lost", []) or []}
        for loss in f.get("losses", []):
            at = lost_at.get(str(loss).split(":", 1)[0])
            lines.append(f"\tlost {loss}" + ("" if at is None else f" (at {at} s)"))
        obs = f.get("obstacles") or {}
        if obs.get("scans"):
            first = obs.get("first_s")
            lines.append(
                f"\tobstacles: {obs.get('cells', 0)} cells sensed in the area"
                + ("" if first is None else f", the first at {first} s")
                + f" ({obs.get('echo_points', 0)} echo points from {obs.get('scans')} scans"
                + (f" by {', '.join(obs['sensed_by'])})" if obs.get("sensed_by") else ")")
            )
        dist = f.get("distance_m", {})
        if dist:
            lines.append(
                "\tdistance: " + ", ".join(f"{v} {m / 1000:.2f} km" for v, m in dist.items())
            )
    if s["recovered"]:
        lines.append(
            f"recovered:   no footer (crashed or truncated log); recovered {s['messages']} "
            f"messages, stopped at {s['recovery_error'] or 'end of file'}"
        )
    return "\n".join(lines)
