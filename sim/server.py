"""The UDP side and the Python API: start N vehicles in-process, advance time, stop.

    with Simulator(SimConfig(vehicles=2, lockstep=True, ports=PortPlan.ephemeral())) as sim:
        port = sim.endpoints[0].ports[0]
        sim.advance(5.0)          # lockstep: 5 simulated seconds, now

In real-time mode (`lockstep=False`) `start()` runs a background thread that advances
simulated time at `speedup` times the wall clock and answers packets as they arrive. One
thread serves every vehicle: the benchmark's "one core".
"""

from __future__ import annotations

import contextlib
import selectors
import socket
import threading
import time
from dataclasses import dataclass

from sim.config import SimConfig
from sim.vehicle import Vehicle

__all__ = ["Endpoint", "Simulator"]

_MAX_PEERS = 8  # addresses a link remembers ("answers whoever talks to it")
_MAX_BEHIND_S = 1.0  # wall seconds of backlog after which real-time mode stops catching up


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

    @property
    def url(self) -> str:
        """A pymavlink/MAVProxy URL that reaches the vehicle's first link directly."""
        host = "127.0.0.1" if self.host in ("0.0.0.0", "") else self.host
        return f"udpout:{host}:{self.ports[0]}"

    def describe(self) -> str:
        """One line for the console."""
        links = ", ".join(f"udp {p}" for p in self.ports)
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


class Simulator:
    """N vehicles on UDP. Use as a context manager, or call `start()` and `stop()`."""

    def __init__(self, config: SimConfig) -> None:
        self.config = config
        self.vehicles = [Vehicle(i, config) for i in range(config.vehicles)]
        # simulated time is counted in integer nanoseconds, so that it never drifts
        self.sim_time_ns = 0
        self._dt_ns = round(config.physics_dt_s * 1e9)
        self._links: list[list[_Link]] = []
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
                    self._selector.register(link.sock, selectors.EVENT_READ, (v, link))
                self._links.append(links)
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
        for v, links in zip(self.vehicles, self._links, strict=True):
            remotes = tuple(link.peers[0] for link in links if link.peers)
            out.append(
                Endpoint(
                    v.system_id, tuple(link.port for link in links), remotes, self.config.bind_host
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
        for v, links in zip(self.vehicles, self._links, strict=True):
            if v.outbox:
                out, v.outbox = v.outbox, []
                for link in links:
                    link.send_all(out)

    def _poll(self, timeout_s: float) -> None:
        """Receive and handle whatever has arrived (waiting up to `timeout_s`)."""
        if self._selector is None:
            return
        for key, _ in self._selector.select(timeout_s):
            v, link = key.data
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
