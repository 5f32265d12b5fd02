"""A minimal pymavlink ground station for the loopback tests, driving a lockstep simulator.

Every wait is bounded in simulated seconds; the simulator advances while we wait, so the
tests are deterministic and fast.
"""

from __future__ import annotations

import math
import socket
from collections import deque
from collections.abc import Callable

from sim import PortPlan, SimConfig
from sim.mav import mavlink
from sim.server import Simulator

M = mavlink


class Ground:
    """A GCS (sysid 245, compid 190 like MAVSDK) talking to one vehicle of `sim`."""

    def __init__(
        self,
        sim: Simulator,
        index: int = 0,
        system_id: int = 245,
        component_id: int = 190,
        signing_key: bytes | None = None,
        link_id: int = 1,
    ) -> None:
        self.sim = sim
        self.vehicle = sim.vehicles[index]
        self.target = self.vehicle.system_id
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.addr = ("127.0.0.1", sim.endpoints[index].ports[0])
        self.mav = M.MAVLink(None, system_id, component_id)
        self.mav.robust_parsing = True
        if signing_key is not None:
            self.mav.signing.secret_key = signing_key
            self.mav.signing.sign_outgoing = True
            self.mav.signing.link_id = link_id
            from sim.mav import signing_timestamp_now

            self.mav.signing.timestamp = signing_timestamp_now()
        self.inbox: deque[mavlink.MAVLink_message] = deque(maxlen=20000)
        self.latest: dict[str, mavlink.MAVLink_message] = {}
        self.sent: list[bytes] = []

    def close(self) -> None:
        self.sock.close()

    def send(self, msg: mavlink.MAVLink_message) -> bytes:
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        self.sock.sendto(buf, self.addr)
        self.sent.append(buf)
        return buf

    def send_raw(self, data: bytes) -> None:
        self.sock.sendto(data, self.addr)

    def heartbeat(self) -> None:
        self.send(self.mav.heartbeat_encode(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3))

    def pump(self) -> None:
        while True:
            try:
                data = self.sock.recv(65536)
            except BlockingIOError:
                return
            for m in self.mav.parse_buffer(data) or []:
                if m.get_type() != "BAD_DATA":
                    self.inbox.append(m)
                    self.latest[m.get_type()] = m
            self.mav.buf = bytearray()
            self.mav.buf_index = 0

    def take(self, kind: str, cond: Callable[[mavlink.MAVLink_message], bool] | None = None):
        """Remove and return the first message in the inbox of `kind` matching `cond`."""
        for i, m in enumerate(self.inbox):
            if m.get_type() == kind and (cond is None or cond(m)):
                del self.inbox[i]
                return m
        return None

    def wait(
        self,
        kind: str,
        cond: Callable[[mavlink.MAVLink_message], bool] | None = None,
        timeout_s: float = 5.0,
        step_s: float = 0.05,
        heartbeat: bool = True,
    ):
        """Advance the simulator until a matching message arrives; None after `timeout_s`."""
        t = 0.0
        next_hb = 0.0
        while True:
            self.pump()
            m = self.take(kind, cond)
            if m is not None:
                return m
            if t > timeout_s:
                return None
            if heartbeat and t >= next_hb:
                self.heartbeat()
                next_hb = t + 1.0
            self.sim.advance(step_s)
            t += step_s

    def run_for(self, seconds: float, heartbeat: bool = True) -> None:
        """Advance the simulator `seconds`, keeping the link alive, draining the inbox."""
        self.wait("__never__", timeout_s=seconds, heartbeat=heartbeat)
        self.inbox.clear()

    def run_until(
        self,
        pred: Callable[[], bool],
        timeout_s: float,
        heartbeat: bool = True,
        step_s: float = 0.5,
    ) -> bool:
        t = 0.0
        while t <= timeout_s:
            if pred():
                return True
            self.run_for(step_s, heartbeat=heartbeat)
            t += step_s
        return pred()

    # -- commands and missions ---------------------------------------------------------

    def command(self, cmd: int, *params: float, timeout_s: float = 2.0):
        p = [*params, *([math.nan] * (7 - len(params)))]
        self.send(self.mav.command_long_encode(self.target, 1, cmd, 0, *p))
        ack = self.wait("COMMAND_ACK", lambda m: m.command == cmd, timeout_s=timeout_s)
        return None if ack is None else ack.result

    def set_mode(self, main: int, sub: int = 0):
        return self.command(M.MAV_CMD_DO_SET_MODE, 1, main, sub)

    def upload(self, items: list[tuple], mission_type: int = 0, timeout_s: float = 10.0) -> int:
        """Upload `items` (tuples of MISSION_ITEM_INT fields after target/seq); the ACK type."""
        self.send(self.mav.mission_count_encode(self.target, 1, len(items), mission_type))
        t_waited = 0.0
        while t_waited < timeout_s:
            m = self.wait_any(("MISSION_REQUEST_INT", "MISSION_ACK"), timeout_s=1.0)
            t_waited += 1.0
            if m is None:
                continue
            if m.get_type() == "MISSION_ACK":
                return m.type
            self.send(self.item(m.seq, items[m.seq], mission_type))
        return -1

    def item(self, seq: int, fields: tuple, mission_type: int = 0):
        frame, command, p1, p2, p3, p4, lat, lon, z = fields
        return self.mav.mission_item_int_encode(
            self.target,
            1,
            seq,
            frame,
            command,
            int(seq == 0),
            1,
            p1,
            p2,
            p3,
            p4,
            round(lat * 1e7),
            round(lon * 1e7),
            z,
            mission_type,
        )

    def wait_any(self, kinds: tuple[str, ...], timeout_s: float):
        t = 0.0
        while t <= timeout_s:
            self.pump()
            for i, m in enumerate(self.inbox):
                if m.get_type() in kinds:
                    del self.inbox[i]
                    return m
            self.sim.advance(0.05)
            t += 0.05
        return None

    def download(self, mission_type: int = 0, timeout_s: float = 10.0) -> list | None:
        self.send(self.mav.mission_request_list_encode(self.target, 1, mission_type))
        count = self.wait("MISSION_COUNT", timeout_s=2.0)
        if count is None:
            return None
        items = []
        for seq in range(count.count):
            self.send(self.mav.mission_request_int_encode(self.target, 1, seq, mission_type))
            it = self.wait("MISSION_ITEM_INT", lambda m, s=seq: m.seq == s, timeout_s=2.0)
            if it is None:
                return None
            items.append(it)
        self.send(self.mav.mission_ack_encode(self.target, 1, 0, mission_type))
        return items

    def position(self):
        return self.latest.get("GLOBAL_POSITION_INT")


def make_sim(**overrides) -> Simulator:
    """A started lockstep simulator (ephemeral ports); the caller stops it."""
    overrides.setdefault("ports", PortPlan.ephemeral())
    overrides.setdefault("lockstep", True)
    return Simulator(SimConfig(**overrides)).start()


def square_items(
    lat: float, lon: float, side_m: float = 100.0, alt_m: float = 20.0, rtl: bool = True
) -> list[tuple]:
    """Takeoff, a square north-east of (lat, lon), back to the start, then RTL."""
    dlat = side_m / 111_320.0
    dlon = dlat / math.cos(math.radians(lat))
    items = [(6, 22, 0.0, 0.0, 0.0, math.nan, lat, lon, alt_m)]
    for a, b in [(dlat, 0.0), (dlat, dlon), (0.0, dlon), (0.0, 0.0)]:
        items.append((6, 16, 0.0, 2.0, 0.0, math.nan, lat + a, lon + b, alt_m))
    if rtl:
        items.append((2, 20, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    return items
