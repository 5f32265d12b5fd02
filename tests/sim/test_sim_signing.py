"""MAVLink 2 signing: with a key the vehicle signs and refuses unsigned, wrongly signed and
replayed commands and uploads; without a key it accepts signed and unsigned alike."""

from __future__ import annotations

import pytest
from sim_ground import Ground, M, make_sim, square_items

KEY = bytes(range(32))
WRONG = bytes(reversed(range(32)))


@pytest.fixture
def signed_sim():
    s = make_sim(signing_key=KEY)
    yield s
    s.stop()


def _arm(g: Ground):
    return g.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, timeout_s=1.0)


def test_signed_ground_is_obeyed_and_vehicle_signs(signed_sim) -> None:
    g = Ground(signed_sim, signing_key=KEY)
    try:
        hb = g.wait("HEARTBEAT", timeout_s=2.0)
        assert hb is not None and hb._signed  # verified against our key by pymavlink
        assert _arm(g) == M.MAV_RESULT_ACCEPTED
        v = g.vehicle
        assert g.upload(square_items(v.home_lat_deg, v.home_lon_deg)) == 0
        assert len(v.mission_items) == 6
    finally:
        g.close()


def test_unsigned_and_wrongly_signed_commands_and_uploads_are_refused(signed_sim) -> None:
    v = signed_sim.vehicles[0]
    for key in (None, WRONG):
        g = Ground(signed_sim, signing_key=key)
        try:
            assert _arm(g) is None
            assert g.upload(square_items(v.home_lat_deg, v.home_lon_deg), timeout_s=2.0) == -1
        finally:
            g.close()
    assert not v.armed and v.mission_items == []
    assert v.codec.counters.rejected_signature >= 4


def test_replayed_signed_command_is_refused(signed_sim) -> None:
    g = Ground(signed_sim, signing_key=KEY)
    v = g.vehicle
    try:
        assert _arm(g) == M.MAV_RESULT_ACCEPTED
        captured = g.sent[-1]  # the signed ARM frame
        assert g.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0) == M.MAV_RESULT_ACCEPTED
        assert not v.armed
        before = v.codec.counters.rejected_signature
        g.send_raw(captured)  # an attacker replays the ARM
        g.run_for(1.0)
        assert not v.armed
        assert v.codec.counters.rejected_signature == before + 1
    finally:
        g.close()


def test_forged_future_timestamp_does_not_lock_out_the_real_ground(signed_sim) -> None:
    g = Ground(signed_sim, signing_key=KEY)
    forger = Ground(signed_sim, signing_key=WRONG)
    try:
        forger.mav.signing.timestamp += 10**12  # far in the future, wrong key
        forger.mav.signing.link_id = g.mav.signing.link_id
        _arm(forger)
        assert _arm(g) == M.MAV_RESULT_ACCEPTED
    finally:
        g.close()
        forger.close()


def test_without_a_key_signed_and_unsigned_are_both_accepted() -> None:
    sim = make_sim()
    try:
        for key in (None, KEY):
            g = Ground(sim, signing_key=key)
            g.mav.signing.allow_unsigned_callback = lambda mav, msg_id: True  # the replies
            try:
                assert g.command(M.MAV_CMD_REQUEST_MESSAGE, 148) == M.MAV_RESULT_ACCEPTED
            finally:
                g.close()
    finally:
        sim.stop()
