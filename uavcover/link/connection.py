"""One MAVLink connection of the ground: `connect(url)`, the ground heartbeat, discovery.

    link = connect("udpout:127.0.0.1:14580")        # or udpin:, tcp:, /dev/ttyUSB0,57600
    link.discover(timeout_s=5)                       # -> {sysid: VehicleState}
    with link.subscribe(lambda m: m.get_type() == "COMMAND_ACK") as sub:
        link.send(link.mav.command_long_encode(...), target=1)
        ack = sub.get(timeout_s=0.5)                 # None on timeout

A reader thread parses everything that arrives, folds it into the per-vehicle telemetry,
hands it to the subscriptions that match, and reports each frame (both directions) to
`on_frame` for the raw log. A heartbeat thread sends the ground's HEARTBEAT at 1 Hz.
Sends are serialized under one lock (sequence numbers, signing timestamps). On a
`udpin:` link several vehicles may share the port: each system's address is remembered,
and what is addressed to one system goes to its address.
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator

from uavcover.errors import LinkError
from uavcover.link.mav import mavlink, mavutil
from uavcover.link.telemetry import VehicleState

M = mavlink

#: The ground's own ids (MAVSDK's: a GCS at 245/190).
GROUND_SYSTEM_ID = 245
GROUND_COMPONENT_ID = 190

FrameCallback = Callable[[str, int, bytes, int], None]
"""on_frame(direction "rx" | "tx", system id of the vehicle (0: broadcast), frame, time ns)."""

_URL_PREFIXES = ("udpin:", "udpout:", "udp:", "tcp:", "tcpin:", "serial:")


class Subscription:
    """Messages matching a predicate, queued from the moment of subscribing."""

    def __init__(self, predicate: Callable[[mavlink.MAVLink_message], bool]) -> None:
        self.predicate = predicate
        self._queue: deque[mavlink.MAVLink_message] = deque()
        self._cond = threading.Condition()

    def _offer(self, msg: mavlink.MAVLink_message) -> None:
        if self.predicate(msg):
            with self._cond:
                self._queue.append(msg)
                self._cond.notify_all()

    def get(self, timeout_s: float) -> mavlink.MAVLink_message | None:
        """The next matching message, or None after `timeout_s` seconds."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while not self._queue:
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                self._cond.wait(left)
            return self._queue.popleft()


class Link:
    """A connection to one or more vehicles; see the module docstring."""

    def __init__(
        self,
        url: str,
        conn: mavutil.mavfile,
        *,
        signing_key: bytes | None,
        on_frame: FrameCallback | None,
        heartbeat_hz: float,
    ) -> None:
        self.url = url
        self._conn = conn
        self.mav: mavlink.MAVLink = conn.mav
        self.on_frame = on_frame
        self.vehicles: dict[int, VehicleState] = {}
        self._subs: list[Subscription] = []
        self._subs_lock = threading.Lock()
        self._send_lock = threading.Lock()
        self._addresses: dict[int, tuple[str, int]] = {}
        self._udpin = url.startswith(("udpin:", "udp:"))
        self._stop = threading.Event()
        self.rejected_signature = 0
        self.signed = signing_key is not None
        if signing_key is not None:
            conn.setup_signing(
                signing_key, sign_outgoing=True, allow_unsigned_callback=_allow_unsigned
            )
        self._reader = threading.Thread(target=self._read_loop, name=f"mav-rx {url}", daemon=True)
        self._reader.start()
        self._heartbeat_s = 1.0 / heartbeat_hz if heartbeat_hz > 0 else None
        self._beater: threading.Thread | None = None
        if self._heartbeat_s is not None:
            self.send_heartbeat()
            self._beater = threading.Thread(target=self._beat, name=f"mav-hb {url}", daemon=True)
            self._beater.start()

    # -- life cycle ----------------------------------------------------------------------

    def close(self) -> None:
        """Stop the threads and close the connection."""
        self._stop.set()
        for t in (self._beater, self._reader):
            if t is not None and t is not threading.current_thread():
                t.join(timeout=2.0)
        with contextlib.suppress(Exception):
            self._conn.close()

    def __enter__(self) -> Link:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- sending -------------------------------------------------------------------------

    def send(self, msg: mavlink.MAVLink_message, target: int = 0) -> None:
        """Send one message; `target` is the system it is for (0: every known system)."""
        with self._send_lock:
            if self._udpin and self._addresses:
                addrs = (
                    [self._addresses[target]]
                    if target in self._addresses
                    else list(self._addresses.values())
                )
            else:
                addrs = [None]
            buf = msg.pack(self.mav)
            self.mav.seq = (self.mav.seq + 1) % 256
            for addr in addrs:
                if addr is not None:
                    self._conn.last_address = addr
                # UDP: nobody there yet (ICMP unreachable); the next try may reach
                with contextlib.suppress(OSError):
                    self._conn.write(buf)
        if self.on_frame is not None:
            self.on_frame("tx", target, bytes(buf), time.time_ns())

    def send_heartbeat(self) -> None:
        """The ground's HEARTBEAT (a GCS, no autopilot)."""
        self.send(
            self.mav.heartbeat_encode(
                M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE
            )
        )

    def _beat(self) -> None:
        assert self._heartbeat_s is not None
        while not self._stop.wait(self._heartbeat_s):
            self.send_heartbeat()

    # -- receiving -----------------------------------------------------------------------

    @contextlib.contextmanager
    def subscribe(
        self, predicate: Callable[[mavlink.MAVLink_message], bool]
    ) -> Iterator[Subscription]:
        """Queue every message matching `predicate` while the block runs."""
        sub = Subscription(predicate)
        with self._subs_lock:
            self._subs.append(sub)
        try:
            yield sub
        finally:
            with self._subs_lock:
                self._subs.remove(sub)

    def _read_loop(self) -> None:
        while not self._stop.is_set():
            try:
                msg = self._conn.recv_match(blocking=True, timeout=0.1)
            except (OSError, ValueError, mavlink.MAVError):
                if self._stop.is_set():
                    return
                time.sleep(0.01)
                continue
            if msg is None:
                continue
            kind = msg.get_type()
            if kind == "BAD_DATA":
                if getattr(msg, "reason", "") == "Invalid signature":
                    self.rejected_signature += 1
                continue
            self._handle(msg)

    def _handle(self, msg: mavlink.MAVLink_message) -> None:
        now = time.monotonic()
        sysid = msg.get_srcSystem()
        if sysid in (0, GROUND_SYSTEM_ID):
            return
        if self._udpin:
            addr = getattr(self._conn, "last_address", None)
            if addr is not None:
                self._addresses[sysid] = addr
        if self.on_frame is not None:
            self.on_frame("rx", sysid, bytes(msg.get_msgbuf()), time.time_ns())
        kind = msg.get_type()
        state = self.vehicles.get(sysid)
        if state is None:
            # a vehicle is an autopilot component that heartbeats and is not a GCS
            if not (
                kind == "HEARTBEAT"
                and msg.get_srcComponent() == M.MAV_COMP_ID_AUTOPILOT1
                and msg.type != M.MAV_TYPE_GCS
                and msg.autopilot != M.MAV_AUTOPILOT_INVALID
            ):
                return
            state = self.vehicles[sysid] = VehicleState(sysid)
        state.update(msg, now)
        with self._subs_lock:
            subs = list(self._subs)
        for sub in subs:
            sub._offer(msg)

    # -- discovery -----------------------------------------------------------------------

    def discover(
        self, count: int | None = None, system_ids: list[int] | None = None, timeout_s: float = 5.0
    ) -> dict[int, VehicleState]:
        """Wait until `count` vehicles (or the given system ids) have heartbeated.

        Returns what was found; LinkError if the wanted ones did not appear in time.
        """
        deadline = time.monotonic() + timeout_s
        while True:
            found = dict(self.vehicles)
            if system_ids is not None and all(s in found for s in system_ids):
                return {s: found[s] for s in system_ids}
            if system_ids is None and found and (count is None or len(found) >= count):
                return found
            if time.monotonic() >= deadline:
                break
            time.sleep(0.02)
        want = f"system ids {system_ids}" if system_ids else f"{count or 1} vehicle(s)"
        seen = sorted(self.vehicles) or "none"
        extra = (
            f"; {self.rejected_signature} frames had a bad or missing signature"
            if self.rejected_signature
            else ""
        )
        raise LinkError(
            f"{self.url}: no heartbeat from {want} within {timeout_s:g} s (found: {seen}){extra}"
        )


def _allow_unsigned(mav: mavlink.MAVLink, msg_id: int) -> bool:
    # The spec lets unsigned RADIO_STATUS through (radios cannot sign); nothing else.
    return msg_id == M.MAVLINK_MSG_ID_RADIO_STATUS


def connect(
    url: str,
    *,
    signing_key: bytes | None = None,
    on_frame: FrameCallback | None = None,
    heartbeat_hz: float = 1.0,
    system_id: int = GROUND_SYSTEM_ID,
    component_id: int = GROUND_COMPONENT_ID,
) -> Link:
    """Open a MAVLink 2 connection (pymavlink URL) with the ground's heartbeat running.

    url: `udpin:HOST:PORT` (listen), `udpout:HOST:PORT` (send first), `tcp:HOST:PORT`, or
    a serial device `DEVICE[,BAUD]` (also `serial:DEVICE[,BAUD]`). signing_key: 32 bytes;
    everything sent is signed and unsigned frames are refused. LinkError if it cannot open.
    """
    if signing_key is not None and (not isinstance(signing_key, bytes) or len(signing_key) != 32):
        raise LinkError("signing key: must be 32 bytes")
    device, baud = url, 57600
    if url.startswith("serial:"):
        device = url[len("serial:") :]
    if not url.startswith(_URL_PREFIXES[:5]) and "," in device:
        device, _, b = device.rpartition(",")
        try:
            baud = int(b)
        except ValueError:
            raise LinkError(f"{url}: baud rate {b!r} is not a number") from None
    try:
        conn = mavutil.mavlink_connection(
            device,
            baud=baud,
            source_system=system_id,
            source_component=component_id,
            autoreconnect=url.startswith("tcp:"),
        )
    except (OSError, ValueError) as err:
        raise LinkError(f"{url}: cannot open the connection ({err})") from None
    return Link(url, conn, signing_key=signing_key, on_frame=on_frame, heartbeat_hz=heartbeat_hz)
