"""The ground side of MAVLink against the simulator over real UDP on loopback."""

from __future__ import annotations

import math
import time

import pytest
from relay import LossyRelay

from sim import PortPlan, SimConfig, Simulator
from uavcover.errors import InputError, LinkError
from uavcover.link import CommandError, MissionTransferError, connect
from uavcover.link import commands as cmd
from uavcover.link import mission as mc
from uavcover.link.mav import decode_mode, encode_mode, mavlink
from uavcover.link.signing import parse_key, read_key_file
from uavcover.mission.items import MissionItem

KEY = bytes(range(32))


def _sim(**kw) -> Simulator:
    kw.setdefault("ports", PortPlan.ephemeral())
    kw.setdefault("speedup", 20.0)
    return Simulator(SimConfig(**kw)).start()


def _items(lat: float, lon: float, n: int = 6, alt: float = 20.0) -> list[MissionItem]:
    out = [MissionItem(0, 6, 22, 1, 1, 0, 0, 0, math.nan, round(lat * 1e7), round(lon * 1e7), alt)]
    for k in range(1, n - 1):
        out.append(
            MissionItem(
                k, 6, 16, 0, 1, 0, 2.0, 0, math.nan,
                round((lat + k * 2e-4) * 1e7), round(lon * 1e7), alt,
            )
        )  # fmt: skip
    out.append(MissionItem(n - 1, 2, 20, 0, 1, 0, 0, 0, 0, 0, 0, 0))
    return out


@pytest.fixture
def sim():
    s = _sim(vehicles=2)
    yield s
    s.stop()


def test_discovery_upload_verify_fly(sim):
    links = [connect(e.url) for e in sim.endpoints]
    try:
        for i, link in enumerate(links):
            found = link.discover(system_ids=[i + 1], timeout_s=3)
            assert found[i + 1].autopilot == mavlink.MAV_AUTOPILOT_PX4
        link, st = links[0], links[0].vehicles[1]
        deadline = time.monotonic() + 3  # the first position may come after the heartbeat
        while st.fix is None and time.monotonic() < deadline:
            time.sleep(0.02)
        items = _items(st.fix.lat_deg, st.fix.lon_deg)
        mc.upload_verified(link, 1, items)
        stored = mc.download(link, 1)
        assert mc.differences(items, stored) == []
        mc.set_current(link, 1, 0)
        cmd.arm(link, 1)
        cmd.start_mission(link, 1)
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and not (st.mission_seq == 5 and not st.armed):
            time.sleep(0.1)
        assert st.mission_seq == 5 and not st.armed and st.mode in ("MISSION", "HOLD")
        assert st.link_quality > 0.99
        mc.clear(link, 1)
        assert mc.download(link, 1) == []
    finally:
        for link in links:
            link.close()


def test_refusals_carry_the_reason(sim):
    with connect(sim.endpoints[1].url) as link:
        link.discover(system_ids=[2], timeout_s=3)
        with pytest.raises(CommandError) as err:
            cmd.set_mode(link, 2, "MISSION")
        assert err.value.result == "DENIED" and "no mission" in err.value.reason
        with pytest.raises(CommandError, match="unsupported"):
            cmd.command(link, 2, 31000)
        bad = _items(47.0, 8.0)
        bad[2] = MissionItem(2, 6, 16, 0, 1, 0, 2.0, 0, math.nan, 2_000_000_000, 0, 20.0)
        with pytest.raises(MissionTransferError) as merr:
            mc.upload(link, 2, bad)
        assert merr.value.result == "MAV_MISSION_INVALID_PARAM5_X" and merr.value.seq == 2


def test_no_vehicle_times_out_quickly():
    with connect("udpout:127.0.0.1:9") as link, pytest.raises(LinkError, match="no heartbeat"):
        link.discover(count=1, timeout_s=0.3)
    with connect("udpout:127.0.0.1:9") as link:
        t0 = time.monotonic()
        with pytest.raises(MissionTransferError, match="TIMEOUT"):
            mc.upload(link, 1, _items(47.0, 8.0), timeouts=mc.Timeouts(0.1, 0.05, 2))
        assert time.monotonic() - t0 < 1.0


def test_modes_encode_and_decode():
    px4, apm = mavlink.MAV_AUTOPILOT_PX4, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert encode_mode(px4, "MISSION") == (1, 4, 4)
    assert decode_mode(px4, 1, 67371008) == "MISSION"
    assert decode_mode(px4, 1, 6 << 16) == "OFFBOARD"
    assert encode_mode(apm, "RTL") == (1, 6, 0)
    assert decode_mode(apm, 1, 3) == "MISSION"


def test_signing_key_sources(tmp_path):
    assert parse_key(KEY.hex(), "env") == KEY
    (tmp_path / "k.hex").write_text(KEY.hex() + "\n")
    (tmp_path / "k.bin").write_bytes(bytes([200] * 32))
    assert read_key_file(tmp_path / "k.hex") == KEY
    assert read_key_file(tmp_path / "k.bin") == bytes([200] * 32)
    with pytest.raises(InputError, match="64 hexadecimal"):
        parse_key("xyz", "UAVCOVER_SIGNING_KEY")
    with pytest.raises(InputError, match="cannot read"):
        read_key_file(tmp_path / "missing")


def test_signing_unsigned_ground_is_refused_signed_ground_flies():
    s = _sim(vehicles=1, signing_key=KEY)
    try:
        url = s.endpoints[0].url
        with connect(url) as link:
            # it hears the vehicle, but nothing it sends is accepted
            link.discover(system_ids=[1], timeout_s=3)
            with pytest.raises(CommandError, match="timeout"):
                cmd.command(link, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, timeout_s=0.2)
            with pytest.raises(MissionTransferError, match="TIMEOUT"):
                mc.upload(link, 1, _items(47.0, 8.0), timeouts=mc.Timeouts(0.2, 0.1, 2))
            assert s.vehicles[0].codec.counters.rejected_signature > 0
            assert not s.vehicles[0].armed
        with connect(url, signing_key=KEY) as link:
            st = link.discover(system_ids=[1], timeout_s=3)[1]
            # discovery returns on the first heartbeat; the first position may come later
            # (it did on a loaded machine), and the mission is built around it
            deadline = time.monotonic() + 3
            while st.fix is None and time.monotonic() < deadline:
                time.sleep(0.02)
            assert st.fix is not None, "the signed vehicle sent no position"
            mc.upload_verified(link, 1, _items(st.fix.lat_deg, st.fix.lon_deg))
            cmd.arm(link, 1)
            cmd.start_mission(link, 1)
            deadline = time.monotonic() + 10
            while time.monotonic() < deadline and (st.fix.alt_rel_m < 5):
                time.sleep(0.05)
            assert st.fix.alt_rel_m >= 5 and st.armed
    finally:
        s.stop()


def _lossy_uploads(n: int, loss: float) -> tuple[int, int]:
    s = _sim(vehicles=1)
    relay = LossyRelay(s.endpoints[0].ports[0], loss=loss, seed=7)
    ok = 0
    try:
        with connect(relay.url) as link:
            st = link.discover(system_ids=[1], timeout_s=10)[1]
            while st.fix is None:
                time.sleep(0.05)
            for k in range(n):
                items = _items(st.fix.lat_deg + k * 1e-5, st.fix.lon_deg, n=12)
                try:
                    mc.upload_verified(link, 1, items)
                    ok += 1
                except MissionTransferError as err:
                    print(f"upload {k}: {err}")
    finally:
        relay.close()
        s.stop()
    return ok, n


def test_uploads_survive_a_lossy_link():
    ok, n = _lossy_uploads(3, 0.2)
    assert ok == n


@pytest.mark.slow
def test_fifty_uploads_over_twenty_percent_loss_each_way():
    ok, n = _lossy_uploads(50, 0.2)
    print(f"lossy relay: {ok}/{n} uploads completed and verified")
    assert ok == n


def test_one_udpin_url_with_several_vehicles():
    import socket

    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()
    plan = PortPlan(offboard_bind_base=0, offboard_remote_base=None, gcs_bind_base=0,
                    gcs_remote_port=port)  # fmt: skip
    s = _sim(vehicles=2, ports=plan)
    try:
        with connect(f"udpin:127.0.0.1:{port}") as link:
            found = link.discover(system_ids=[1, 2], timeout_s=5)
            for sysid, st in found.items():
                while st.fix is None:
                    time.sleep(0.05)
                items = _items(st.fix.lat_deg, st.fix.lon_deg, n=4 + sysid)
                mc.upload_verified(link, sysid, items)  # each goes to its own vehicle
            assert [len(v.mission_items) for v in s.vehicles] == [5, 6]
    finally:
        s.stop()
