"""MAVLink over TCP (as SITL's tcp:5760): frames cut from a byte stream, clients served."""

from __future__ import annotations

import dataclasses
import socket
import time

import pytest
from sim_ground import M, make_sim

from sim import PortPlan, SimConfig
from sim.mav import split_frames
from sim.server import Simulator


def _frames() -> list[bytes]:
    mav = M.MAVLink(None, 245, 190)
    out = [
        mav.heartbeat_encode(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0).pack(mav),
        mav.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(mav),
        mav.statustext_encode(6, b"x" * 50).pack(mav),
    ]
    signer = M.MAVLink(None, 245, 190)
    signer.signing.secret_key = bytes(range(32))
    signer.signing.sign_outgoing = True
    signer.signing.timestamp = 1
    out.append(signer.heartbeat_encode(6, 8, 0, 0, 0).pack(signer))
    out.append(bytes([0xFE, 0, 0, 245, 190, 0, 0, 0]))  # a v1 frame: header + CRC, no payload
    return out


def test_split_frames_cuts_a_stream_at_any_point() -> None:
    frames = _frames()
    stream = b"garbage\x00" + b"".join(frames)
    for cut in range(1, len(stream)):
        buf = bytearray()
        got = []
        for chunk in (stream[:cut], stream[cut:]):
            buf += chunk
            got += split_frames(buf)
        assert got == frames, cut
        assert buf == bytearray()


def test_split_frames_keeps_an_incomplete_frame() -> None:
    frame = _frames()[1]
    buf = bytearray(frame[:-1])
    assert split_frames(buf) == [] and bytes(buf) == frame[:-1]
    buf += frame[-1:]
    assert split_frames(buf) == [frame] and not buf


def _recv_until(sock: socket.socket, sim: Simulator, kind: str, timeout_s: float = 5.0):
    mav = M.MAVLink(None, 245, 190)
    buf = bytearray()
    t = 0.0
    while t < timeout_s:
        sim.advance(0.05)
        t += 0.05
        try:
            buf += sock.recv(65536)
        except BlockingIOError:
            continue
        for frame in split_frames(buf):
            m = mav.parse_char(frame)
            if m is not None and m.get_type() == kind:
                return m
    return None


def test_lockstep_vehicle_answers_over_tcp() -> None:
    sim = make_sim(vehicles=2, ports=dataclasses.replace(PortPlan.ephemeral(), tcp_base=0))
    clients = []
    try:
        ends = sim.endpoints
        assert all(e.tcp_port for e in ends) and ends[0].tcp_port != ends[1].tcp_port
        assert ends[1].tcp_url == f"tcp:127.0.0.1:{ends[1].tcp_port}"
        assert f"tcp {ends[0].tcp_port}" in ends[0].describe()
        for _ in range(2):  # two clients on vehicle 2: both get its stream
            c = socket.create_connection(("127.0.0.1", ends[1].tcp_port), timeout=2)
            c.setblocking(False)
            clients.append(c)
        for c in clients:
            hb = _recv_until(c, sim, "HEARTBEAT")
            assert hb is not None and hb.get_srcSystem() == 2
        mav = M.MAVLink(None, 245, 190)
        msg = mav.command_long_encode(2, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        data = msg.pack(mav)
        clients[0].sendall(data[:5])  # a frame split over two segments
        sim.advance(0.1)
        clients[0].sendall(data[5:])
        ack = _recv_until(clients[0], sim, "COMMAND_ACK")
        assert ack is not None and ack.result == M.MAV_RESULT_ACCEPTED
        assert sim.vehicles[1].armed and not sim.vehicles[0].armed
        clients.pop(0).close()  # a client leaving does not disturb the other
        sim.advance(0.5)
        assert _recv_until(clients[0], sim, "HEARTBEAT") is not None
    finally:
        for c in clients:
            c.close()
        sim.stop()


def test_tcp_port_plan_is_validated() -> None:
    with pytest.raises(ValueError, match="tcp port"):
        SimConfig(vehicles=3, ports=dataclasses.replace(PortPlan(), tcp_base=65530))
    t0 = time.monotonic()
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen(1)
        port = busy.getsockname()[1]
        ports = dataclasses.replace(PortPlan.ephemeral(), tcp_base=port)
        with pytest.raises(OSError):
            Simulator(SimConfig(ports=ports)).start()
    assert time.monotonic() - t0 < 5
