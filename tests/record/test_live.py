"""Live view over the Foxglove WebSocket protocol, with an independent client (`websockets`).

A reactive flight on the simulator is served live: a reading client gets serverInfo, the
fix topics advertised, and on subscribing the very messages the MCAP log holds; a client
that never reads does not slow the flight (decision latency and monitor ticks against a
flight without live view). A server with a stalled client drops that client's frames
and never blocks the sender. `replay` serves every channel of a plan log and a flight log.
All on 127.0.0.1, ephemeral ports.
"""

from __future__ import annotations

import asyncio
import json
import socket
import statistics
import threading
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import websockets
from mcap.reader import make_reader

from uavcover.errors import InputError
from uavcover.record.live import LiveServer, parse_address, replay

TINY = Path(__file__).resolve().parents[1] / "fly" / "tiny.yaml"
SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
#: binary opcode of a server's message data (both subprotocols)
MESSAGE_DATA = 1


def _mcap_messages(path: Path) -> dict[str, list[tuple[int, bytes]]]:
    out: dict[str, list[tuple[int, bytes]]] = defaultdict(list)
    with open(path, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages():
            out[channel.topic].append((message.log_time, bytes(message.data)))
    return out


def _mcap_channels(path: Path) -> dict[str, tuple[str, str, str]]:
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    return {
        ch.topic: (
            ch.message_encoding,
            summary.schemas[ch.schema_id].name,
            summary.schemas[ch.schema_id].encoding,
        )
        for ch in summary.channels.values()
    }


class Client:
    """A Foxglove WebSocket client: subscribes to every channel advertised (but skip)."""

    def __init__(self, port: int, skip: Callable[[str], bool] = lambda topic: False) -> None:
        self.port, self.skip = port, skip
        self.server_info: dict[str, Any] = {}
        self.channels: dict[int, dict[str, Any]] = {}
        self.advertised: dict[int, str] = {}  # every channel, subscribed or skipped
        self.received: dict[str, list[tuple[int, bytes]]] = defaultdict(list)
        self.subprotocol = ""

    async def run(self, stop: threading.Event, connected: threading.Event | None = None) -> None:
        async with websockets.connect(
            f"ws://127.0.0.1:{self.port}", subprotocols=SUBPROTOCOLS, max_size=None,
            open_timeout=5,
        ) as ws:  # fmt: skip
            self.subprotocol = ws.subprotocol or ""
            self.server_info = json.loads(await asyncio.wait_for(ws.recv(), 5))
            if connected is not None:
                connected.set()
            while not stop.is_set():
                try:
                    frame = await asyncio.wait_for(ws.recv(), 0.1)
                except TimeoutError:
                    continue
                except websockets.ConnectionClosed:
                    return
                await self._handle(ws, frame)
            # what is already on its way
            while True:
                try:
                    await self._handle(ws, await asyncio.wait_for(ws.recv(), 0.3))
                except (TimeoutError, websockets.ConnectionClosed):
                    return

    async def _subscribe(self, ws: Any, ids: list[int]) -> None:
        if ids:
            subs = [{"id": i, "channelId": i} for i in ids]
            await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    async def _handle(self, ws: Any, frame: str | bytes) -> None:
        if isinstance(frame, str):
            msg = json.loads(frame)
            if msg["op"] == "advertise":
                self.advertised.update({c["id"]: c["topic"] for c in msg["channels"]})
                new = [c for c in msg["channels"] if not self.skip(c["topic"])]
                self.channels.update({c["id"]: c for c in new})
                await self._subscribe(ws, [c["id"] for c in new])
            elif msg["op"] == "status" and msg["message"].startswith("Unknown channel ID: "):
                # foxglove-sdk 0.30.3 can refuse a subscription sent back right after the
                # channel's advertise (loopback is that fast): ask again, as a client would
                await asyncio.sleep(0.02)
                await self._subscribe(ws, [int(msg["message"].rsplit(" ", 1)[1])])
        elif frame[0] == MESSAGE_DATA:
            sub = int.from_bytes(frame[1:5], "little")
            t = int.from_bytes(frame[5:13], "little")
            self.received[self.channels[sub]["topic"]].append((t, bytes(frame[13:])))


def _stalled_socket(port: int) -> socket.socket:
    """A connected TCP socket with a tiny receive buffer: the client that never reads."""
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 2048)
    s.connect(("127.0.0.1", port))
    return s


async def _stall(port: int, subscribe_to: Callable[[], list[int]], stop: threading.Event) -> int:
    """Connect, subscribe to every channel id subscribe_to() gives as it grows, never read
    past the handshake; return how many messages arrived when finally read."""
    async with websockets.connect(
        f"ws://127.0.0.1:{port}", subprotocols=SUBPROTOCOLS, sock=_stalled_socket(port),
        max_queue=1, max_size=None, open_timeout=5,
    ) as ws:  # fmt: skip
        subscribed: set[int] = set()
        while not stop.is_set():
            new = [i for i in subscribe_to() if i not in subscribed]
            if new:
                subs = [{"id": i, "channelId": i} for i in new]
                await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                subscribed.update(new)
            await asyncio.sleep(0.05)
        n = 0
        with_data = True
        while with_data:
            try:
                frame = await asyncio.wait_for(ws.recv(), 0.5)
                n += isinstance(frame, bytes) and frame[0] == MESSAGE_DATA
            except (TimeoutError, websockets.ConnectionClosed):
                with_data = False
        return n


def _flight(
    out: Path,
    live: LiveServer | None,
    timing: dict[str, list[float]],
    mission_file: Path = TINY,
    planner: str = "frontier",
) -> Any:
    """A reactive flight on the simulator at 20x; timing gets the wall time of every
    decision (the mode's tick when it gave a vehicle a new target: env, planner, targets
    sent) and every monitor tick's start."""
    from sim import Simulator
    from sim.launch import flight_sim_config
    from uavcover.link.fly import FlyOptions, ReactiveFlight, make_flight
    from uavcover.mission import load_mission

    mission = load_mission(mission_file)
    config = flight_sim_config(
        len(mission.team), mission.home[0], mission.home[1], 20.0,
        mission.wind_speed_m_s, mission.wind_from_deg, mission.turbulence,
    )  # fmt: skip
    options = FlyOptions(
        mode="reactive", planner=planner, land_timeout_s=60.0,
        sinks=(live,) if live is not None else (),
    )  # fmt: skip
    original = ReactiveFlight.on_active

    def timed(self: Any, alive: Any, newly_lost: Any) -> Any:
        before = self._decide_at
        t0 = time.perf_counter()
        out = original(self, alive, newly_lost)
        if self._decide_at != before:  # a decision was taken this tick
            timing["decision"].append(time.perf_counter() - t0)
        return out

    with Simulator(config) as simulator, pytest.MonkeyPatch.context() as mp:
        mp.setattr(ReactiveFlight, "on_active", timed)
        flight = make_flight(
            mission, [e.url for e in simulator.endpoints], out, options,
            on_tick=lambda s: timing["tick"].append(time.perf_counter()),
        )  # fmt: skip
        return flight.run()


def _stats(timing: dict[str, list[float]]) -> dict[str, float]:
    d = sorted(timing["decision"])
    ticks = sorted(b - a for a, b in zip(timing["tick"], timing["tick"][1:], strict=False))
    return {
        "decisions": len(d),
        "decision_p50_ms": statistics.median(d) * 1e3,
        "decision_p95_ms": d[int(0.95 * (len(d) - 1))] * 1e3,
        "decision_max_ms": d[-1] * 1e3,
        "tick_p50_ms": statistics.median(ticks) * 1e3,
        "tick_p99_ms": ticks[int(0.99 * (len(ticks) - 1))] * 1e3,
    }


def _flights(base: Path, mission_file: Path = TINY, planner: str = "frontier") -> dict[str, Any]:
    """The same flight without live view, then served to a reading and a stalled client."""
    timing_off: dict[str, list[float]] = defaultdict(list)
    off = _flight(base / "off", None, timing_off, mission_file, planner)

    timing_on: dict[str, list[float]] = defaultdict(list)
    server = LiveServer("127.0.0.1", 0)
    reader = Client(server.port, skip=lambda topic: topic == "/mavlink/raw")
    stop, connected = threading.Event(), threading.Event()
    holder: dict[str, Any] = {}

    def fly_when_connected() -> None:
        connected.wait(10)
        try:
            holder["result"] = _flight(base / "on", server, timing_on, mission_file, planner)
        finally:
            stop.set()

    async def clients() -> int:
        reading = asyncio.create_task(reader.run(stop, connected))
        stalled = asyncio.create_task(_stall(server.port, lambda: list(reader.advertised), stop))
        await reading
        return await stalled

    worker = threading.Thread(target=fly_when_connected)
    worker.start()
    try:
        stalled_received = asyncio.run(clients())
    finally:
        worker.join(120)
        server.close()
    return {
        "off": off,
        "on": holder["result"],
        "reader": reader,
        "stalled_received": stalled_received,
        "sent": server.sent,
        "stats_off": _stats(timing_off),
        "stats_on": _stats(timing_on),
    }


@pytest.fixture(scope="module")
def flights(tmp_path_factory) -> dict[str, Any]:
    return _flights(tmp_path_factory.mktemp("live"))


def test_a_client_gets_server_info_the_fix_topics_and_the_logged_messages(flights):
    reader: Client = flights["reader"]
    assert reader.subprotocol in SUBPROTOCOLS
    assert reader.server_info["op"] == "serverInfo" and reader.server_info["name"] == "uavcover"
    on = flights["on"]
    assert on.completed, on.outcome()
    logged = _mcap_messages(on.log_path)
    channels = _mcap_channels(on.log_path)
    advertised = {c["topic"]: c for c in reader.channels.values()}
    for fix in ("/fly/a/fix", "/fly/b/fix"):
        c = advertised[fix]
        assert (c["encoding"], c["schemaName"], c["schemaEncoding"]) == channels[fix]
        # the schema served is the one logged
        with open(on.log_path, "rb") as f:
            summary = make_reader(f).get_summary()
        (ch,) = [ch for ch in summary.channels.values() if ch.topic == fix]
        assert json.loads(c["schema"]) == json.loads(summary.schemas[ch.schema_id].data)
    for topic in ("/fly/a/fix", "/fly/b/fix", "/fly/stats", "/fly/coverage", "/log"):
        got = reader.received[topic]
        assert len(got) >= 3, (topic, len(got))
        want = dict(logged[topic])
        for t, data in got:
            assert data == want[t], topic  # byte for byte, at the logged time
            assert json.loads(data) == json.loads(want[t])
        assert [t for t, _ in got] == sorted(t for t, _ in got)
    # a reading client on loopback loses nothing of what it subscribed to early
    assert len(reader.received["/fly/a/fix"]) >= 0.9 * len(logged["/fly/a/fix"])
    # the area (published before the client subscribed) comes again on subscribing
    geo = reader.received["/mission/geojson"]
    assert geo and geo[0][1] == logged["/mission/geojson"][0][1]


def test_a_client_that_never_reads_does_not_slow_the_flight(flights):
    off, on = flights["stats_off"], flights["stats_on"]
    print(f"\nwithout live: {off}\nwith a reading and a stalled client: {on}")
    print(f"stalled client: {flights['stalled_received']} of {flights['sent']} messages")
    assert flights["on"].completed and flights["off"].completed
    assert on["decisions"] >= 10 and off["decisions"] >= 10
    # generous bounds: a shared 2-core machine; a blocked send would cost seconds
    assert on["decision_p95_ms"] <= 3 * off["decision_p95_ms"] + 10
    assert on["decision_max_ms"] < 500
    assert on["tick_p99_ms"] <= 2 * off["tick_p99_ms"] + 20
    # the stalled client got at most what fitted its queue and the socket buffers
    assert flights["stalled_received"] < flights["sent"]


# A client in its own process, as Foxglove is: "read" subscribes to every channel but the
# raw MAVLink (what the layout's panels ask for) and reads all; "stall" subscribes to every
# channel advertised by the time the first fix is, then never reads. Both run until their
# stdin closes, then print how many messages they got.
_CLIENT = """
import asyncio, json, socket, sys, threading
import websockets
port, mode = int(sys.argv[1]), sys.argv[2]
done = threading.Event()
threading.Thread(target=lambda: (sys.stdin.read(), done.set()), daemon=True).start()
async def main():
    sock = socket.socket()
    if mode == "stall":
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 2048)
    sock.connect(("127.0.0.1", port))
    async with websockets.connect(f"ws://127.0.0.1:{port}", sock=sock, max_size=None,
            subprotocols=["foxglove.sdk.v1", "foxglove.websocket.v1"], max_queue=1) as ws:
        print("ready", flush=True)
        n, stalled = 0, False
        while not done.is_set():
            if stalled:
                await asyncio.sleep(0.05)
                continue
            try:
                frame = await asyncio.wait_for(ws.recv(), 0.1)
            except TimeoutError:
                continue
            if isinstance(frame, bytes):
                n += 1
                continue
            msg = json.loads(frame)
            if msg["op"] != "advertise":
                continue
            subs = [{"id": c["id"], "channelId": c["id"]} for c in msg["channels"]
                    if mode == "stall" or c["topic"] != "/mavlink/raw"]
            await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
            stalled = mode == "stall" and any(c["topic"].endswith("/fix") for c in msg["channels"])
        print(json.dumps({"received": n}), flush=True)
asyncio.run(main())
"""


def _with_client(port: int, mode: str, fly: Callable[[], Any]) -> tuple[Any, int]:
    import subprocess
    import sys

    proc = subprocess.Popen(
        [sys.executable, "-c", _CLIENT, str(port), mode],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        assert proc.stdout is not None and proc.stdout.readline().strip() == "ready"
        result = fly()
        out, _ = proc.communicate("", timeout=30)
    finally:
        proc.kill()
    return result, json.loads(out.strip().splitlines()[-1])["received"]


@pytest.mark.slow
def test_decision_latency_on_the_example_mission(tmp_path):
    """docs/fly.md's figures: reactive EMAC on missions/example.yaml at 20x, without live
    view, served with no client, to a stalled client and to a reading client, each client
    in its own process (`pytest -m slow tests/record -k latency -s`)."""
    example = Path(__file__).resolve().parents[2] / "missions" / "example.yaml"
    cases = [
        ("no --live", False, None),
        ("--live, no client", True, None),
        ("--live, a stalled client", True, "stall"),
        ("--live, a reading client", True, "read"),
    ]
    rows = []
    for i, (case, live, client) in enumerate(cases):
        timing: dict[str, list[float]] = defaultdict(list)
        received = 0
        with LiveServer("127.0.0.1", 0) as server:
            sink = server if live else None

            def run(out: Path = tmp_path / str(i), sink: Any = sink, timing: Any = timing) -> Any:
                return _flight(out, sink, timing, example, "emac")

            if client is None:
                result = run()
            else:
                result, received = _with_client(server.port, client, run)
        assert result.completed, (case, result.outcome())
        logged = _mcap_messages(result.log_path)
        offered = sum(len(v) for t, v in logged.items() if client == "stall" or t != "/mavlink/raw")
        rows.append((case, _stats(timing), result.completion_s, received, offered if client else 0))
    print()
    for case, st, done, received, offered in rows:
        print(
            f"| {case} | {st['decision_p50_ms']:.1f} | {st['decision_p95_ms']:.1f} | "
            f"{st['decision_max_ms']:.1f} | {st['tick_p50_ms']:.1f} | {st['tick_p99_ms']:.1f} | "
            f"{done:.1f} | {f'{received} of {offered}' if offered else '-'} |"
        )
    base = rows[0][1]["decision_p95_ms"]
    assert all(st["decision_p95_ms"] <= 3 * base + 10 for _, st, *_ in rows)


async def _stalled_and_counted(port: int, go: threading.Event) -> int:
    async with websockets.connect(
        f"ws://127.0.0.1:{port}", subprotocols=SUBPROTOCOLS, sock=_stalled_socket(port),
        max_queue=1, max_size=None, open_timeout=5,
    ) as ws:  # fmt: skip
        assert json.loads(await ws.recv())["op"] == "serverInfo"
        advertise = json.loads(await ws.recv())
        subs = [{"id": c["id"], "channelId": c["id"]} for c in advertise["channels"]]
        await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
        await asyncio.sleep(0.5)
        go.set()
        while go.is_set():  # the sender runs; this client reads nothing
            await asyncio.sleep(0.05)
        n = 0
        while True:
            try:
                frame = await asyncio.wait_for(ws.recv(), 0.5)
            except (TimeoutError, websockets.ConnectionClosed):
                return n
            n += isinstance(frame, bytes) and frame[0] == MESSAGE_DATA


def test_a_stalled_client_loses_frames_and_never_blocks_the_sender():
    server = LiveServer("127.0.0.1", 0, backlog=32)
    try:
        server.add_channel("/big", "uavcover.Blob", b'{"type": "object"}')
        go = threading.Event()
        payload = json.dumps({"data": "x" * 20_000}).encode()
        worst: list[float] = []

        def send() -> None:
            go.wait(10)
            for i in range(5000):  # 100 MB: far more than any socket buffer
                t0 = time.perf_counter()
                server.add_message("/big", payload, i)
                worst.append(time.perf_counter() - t0)
            go.clear()

        sender = threading.Thread(target=send)
        sender.start()
        received = asyncio.run(_stalled_and_counted(server.port, go))
        sender.join(30)
        assert server.subscriptions in (0, 1)
    finally:
        server.close()
    assert len(worst) == 5000
    assert max(worst) < 0.05 and sum(worst) < 5.0, (max(worst), sum(worst))
    assert received < 5000, received  # the oldest were dropped, not queued without bound


@pytest.fixture(scope="module")
def plan_log(tmp_path_factory) -> Path:
    from uavcover.mission import load_mission
    from uavcover.mission.plan import plan_mission

    out = tmp_path_factory.mktemp("plan") / "out"
    plan_mission(load_mission(TINY), out, planners=["lawnmower", "frontier"])
    return out / "plan.mcap"


def _replayed(path: Path, speed: float) -> tuple[Client, Any]:
    server = LiveServer("127.0.0.1", 0, backlog=1_000_000)  # a reading client loses nothing
    client = Client(server.port)
    stop = threading.Event()
    box: dict[str, Any] = {}

    def serve() -> None:
        try:
            box["result"] = replay(path, server, speed=speed, wait_s=10)
        finally:
            stop.set()

    worker = threading.Thread(target=serve)
    worker.start()
    try:
        asyncio.run(client.run(stop))
    finally:
        worker.join(60)
        server.close()
    return client, box["result"]


@pytest.mark.parametrize("which", ["plan", "flight"])
def test_replay_serves_every_channel_of_a_log(which, plan_log, flights):
    path = plan_log if which == "plan" else flights["off"].log_path
    logged = _mcap_messages(path)
    channels = _mcap_channels(path)
    t0 = time.monotonic()
    client, result = _replayed(path, speed=500.0 if which == "plan" else 50.0)
    assert time.monotonic() - t0 < 30
    advertised = {c["topic"]: c for c in client.channels.values()}
    assert set(advertised) == set(channels)
    for topic, (encoding, schema_name, schema_encoding) in channels.items():
        c = advertised[topic]
        assert (c["encoding"], c["schemaName"], c["schemaEncoding"]) == (
            encoding, schema_name, schema_encoding,
        )  # fmt: skip
        assert sorted(client.received[topic]) == sorted(logged[topic]), topic
    assert result.messages == sum(len(v) for v in logged.values())
    span = (max(t for v in logged.values() for t, _ in v) - min(
        t for v in logged.values() for t, _ in v)) / 1e9  # fmt: skip
    assert result.log_span_s == pytest.approx(span)


def test_replay_paces_by_log_time(plan_log):
    server = LiveServer("127.0.0.1", 0)
    try:
        t0 = time.monotonic()
        result = replay(plan_log, server, speed=200.0)
        wall = time.monotonic() - t0
    finally:
        server.close()
    assert result.log_span_s > 20  # the plan's steps, seconds apart
    assert wall == pytest.approx(result.log_span_s / 200.0, abs=0.5)


@pytest.mark.parametrize(
    ("text", "address"),
    [("8765", ("127.0.0.1", 8765)), ("0.0.0.0:9000", ("0.0.0.0", 9000)),
     ("localhost:0", ("localhost", 0)), ("[::1]:8765", ("::1", 8765)),
     (":8765", ("127.0.0.1", 8765))],
)  # fmt: skip
def test_parse_address(text, address):
    assert parse_address(text) == address


@pytest.mark.parametrize("text", ["", "abc", "host:", "1.2.3.4:70000", "::1:8765", "-1"])
def test_parse_address_refuses(text):
    with pytest.raises(InputError, match="--live"):
        parse_address(text)


def test_a_port_in_use_is_a_one_line_input_error():
    with (
        LiveServer("127.0.0.1", 0) as first,
        pytest.raises(InputError, match=rf"127\.0\.0\.1:{first.port}: .*; choose another"),
    ):
        LiveServer("127.0.0.1", first.port)


def test_replay_refuses_a_bad_speed_and_a_non_log(tmp_path, plan_log):
    from uavcover.errors import LogError

    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all")
    with LiveServer("127.0.0.1", 0) as server:
        with pytest.raises(InputError, match="--speed"):
            replay(plan_log, server, speed=0)
        with pytest.raises(LogError, match=r"junk\.mcap"):
            replay(junk, server)
        with pytest.raises(LogError, match=r"missing\.mcap"):
            replay(tmp_path / "missing.mcap", server)


async def _watch_cli(port: int, want: str, proc: Any) -> Client:
    """Subscribe to everything a CLI's server advertises until the process exits."""
    client = Client(port)
    stop = threading.Event()
    watcher = threading.Thread(target=lambda: (proc.wait(120), stop.set()))
    watcher.start()
    await client.run(stop)
    watcher.join()
    assert any(t == want for t in client.advertised.values()), client.advertised
    return client


def _cli(*args: str) -> Any:
    import subprocess
    import sys

    return subprocess.Popen(
        [sys.executable, "-m", "uavcover.cli", *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip


def _served_port(proc: Any, prefix: str) -> int:
    """The port a command says it serves on, from its stderr line `prefix ... ws://HOST:PORT`."""
    import re

    for line in proc.stderr:
        if line.startswith(prefix):
            return int(re.search(r"ws://[^ ]+:(\d+)", line).group(1))
    raise AssertionError(f"no {prefix!r} line: {proc.communicate()}")


def test_cli_fly_live_serves_the_flight(tmp_path):
    proc = _cli(
        "fly", str(TINY), "--sim", "--speedup", "20", "--mode", "reactive", "--planner",
        "frontier", "--time-limit", "40", "--live", "127.0.0.1:0", "--json",
        "--out", str(tmp_path / "run"),
    )  # fmt: skip
    try:
        port = _served_port(proc, "live: ")
        client = asyncio.run(_watch_cli(port, "/fly/a/fix", proc))
        out = proc.stdout.read()
    finally:
        proc.kill()
    assert proc.returncode == 0, out
    logged = _mcap_messages(tmp_path / "run" / "flight.mcap")
    got = client.received["/fly/a/fix"]
    assert got and set(got) <= set(logged["/fly/a/fix"])
    assert (tmp_path / "run" / "layout.json").is_file()


def test_cli_replay_serves_a_log(plan_log):
    proc = _cli("replay", str(plan_log), "--live", "127.0.0.1:0", "--speed", "500")
    try:
        port = _served_port(proc, "serving ")
        client = asyncio.run(_watch_cli(port, "/plan/lawnmower/stats", proc))
        out = proc.stdout.read()
    finally:
        proc.kill()
    assert proc.returncode == 0
    logged = _mcap_messages(plan_log)
    assert sorted(client.received["/plan/lawnmower/stats"]) == sorted(
        logged["/plan/lawnmower/stats"]
    )
    assert out.startswith(f"served {sum(len(v) for v in logged.values())} messages")


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["replay", "LOG", "--speed", "-1"], "--speed"),
        (["replay", "LOG", "--speed", "nan"], "--speed"),
        (["replay", "LOG", "--live", "localhost:99999"], "--live"),
        (["replay", "missing.mcap"], "missing.mcap: no such log file"),
        (["replay", "JUNK"], "not an MCAP log"),
        (["replay", "LOG", "--live", "127.0.0.1:BUSY"], "choose another address"),
        (["fly", str(TINY), "--sim", "--live", "nope"], "--live 'nope'"),
    ],
)
def test_cli_bad_input_is_one_line_and_exit_2(args, message, plan_log, tmp_path):
    from typer.testing import CliRunner

    from uavcover.cli import app

    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"\x89MCAP0\r\n but then nothing valid")
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        swap = {"LOG": str(plan_log), "JUNK": str(junk)}
        args = [swap.get(a, a).replace("BUSY", str(busy.getsockname()[1])) for a in args]
        res = CliRunner().invoke(app, args)
    assert res.exit_code == 2, res.output
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0], lines


def test_a_late_client_gets_the_last_geojson_at_the_current_time():
    async def late(port: int) -> dict[str, list[tuple[int, bytes]]]:
        client = Client(port)
        stop = threading.Event()
        task = asyncio.create_task(client.run(stop))
        for _ in range(100):
            if client.received.get("/mission/geojson"):
                break
            await asyncio.sleep(0.02)
        stop.set()
        await task
        return client.received

    with LiveServer("127.0.0.1", 0) as server:
        server.add_channel("/mission/geojson", "foxglove.GeoJSON", b"{}")
        server.add_channel("/log", "foxglove.Log", b"{}")
        server.add_message("/mission/geojson", b'{"geojson":"old"}', 100)
        server.add_message("/mission/geojson", b'{"geojson":"new"}', 200)
        server.add_message("/log", b'{"message":"later"}', 900)
        received = asyncio.run(late(server.port))
    assert received["/mission/geojson"] == [(900, b'{"geojson":"new"}')]
    assert "/log" not in received  # sent before it subscribed, and not latched


def test_replay_loops_until_stopped(plan_log):
    per_loop = sum(len(v) for v in _mcap_messages(plan_log).values())
    stop = threading.Event()
    with LiveServer("127.0.0.1", 0) as server:
        timer = threading.Timer(1.5, stop.set)
        timer.start()
        result = replay(plan_log, server, speed=2000.0, loop=True, stop=stop)
        timer.cancel()
    assert result.loops >= 2
    assert per_loop * (result.loops - 1) <= result.messages <= per_loop * result.loops
