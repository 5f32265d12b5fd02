"""The UDP (and TCP) side and the Python API: start N vehicles in-process, advance time, stop.

    with Simulator(SimConfig(vehicles=2, lockstep=True, ports=PortPlan.ephemeral())) as sim:
        port = sim.endpoints[0].ports[0]
        sim.advance(5.0)          # lockstep: 5 simulated seconds, now

In real-time mode (`lockstep=False`) `start()` runs a background thread that advances
simulated time at `speedup` times the wall clock and answers packets as they arrive. One
thread serves every vehicle: the benchmark's "one core". (Just over 400 lines: the UDP
and TCP transports share the one loop that serves them.)

With `PortPlan.tcp_base` each vehicle also listens on a TCP port, as ArduPilot SITL does
on tcp:5760: up to 8 clients at once, each gets everything the vehicle sends, and what
each sends is cut into frames (`split_frames`) and handled like a datagram.
"""

from __future__ import annotations

import contextlib
import selectors
import socket
import threading
import time
from dataclasses import dataclass

from sim.config import SimConfig
from sim.mav import split_frames
from sim.vehicle import Vehicle

__all__ = ["Endpoint", "Simulator"]

_MAX_PEERS = 8  # addresses a link remembers ("answers whoever talks to it")
_MAX_BEHIND_S = 1.0  # wall seconds of backlog after which real-time mode stops catching up
_TCP_BACKLOG_BYTES = 1 << 22  # a TCP client that leaves this much unread is disconnected
_TCP_CLIENTS = 8  # connections one vehicle's TCP port serves at once


@dataclass(frozen=True)
class Endpoint:
    """Where one vehicle is reachable."""

    system_id: int
    ports: tuple[int, ...]
    """Bound local UDP ports: (offboard/API link, ground-station link if any)."""
    remotes: tuple[tuple[str, int], ...]
    """Default destinations it sends to before anyone talks to it."""
    host: str = "127.0.0.1"
    """The address the ports are bound on."""
    tcp_port: int | None = None
    """The TCP port it listens on, if any."""

    @property
    def url(self) -> str:
        """A pymavlink/MAVProxy URL that reaches the vehicle's first link directly."""
        return f"udpout:{self._reach_host}:{self.ports[0]}"

    @property
    def tcp_url(self) -> str | None:
        """A pymavlink/MAVProxy URL of its TCP port (`tcp:HOST:PORT`), if it has one."""
        return None if self.tcp_port is None else f"tcp:{self._reach_host}:{self.tcp_port}"

    @property
    def _reach_host(self) -> str:
        return "127.0.0.1" if self.host in ("0.0.0.0", "") else self.host

    def describe(self) -> str:
        """One line for the console."""
        links = ", ".join(
            [f"udp {p}" for p in self.ports] + ([f"tcp {self.tcp_port}"] if self.tcp_port else [])
        )
        sends = ", ".join(f"{h}:{p}" for h, p in self.remotes) or "whoever talks to it"
        return f"vehicle sysid {self.system_id}: listening on {links}; sending to {sends}"


class _Link:
    """One UDP socket of one vehicle and the peers it sends to."""

    def __init__(self, host: str, port: int, default_remote: tuple[str, int] | None) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self.sock.bind((host, port))
        self.sock.setblocking(False)
        self.port = self.sock.getsockname()[1]
        self.peers: list[tuple[str, int]] = [default_remote] if default_remote else []
        self.sent = 0

    def learn(self, addr: tuple[str, int]) -> None:
        if addr not in self.peers:
            self.peers.append(addr)
            del self.peers[:-_MAX_PEERS]

    def send_all(self, bufs: list[bytes]) -> None:
        for peer in self.peers:
            for buf in bufs:
                # nobody listening there (ICMP unreachable), or a full buffer: UDP drops it
                with contextlib.suppress(OSError):
                    self.sock.sendto(buf, peer)
                    self.sent += 1


class _TcpClient:
    """One TCP connection: bytes received but not yet a whole frame, bytes not yet sent."""

    def __init__(self, sock: socket.socket) -> None:
        self.sock = sock
        self.inbuf = bytearray()
        self.outbuf = bytearray()


class _TcpLink:
    """One vehicle's TCP listening socket and the clients connected to it."""

    def __init__(
        self, host: str, port: int, selector: selectors.BaseSelector, owner: Vehicle
    ) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            self.sock.bind((host, port))
            self.sock.listen(_TCP_CLIENTS)
        except OSError:
            self.sock.close()
            raise
        self.sock.setblocking(False)
        self.port = self.sock.getsockname()[1]
        self.clients: list[_TcpClient] = []
        self._selector = selector
        self._owner = owner
        selector.register(self.sock, selectors.EVENT_READ, ("tcp-listen", owner, self))

    def accept(self) -> None:
        """Take every pending connection (beyond `_TCP_CLIENTS` they are closed)."""
        while True:
            try:
                sock, _ = self.sock.accept()
            except OSError:  # none pending (BlockingIOError), or the client already gone
                return
            if len(self.clients) >= _TCP_CLIENTS:
                sock.close()
                continue
            sock.setblocking(False)
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            client = _TcpClient(sock)
            self.clients.append(client)
            self._selector.register(sock, selectors.EVENT_READ, ("tcp", self._owner, self, client))

    def read(self, client: _TcpClient) -> list[bytes]:
        """The complete frames that arrived from `client` ([] if none; it may be dropped)."""
        try:
            data = client.sock.recv(65536)
        except (BlockingIOError, InterruptedError):
            return []
        except OSError:
            data = b""
        if not data:
            self.drop(client)  # the peer closed the connection
            return []
        client.inbuf += data
        return split_frames(client.inbuf)

    def send_all(self, bufs: list[bytes]) -> None:
        for client in list(self.clients):
            client.outbuf += b"".join(bufs)
        self.flush()

    def flush(self) -> None:
        """Hand pending bytes to the kernel; drop a client that stopped reading."""
        for client in list(self.clients):
            if client.outbuf:
                try:
                    sent = client.sock.send(client.outbuf)
                    del client.outbuf[:sent]
                except (BlockingIOError, InterruptedError):
                    pass
                except OSError:
                    self.drop(client)
                    continue
            if len(client.outbuf) > _TCP_BACKLOG_BYTES:
                self.drop(client)

    def drop(self, client: _TcpClient) -> None:
        if client in self.clients:
            self.clients.remove(client)
            with contextlib.suppress(KeyError, ValueError):
                self._selector.unregister(client.sock)
            client.sock.close()

    def close(self) -> None:
        for client in list(self.clients):
            self.drop(client)
        with contextlib.suppress(KeyError, ValueError):
            self._selector.unregister(self.sock)
        self.sock.close()


class Simulator:
    """N vehicles on UDP (and TCP). Use as a context manager, or `start()` and `stop()`."""

    def __init__(self, config: SimConfig) -> None:
        self.config = config
        self.vehicles = [Vehicle(i, config) for i in range(config.vehicles)]
        # simulated time is counted in integer nanoseconds, so that it never drifts
        self.sim_time_ns = 0
        self._dt_ns = round(config.physics_dt_s * 1e9)
        self._links: list[list[_Link]] = []
        self._tcp: list[_TcpLink] = []
        self._selector: selectors.BaseSelector | None = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        # Held while vehicles step or handle packets; hold it to touch vehicles from another
        # thread in real-time mode (`with sim.lock: sim.vehicles[0].arm()`).
        self.lock = threading.Lock()
        self._wall0 = 0.0
        self.steps = 0

    # -- life cycle --------------------------------------------------------------------

    def start(self) -> Simulator:
        """Bind every vehicle's sockets; in real-time mode, start the thread."""
        cfg, plan = self.config, self.config.ports
        self._selector = selectors.DefaultSelector()
        try:
            for i, v in enumerate(self.vehicles):
                links = []
                port = plan.offboard_bind_base + i if plan.offboard_bind_base else 0
                remote = (
                    (cfg.remote_host, plan.offboard_remote_base + i)
                    if plan.offboard_remote_base
                    else None
                )
                links.append(_Link(cfg.bind_host, port, remote))
                if plan.gcs_bind_base is not None:
                    gport = plan.gcs_bind_base + i if plan.gcs_bind_base else 0
                    gremote = (
                        (cfg.remote_host, plan.gcs_remote_port) if plan.gcs_remote_port else None
                    )
                    links.append(_Link(cfg.bind_host, gport, gremote))
                for link in links:
                    self._selector.register(link.sock, selectors.EVENT_READ, ("udp", v, link))
                self._links.append(links)
                if plan.tcp_base is not None:
                    tport = plan.tcp_base + 10 * i if plan.tcp_base else 0
                    self._tcp.append(_TcpLink(cfg.bind_host, tport, self._selector, v))
        except OSError:
            self._close_sockets()
            raise
        self._wall0 = time.monotonic()
        if not cfg.lockstep:
            self._thread = threading.Thread(target=self._run, name="sim", daemon=True)
            self._thread.start()
        return self

    def stop(self) -> None:
        """Stop the thread (if any) and close the sockets."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None
        self._close_sockets()

    def _close_sockets(self) -> None:
        for tcp in self._tcp:
            tcp.close()
        self._tcp = []
        if self._selector is not None:
            self._selector.close()
            self._selector = None
        for links in self._links:
            for link in links:
                link.sock.close()
        self._links = []

    def __enter__(self) -> Simulator:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    @property
    def endpoints(self) -> list[Endpoint]:
        """Where each vehicle listens and sends."""
        out = []
        for i, (v, links) in enumerate(zip(self.vehicles, self._links, strict=True)):
            remotes = tuple(link.peers[0] for link in links if link.peers)
            tcp_port = self._tcp[i].port if self._tcp else None
            out.append(
                Endpoint(
                    v.system_id,
                    tuple(link.port for link in links),
                    remotes,
                    self.config.bind_host,
                    tcp_port,
                )
            )
        return out

    @property
    def sim_time_s(self) -> float:
        """Simulated seconds since start."""
        return self.sim_time_ns * 1e-9

    @property
    def datagrams_sent(self) -> int:
        """Datagrams handed to the kernel so far, all vehicles and links."""
        return sum(link.sent for links in self._links for link in links)

    @property
    def link_time_s(self) -> float:
        """The clock of protocol timers: simulated in lockstep, wall seconds otherwise."""
        if self.config.lockstep:
            return self.sim_time_s
        return time.monotonic() - self._wall0

    def kill(self, index: int) -> None:
        """Fault on demand: vehicle `index` dies now (no heartbeat, no answers)."""
        with self.lock:
            self.vehicles[index].kill()

    # -- time --------------------------------------------------------------------------

    def advance(self, seconds: float) -> None:
        """Lockstep mode: run `seconds` of simulated time now, as fast as possible."""
        if not self.config.lockstep:
            raise RuntimeError("advance() is for lockstep mode; real-time mode runs by itself")
        steps = max(round(seconds / self.config.physics_dt_s), 1)
        for _ in range(steps):
            self._poll(0.0)
            self._step()

    def _step(self) -> None:
        with self.lock:
            dt = self.config.physics_dt_s
            self.sim_time_ns += self._dt_ns
            self.steps += 1
            link_s = self.link_time_s
            for v in self.vehicles:
                v.step(dt, self.sim_time_s, link_s)
            self._flush()

    def _flush(self) -> None:
        for i, (v, links) in enumerate(zip(self.vehicles, self._links, strict=True)):
            if v.outbox:
                out, v.outbox = v.outbox, []
                for link in links:
                    link.send_all(out)
                if self._tcp:
                    self._tcp[i].send_all(out)
            elif self._tcp:
                self._tcp[i].flush()

    def _poll(self, timeout_s: float) -> None:
        """Receive and handle whatever has arrived (waiting up to `timeout_s`)."""
        if self._selector is None:
            return
        for key, _ in self._selector.select(timeout_s):
            kind, v, link = key.data[:3]
            if kind != "udp":
                self._poll_tcp(key.data)
                continue
            for _ in range(256):  # bounded: a flood cannot starve the clock
                try:
                    data, addr = link.sock.recvfrom(65536)
                except (BlockingIOError, InterruptedError):
                    break
                except OSError:
                    continue  # e.g. ECONNREFUSED reported for an earlier send
                if not v.alive:
                    continue
                link.learn(addr)
                with self.lock:
                    v.link_time_s = self.link_time_s
                    v.receive(data)
        with self.lock:
            self._flush()

    def _poll_tcp(self, data: tuple) -> None:
        kind, v, tcp = data[:3]
        if kind == "tcp-listen":
            tcp.accept()
            return
        frames = tcp.read(data[3])
        if not frames or not v.alive:
            return
        with self.lock:
            v.link_time_s = self.link_time_s
            for frame in frames:
                v.receive(frame)

    def _run(self) -> None:
        dt = self.config.physics_dt_s
        speedup = self.config.speedup
        wall0 = time.monotonic()
        sim0 = self.sim_time_s
        while not self._stop.is_set():
            now = time.monotonic()
            target_s = sim0 + (now - wall0) * speedup
            if target_s - self.sim_time_s > _MAX_BEHIND_S * speedup:
                # we cannot keep up: drop the backlog instead of spiralling
                wall0, sim0 = now, self.sim_time_s
                target_s = sim0
            while self.sim_time_s + dt <= target_s and not self._stop.is_set():
                self._step()
                self._poll(0.0)
            next_wall = wall0 + (self.sim_time_s + dt - sim0) / speedup
            self._poll(max(0.0, min(next_wall - time.monotonic(), 0.05)))
