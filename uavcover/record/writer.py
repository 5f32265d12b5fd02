"""Write an MCAP log of JSON channels with their schemas, flushed often enough to survive a crash.

`LogWriter` registers each topic's schema once, writes JSON messages with integer
nanosecond log times, and flushes the current chunk every `flush_every_s` seconds of wall
time or `flush_every_messages` messages: a crash loses at most what came after the last
flush. Use it as a context manager; the summary and footer are written on exit.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import IO, Any

from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import CompressionType, Writer

from uavcover import __version__
from uavcover.errors import LogError
from uavcover.record.schemas import SCHEMAS


class LogWriter:
    """An MCAP file of JSON channels. Topics are created on first use with a schema name."""

    def __init__(
        self,
        path: str | Path,
        *,
        profile: str = "",
        flush_every_s: float = 1.0,
        flush_every_messages: int = 2000,
        chunk_size: int = 1 << 20,
    ) -> None:
        self.path = Path(path)
        try:
            self._file: IO[bytes] = open(self.path, "wb")  # noqa: SIM115 (closed in close())
        except OSError as err:
            raise LogError(f"{self.path}: cannot write the log ({err.strerror})") from None
        self._w = Writer(self._file, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        self._w.start(profile=profile, library=f"uavcover/{__version__}")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._seq: dict[int, int] = {}
        self._flush_s = flush_every_s
        self._flush_n = flush_every_messages
        self._since_flush = 0
        self._last_flush = time.monotonic()
        self.messages = 0

    def __enter__(self) -> LogWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _channel(self, topic: str, schema_name: str) -> int:
        cid = self._channels.get(topic)
        if cid is not None:
            return cid
        sid = self._schemas.get(schema_name)
        if sid is None:
            schema = SCHEMAS[schema_name]
            sid = self._w.register_schema(
                schema_name, SchemaEncoding.JSONSchema, json.dumps(schema).encode()
            )
            self._schemas[schema_name] = sid
        cid = self._w.register_channel(topic, MessageEncoding.JSON, sid)
        self._channels[topic] = cid
        self._seq[cid] = 0
        return cid

    def write(
        self, topic: str, schema_name: str, message: dict[str, Any], log_time_ns: int
    ) -> None:
        """Append one JSON message to topic (schema_name one of `record.schemas.SCHEMAS`)."""
        cid = self._channel(topic, schema_name)
        data = json.dumps(message, separators=(",", ":")).encode()
        self._w.add_message(
            cid, log_time=log_time_ns, data=data, publish_time=log_time_ns, sequence=self._seq[cid]
        )
        self._seq[cid] += 1
        self.messages += 1
        self._since_flush += 1
        if (
            self._since_flush >= self._flush_n
            or time.monotonic() - self._last_flush > self._flush_s
        ):
            self.flush()

    def metadata(self, name: str, data: dict[str, str]) -> None:
        """A metadata record (string keys and values)."""
        self._w.add_metadata(name, {str(k): str(v) for k, v in data.items()})

    def attach(self, name: str, media_type: str, data: bytes, log_time_ns: int) -> None:
        """An attachment (e.g. the mission.yaml)."""
        self._w.add_attachment(
            create_time=log_time_ns,
            log_time=log_time_ns,
            name=name,
            media_type=media_type,
            data=data,
        )

    def flush(self) -> None:
        """Close the current chunk and push it to the file."""
        self._w.flush()
        self._since_flush = 0
        self._last_flush = time.monotonic()

    def close(self) -> None:
        """Write the summary and footer, and close the file."""
        if self._file.closed:
            return
        try:
            self._w.finish()
        finally:
            self._file.close()
