"""Write an MCAP log of JSON channels with their schemas, flushed often enough to survive a crash.

`LogWriter` registers each topic's schema once, writes JSON messages with integer
nanosecond log times, and flushes the current chunk every `flush_every_s` seconds of wall
time or `flush_every_messages` messages: a crash loses at most what came after the last
flush. Use it as a context manager; the summary and footer are written on exit.

Sinks (`LogSink`, e.g. the live WebSocket server of `record.live`) get every channel as
it is registered and every message with the very bytes written to the file, so what is
served is what is logged. A sink must return at once (it is called on the writer's
thread, which is the flight's).
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from pathlib import Path
from typing import IO, Any, Protocol

from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import CompressionType, Writer

from uavcover import __version__
from uavcover.errors import LogError
from uavcover.record.schemas import SCHEMAS


class LogSink(Protocol):
    """Receives what a `LogWriter` writes, as it writes it (must not block)."""

    def add_channel(self, topic: str, schema_name: str, schema_data: bytes) -> None:
        """A new JSON channel with its JSON schema (encoding `jsonschema`)."""

    def add_message(self, topic: str, data: bytes, log_time_ns: int) -> None:
        """One JSON message on a channel announced before."""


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
        sinks: Sequence[LogSink] = (),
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
        self._topics: dict[str, str] = {}
        self._sinks = list(sinks)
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
        schema_data = json.dumps(SCHEMAS[schema_name]).encode()
        sid = self._schemas.get(schema_name)
        if sid is None:
            sid = self._w.register_schema(schema_name, SchemaEncoding.JSONSchema, schema_data)
            self._schemas[schema_name] = sid
        cid = self._w.register_channel(topic, MessageEncoding.JSON, sid)
        self._channels[topic] = cid
        self._topics[topic] = schema_name
        self._seq[cid] = 0
        for sink in self._sinks:
            sink.add_channel(topic, schema_name, schema_data)
        return cid

    def topics(self) -> dict[str, str]:
        """Every topic written so far -> its schema name, in the order they appeared."""
        return dict(self._topics)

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
        for sink in self._sinks:
            sink.add_message(topic, data, log_time_ns)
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

    @property
    def closed(self) -> bool:
        """Whether `close()` has run (nothing more may be written)."""
        return self._file.closed

    def close(self) -> None:
        """Write the summary and footer, and close the file."""
        if self._file.closed:
            return
        try:
            self._w.finish()
        finally:
            self._file.close()
