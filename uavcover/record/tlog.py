"""Export a flight log's raw MAVLink frames as a MAVProxy/QGroundControl `.tlog`.

A .tlog is a concatenation of records: a big-endian uint64 of microseconds since the Unix
epoch, then one MAVLink frame as it went over the wire. Both directions are written, in
log-time order, as MAVProxy does; frames keep their signatures (the key cannot be
recovered from them).
"""

from __future__ import annotations

import base64
import json
import struct
from pathlib import Path

from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader

from uavcover.errors import LogError

RAW_SCHEMA = "uavcover.MavlinkFrame"


def export_tlog(mcap_path: str | Path, tlog_path: str | Path) -> int:
    """Write the raw frames of `mcap_path` to `tlog_path`; returns the number of frames."""
    frames: list[tuple[int, bytes]] = []
    schemas: dict[int, str] = {}
    raw: set[int] = set()
    try:
        with open(mcap_path, "rb") as f:
            try:
                for rec in StreamReader(f, emit_chunks=False).records:
                    if isinstance(rec, Schema):
                        schemas[rec.id] = rec.name
                    elif isinstance(rec, Channel) and schemas.get(rec.schema_id) == RAW_SCHEMA:
                        raw.add(rec.id)
                    elif isinstance(rec, Message) and rec.channel_id in raw:
                        msg = json.loads(rec.data)
                        frames.append((rec.log_time, base64.b64decode(msg["data"])))
            except Exception:  # a crashed log: keep what was recovered
                pass
    except OSError as err:
        raise LogError(f"{mcap_path}: cannot open the log ({err.strerror})") from None
    if not raw:
        raise LogError(f"{mcap_path}: no raw MAVLink channel ({RAW_SCHEMA}); is it a flight log?")
    frames.sort(key=lambda x: x[0])
    try:
        with open(tlog_path, "wb") as out:
            for t_ns, data in frames:
                out.write(struct.pack(">Q", (t_ns // 1000) & ~3) + data)
    except OSError as err:
        raise LogError(f"{tlog_path}: cannot write the tlog ({err.strerror})") from None
    return len(frames)
