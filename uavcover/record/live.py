"""Serve a log live over the Foxglove WebSocket protocol: a flight as it flies, or a replay.

`LiveServer` is a `LogSink`: handed to a `LogWriter` (`FlightLog(..., sinks=[server])`),
it advertises every channel the log registers, with the same topic, schema name and
JSON schema, and forwards every message with the very bytes written to the MCAP file. So
what Foxglove shows live is what the log holds.

The server is the official Foxglove SDK's (`foxglove-sdk`, Rust under a Python API; it
speaks the `foxglove.sdk.v1` subprotocol). Sending never waits for a client: `log()`
puts the message on each subscribed client's queue (`backlog` messages each) and
returns; a client that reads too slowly loses the oldest messages of its queue, and is
dropped if even its control queue fills. The flight loop never waits on the network.

Over 400 lines on purpose: the sink, the replay pacing and the SDK's quirks (late
subscribers, the closing grace) share one server's state.

A client that connects late has missed the messages published once: the area, no-fly
zones and plans on `/mission/geojson`. The server keeps the last message of each such
"latched" channel (schema `foxglove.GeoJSON`) and sends it again when a client
subscribes to it, stamped with the latest log time sent; those repeats go to the
WebSocket clients only, never to the log.

`replay()` serves a recorded MCAP log (plan or flight) the same way, paced by its log
times at a chosen speed.

The SDK is imported when a server starts, so commands that do not serve never load it.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from uavcover.errors import InputError, LogError

#: Default address of `--live` (Foxglove's own default port).
DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765
#: Schemas whose last message is re-sent to each new subscriber (published once or rarely).
LATCHED_SCHEMAS = frozenset({"foxglove.GeoJSON"})
#: Messages queued per client before the oldest are dropped (the SDK's default is 1024;
#: a flight writes a few hundred a second, mostly /mavlink/raw).
DEFAULT_BACKLOG = 1024


def parse_address(text: str, flag: str = "--live") -> tuple[str, int]:
    """`[HOST:]PORT` -> (host, port); host defaults to 127.0.0.1, `[::1]:PORT` for IPv6.

    Raises InputError naming the flag for anything else (port 0 is allowed: any free
    port, which the server reports).
    """
    raw = text.strip()
    host, sep, port_text = raw.rpartition(":")
    if not sep:
        host, port_text = "", raw
    if host.startswith("[") and host.endswith("]"):
        host = host[1:-1]
    elif ":" in host:
        raise InputError(f"{flag} {text!r}: write an IPv6 host in brackets, e.g. [::1]:8765")
    if not port_text.isdigit() or not 0 <= int(port_text) <= 65535:
        raise InputError(f"{flag} {text!r}: expected [HOST:]PORT with PORT 0 to 65535")
    return host or DEFAULT_HOST, int(port_text)


class _Listener:
    """The SDK's ServerListener: counts subscriptions, re-sends latched messages."""

    def __init__(self, server: LiveServer) -> None:
        self._server = server

    def on_subscribe(self, client: Any, channel: Any) -> None:
        self._server._subscribed(channel.topic)

    def on_unsubscribe(self, client: Any, channel: Any) -> None:
        self._server._unsubscribed()

    # the rest of the SDK's ServerListener protocol: nothing to do (no capabilities asked)
    def on_client_advertise(self, client: Any, channel: Any) -> None:
        return None

    def on_client_unadvertise(self, client: Any, client_channel_id: int) -> None:
        return None

    def on_message_data(self, client: Any, client_channel_id: int, data: bytes) -> None:
        return None

    def on_get_parameters(self, client: Any, param_names: list[str], request_id: Any) -> list:
        return []

    def on_set_parameters(self, client: Any, parameters: list, request_id: Any) -> list:
        return parameters

    def on_parameters_subscribe(self, param_names: list[str]) -> None:
        return None

    def on_parameters_unsubscribe(self, param_names: list[str]) -> None:
        return None

    def on_connection_graph_subscribe(self) -> None:
        return None

    def on_connection_graph_unsubscribe(self) -> None:
        return None

    def on_playback_control_request(self, request: Any) -> None:
        return None


class LiveServer:
    """A Foxglove WebSocket server fed as a `LogSink` (see the module docstring).

    Use it as a context manager, or call `close()`. Thread-safe: the flight log writes
    from the flight loop and the link threads, the SDK calls back from its own.
    """

    def __init__(
        self,
        host: str = DEFAULT_HOST,
        port: int = DEFAULT_PORT,
        *,
        name: str = "uavcover",
        backlog: int = DEFAULT_BACKLOG,
    ) -> None:
        try:
            import foxglove
        except ImportError as err:  # a broken install: the SDK is a core dependency
            raise InputError(f"live view needs the foxglove-sdk package ({err})") from None
        self._fg = foxglove
        self._lock = threading.Lock()
        self._context = foxglove.Context()  # its own: nothing else of the process logs here
        self._channels: dict[str, Any] = {}
        self._schema_names: dict[str, str] = {}
        self._latched: dict[str, bytes] = {}
        self._now_ns = 0  # the latest log time sent: the clients' clock
        self._subscriptions = 0
        self._first_subscription = threading.Event()
        self.sent = 0
        """Messages handed to the server (each goes to every client subscribed to it)."""
        try:
            self._server = foxglove.start_server(
                name=name,
                host=host,
                port=port,
                context=self._context,
                server_listener=_Listener(self),
                message_backlog_size=backlog,
            )
        except (RuntimeError, OverflowError, ValueError) as err:
            why = str(err).removeprefix("FoxgloveError: ")
            raise InputError(f"live view on {host}:{port}: {why}; choose another address") from None
        self.host = host
        self.port: int = self._server.port
        """The port served (the one chosen when asked for port 0)."""

    @property
    def url(self) -> str:
        """The address to open in Foxglove (Open connection > Foxglove WebSocket)."""
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"ws://{'localhost' if host in ('127.0.0.1', '0.0.0.0') else host}:{self.port}"

    def __enter__(self) -> LiveServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- LogSink ---------------------------------------------------------------------------

    def add_channel(self, topic: str, schema_name: str, schema_data: bytes) -> None:
        """Advertise a JSON channel with its JSON schema (as the log registers it)."""
        self.add_raw_channel(topic, "json", schema_name, "jsonschema", schema_data)

    def add_message(self, topic: str, data: bytes, log_time_ns: int) -> None:
        """Send one message (the log's bytes) to the clients subscribed to topic."""
        channel = self._channels.get(topic)
        if channel is None:
            return
        if self._schema_names[topic] in LATCHED_SCHEMAS:
            with self._lock:
                self._latched[topic] = data
        self._now_ns = max(self._now_ns, log_time_ns)
        channel.log(data, log_time=log_time_ns)
        self.sent += 1

    # -- beyond the writer's channels (replay) ---------------------------------------------

    def add_raw_channel(
        self,
        topic: str,
        message_encoding: str,
        schema_name: str,
        schema_encoding: str,
        schema_data: bytes,
    ) -> None:
        """Advertise a channel of any encoding (a replayed log's channel as recorded)."""
        with self._lock:
            if topic in self._channels:
                return
            schema = (
                self._fg.Schema(name=schema_name, encoding=schema_encoding, data=schema_data)
                if schema_name
                else None
            )
            self._channels[topic] = self._fg.Channel(
                topic, schema=schema, message_encoding=message_encoding, context=self._context
            )
            self._schema_names[topic] = schema_name

    def topics(self) -> list[str]:
        """The topics advertised so far."""
        with self._lock:
            return list(self._channels)

    @property
    def subscriptions(self) -> int:
        """Client subscriptions open now (one per client and channel)."""
        return self._subscriptions

    def wait_for_subscriber(self, timeout_s: float | None = None) -> bool:
        """Block until some client has subscribed to some channel (True), or timeout."""
        return self._first_subscription.wait(timeout_s)

    def reset_clients(self) -> None:
        """Tell every client to drop what it has (a new session), e.g. before a replay loop."""
        with self._lock:
            self._latched.clear()
        self._server.clear_session()

    def close(self, linger_s: float = 1.0) -> None:
        """Stop serving (clients are disconnected). With a client subscribed, wait linger_s
        first: stopping drops what is still queued, such as a flight's last lines."""
        server, self._server = getattr(self, "_server", None), None
        if server is not None:
            if self._subscriptions > 0 and linger_s > 0:
                time.sleep(linger_s)
            server.stop()
            for channel in self._channels.values():
                channel.close()

    # -- listener callbacks (the SDK's thread) ---------------------------------------------

    def _subscribed(self, topic: str) -> None:
        with self._lock:
            self._subscriptions += 1
            latched = self._latched.get(topic)
            channel = self._channels.get(topic)
        self._first_subscription.set()
        if latched is not None and channel is not None:
            # repeats the last message to every subscriber of the channel: harmless for a
            # state such as the mission's GeoJSON, and only ever to the WebSocket clients;
            # stamped with the clients' current time, so that a live timeline (the latest
            # time received) never steps back
            channel.log(latched, log_time=self._now_ns)

    def _unsubscribed(self) -> None:
        with self._lock:
            self._subscriptions = max(0, self._subscriptions - 1)


# -- replay ------------------------------------------------------------------------------


@dataclass
class ReplayResult:
    """What a replay served."""

    messages: int = 0
    loops: int = 0
    log_span_s: float = 0.0
    wall_s: float = 0.0
    per_topic: dict[str, int] = field(default_factory=dict)


@dataclass(frozen=True)
class LoggedChannel:
    """One channel of a recorded log, as recorded."""

    topic: str
    message_encoding: str
    schema_name: str
    schema_encoding: str
    schema_data: bytes


@dataclass(frozen=True)
class RecordedLog:
    """A log opened for replay: its channels, its messages in log-time order, its span."""

    path: Path
    channels: list[LoggedChannel]
    messages: Callable[[], Iterator[tuple[str, bytes, int]]]
    """A fresh iterator over (topic, data, log_time) on each call."""
    span_s: float


def open_log(path: str | Path) -> RecordedLog:
    """Open an MCAP log for replay (LogError if it cannot be read or has no channels).

    A finished log is read through its index (chunk by chunk); a crashed one (no
    summary) is scanned once, as `inspect` recovers it, and sorted in memory.
    """
    path = Path(path)
    from mcap.exceptions import McapError
    from mcap.reader import make_reader
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    def described(ch: Any, schema: Any) -> LoggedChannel:
        return LoggedChannel(
            ch.topic,
            ch.message_encoding,
            schema.name if schema else "",
            schema.encoding if schema else "",
            bytes(schema.data) if schema else b"",
        )

    try:
        f = open(path, "rb")  # noqa: SIM115 (closed below)
    except OSError as err:
        raise LogError(f"{path}: cannot open the log ({err.strerror})") from None
    with f:
        try:
            summary = make_reader(f).get_summary()
        except (McapError, ValueError, EOFError, OSError):
            summary = None
    if summary is not None and summary.channels:
        channels = {
            cid: described(ch, summary.schemas.get(ch.schema_id))
            for cid, ch in sorted(summary.channels.items())
        }

        def indexed() -> Iterator[tuple[str, bytes, int]]:
            with open(path, "rb") as g:
                for _, ch, msg in make_reader(g).iter_messages(log_time_order=True):
                    yield ch.topic, msg.data, msg.log_time

        stats = summary.statistics
        span = (stats.message_end_time - stats.message_start_time) / 1e9 if stats else 0.0
        return RecordedLog(path, list(channels.values()), indexed, span)
    schemas: dict[int, Any] = {}
    raw: dict[int, Any] = {}
    found: dict[int, LoggedChannel] = {}
    messages: list[tuple[int, int, bytes]] = []
    with open(path, "rb") as g:
        try:
            for rec in StreamReader(g, emit_chunks=False).records:
                if isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    raw[rec.id] = rec
                    found[rec.id] = described(rec, schemas.get(rec.schema_id))
                elif isinstance(rec, Message) and rec.channel_id in found:
                    messages.append((rec.log_time, rec.channel_id, rec.data))
        except (McapError, EOFError, ValueError, OSError) as err:
            if not found:
                raise LogError(f"{path}: not an MCAP log, or nothing readable ({err})") from None
    if not found:
        raise LogError(f"{path}: the log has no channels to serve")
    messages.sort(key=lambda m: m[0])  # stable: equal times keep the file's order

    def scanned() -> Iterator[tuple[str, bytes, int]]:
        for t, cid, data in messages:
            yield found[cid].topic, data, t

    span = (messages[-1][0] - messages[0][0]) / 1e9 if messages else 0.0
    return RecordedLog(path, list(found.values()), scanned, span)


def replay(
    log: str | Path | RecordedLog,
    server: LiveServer,
    *,
    speed: float = 1.0,
    loop: bool = False,
    wait_s: float | None = 0.0,
    stop: threading.Event | None = None,
    on_progress: Callable[[float, float], None] | None = None,
) -> ReplayResult:
    """Serve the log (a path, or one `open_log` opened) on server, paced by its log times
    divided by speed.

    Every channel is advertised first. Playback starts once a client has subscribed
    (plus a second, for the rest of its subscriptions to arrive), or after wait_s
    seconds: None waits for a client however long, 0 plays at once (a client that
    connects later sees the rest). With loop, it starts over (clients are told to reset)
    until stop is set. on_progress(log_s, span_s) about twice a second.
    """
    if not speed > 0:
        raise InputError(f"--speed {speed}: must be greater than 0")
    recorded = log if isinstance(log, RecordedLog) else open_log(log)
    channels, messages, span = recorded.channels, recorded.messages, recorded.span_s
    for ch in channels:
        server.add_raw_channel(
            ch.topic, ch.message_encoding, ch.schema_name, ch.schema_encoding, ch.schema_data
        )
    stop = stop or threading.Event()
    if (wait_s is None or wait_s > 0) and server.wait_for_subscriber(wait_s):
        stop.wait(1.0)
    result = ReplayResult(per_topic={ch.topic: 0 for ch in channels})
    wall0 = time.monotonic()
    while not stop.is_set():
        if result.loops:
            server.reset_clients()
        start_wall = time.monotonic()
        first = last = None
        shown = 0.0
        for topic, data, t in messages():
            if first is None:
                first = t
            last = t
            due = start_wall + (t - first) / 1e9 / speed
            delay = due - time.monotonic()
            if delay > 0 and stop.wait(delay):
                break
            server.add_message(topic, data, t)
            result.messages += 1
            result.per_topic[topic] += 1
            if on_progress is not None and time.monotonic() - shown >= 0.5:
                shown = time.monotonic()
                on_progress((t - first) / 1e9, span)
        result.loops += 1
        result.log_span_s = span if first is None or last is None else (last - first) / 1e9
        if not loop:
            break
    result.wall_s = time.monotonic() - wall0
    return result
