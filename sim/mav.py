"""The MAVLink 2 codec one vehicle speaks: packing, per-datagram parsing, signing, counters.

Uses pymavlink's generated `common` dialect directly (not mavutil): mavutil starts in
MAVLink 1 unless `MAVLINK20` is set and, on the first v2 byte, recreates its parser and
silently drops the signing set-up (it rebuilds its `mav` object, signing state and all).
"""

from __future__ import annotations

import hashlib
import os
import time
from dataclasses import dataclass

os.environ.setdefault("MAVLINK20", "1")

from pymavlink.dialects.v20 import common as mavlink

__all__ = [
    "FORCE_ARM_MAGIC",
    "GLOBAL_FRAMES",
    "RELATIVE_FRAMES",
    "Codec",
    "LinkCounters",
    "mavlink",
    "signing_timestamp_now",
    "split_frames",
]

_F = mavlink
#: Frames whose x/y are latitude/longitude, each with its "_INT" twin.
GLOBAL_FRAMES = frozenset(
    {
        _F.MAV_FRAME_GLOBAL, _F.MAV_FRAME_GLOBAL_INT,
        _F.MAV_FRAME_GLOBAL_RELATIVE_ALT, _F.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        _F.MAV_FRAME_GLOBAL_TERRAIN_ALT, _F.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
    }
)  # fmt: skip
#: Global frames whose z is above home; terrain frames too, as the simulated ground is flat
#: at home's altitude.
RELATIVE_FRAMES = frozenset(
    {
        _F.MAV_FRAME_GLOBAL_RELATIVE_ALT, _F.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        _F.MAV_FRAME_GLOBAL_TERRAIN_ALT, _F.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
    }
)  # fmt: skip
#: MAV_CMD_COMPONENT_ARM_DISARM param2 that forces arming or disarming (common.xml names
#: the value in the param's description only; pymavlink has no constant for it). The
#: ground side (uavcover.link.mav) has its own: the two packages share nothing but the wire.
FORCE_ARM_MAGIC = 21196

# MAVLink signing timestamps count 10 microsecond units since 2015-01-01 00:00 UTC.
_SIGNING_EPOCH_UNIX_S = 1420070400
# The spec lets unsigned RADIO_STATUS through on a signed link (radios cannot sign).
_UNSIGNED_ALLOWED = frozenset({mavlink.MAVLINK_MSG_ID_RADIO_STATUS})


def signing_timestamp_now() -> int:
    """The current MAVLink signing timestamp (10 us units since 2015-01-01)."""
    return int((time.time() - _SIGNING_EPOCH_UNIX_S) * 100_000)


@dataclass
class LinkCounters:
    """What arrived and what was thrown away, for tests and the `sim` status line."""

    datagrams: int = 0
    messages: int = 0
    bad_data: int = 0  # malformed, truncated, bad CRC, bad prefix
    unknown: int = 0  # well-formed frames of message ids we do not know
    rejected_signature: int = 0  # unsigned, wrongly signed or replayed on a signed link
    handler_errors: int = 0  # a message whose handling raised (contents we cannot use)
    dropped_by_fault: int = 0  # injected packet loss


class _SigningMAVLink(mavlink.MAVLink):
    """pymavlink's MAVLink with a signature check that does not trust bad packets.

    pymavlink records a stream's timestamp before it compares the signature, so one forged
    packet with a far-future timestamp would make every later genuine packet look like a
    replay. The spec says never to update the timestamp from a bad packet; this does that.
    """

    def check_signature(self, msgbuf: bytearray, srcSystem: int, srcComponent: int) -> bool:
        assert self.signing.secret_key is not None
        link_id = msgbuf[-13]
        tlow, thigh = self.mav_sign_unpacker.unpack(msgbuf[-12:-6])
        timestamp = tlow + (thigh << 32)
        digest = hashlib.sha256(self.signing.secret_key + bytes(msgbuf[:-6])).digest()[:6]
        if digest != bytes(msgbuf[-6:]):
            return False
        key = (link_id, srcSystem, srcComponent)
        last = self.signing.stream_timestamps.get(key)
        if last is not None and timestamp <= last:
            return False  # a replay, or an old packet
        if last is None and timestamp + 6_000_000 < self.signing.timestamp:
            return False  # a new stream more than a minute in the past
        self.signing.stream_timestamps[key] = timestamp
        self.signing.timestamp = max(self.signing.timestamp, timestamp)
        return True


class Codec:
    """Packs what one vehicle sends and parses what it receives, one datagram at a time.

    With `signing_key` (32 bytes) every outgoing frame is signed and incoming frames must
    carry a valid, fresh signature; without one, signed and unsigned frames are accepted.
    """

    def __init__(self, system_id: int, component_id: int = 1, signing_key: bytes | None = None):
        self.counters = LinkCounters()
        self._tx = _SigningMAVLink(None, srcSystem=system_id, srcComponent=component_id)
        self._rx = _SigningMAVLink(None, srcSystem=system_id, srcComponent=component_id)
        self._rx.robust_parsing = True
        if signing_key is not None:
            if len(signing_key) != 32:
                raise ValueError("a MAVLink signing key is 32 bytes")
            now = signing_timestamp_now()
            for mav in (self._tx, self._rx):
                mav.signing.secret_key = bytes(signing_key)
                mav.signing.timestamp = now
            self._tx.signing.sign_outgoing = True
            self._tx.signing.link_id = 0
            self._rx.signing.allow_unsigned_callback = _allow_unsigned

    @property
    def encoder(self) -> mavlink.MAVLink:
        """The pymavlink object whose `*_encode` methods build outgoing messages."""
        return self._tx

    @property
    def signed(self) -> bool:
        """Whether this link signs and checks signatures."""
        return self._tx.signing.sign_outgoing

    def pack(self, msg: mavlink.MAVLink_message) -> bytes:
        """The wire bytes of `msg` (signed when a key is set); advances the sequence number."""
        buf = msg.pack(self._tx)
        self._tx.seq = (self._tx.seq + 1) & 0xFF
        return buf

    def parse(self, datagram: bytes) -> list[mavlink.MAVLink_message]:
        """The good messages in one UDP datagram; everything else is counted and dropped."""
        c = self.counters
        c.datagrams += 1
        rx = self._rx
        rejected_before = rx.signing.reject_count
        try:
            msgs = rx.parse_buffer(datagram) or []
        except Exception:  # pymavlink raises on some inputs even with robust parsing
            msgs = []
            c.bad_data += 1
        finally:
            # A UDP datagram is a unit: a frame never continues into the next datagram, so
            # a truncated tail must not swallow the start of the next one.
            rx.buf = bytearray()
            rx.buf_index = 0
            rx.expected_length = mavlink.HEADER_LEN_V1 + 2
            rx.have_prefix_error = False
        good = []
        for m in msgs:
            kind = m.get_type()
            if kind == "BAD_DATA":
                if getattr(m, "reason", "") == "Invalid signature":
                    continue  # counted below from pymavlink's own counter
                c.bad_data += 1
            elif kind == "UNKNOWN" or kind.startswith("UNKNOWN_"):
                c.unknown += 1
            else:
                good.append(m)
        c.rejected_signature += rx.signing.reject_count - rejected_before
        c.messages += len(good)
        return good


_V1_MAGIC, _V2_MAGIC = 0xFE, 0xFD
_SIGNED = 0x01  # MAVLink 2 incompat flag: a 13-byte signature follows the CRC


def split_frames(stream: bytearray) -> list[bytes]:
    """Take the complete MAVLink frames off the front of a byte stream (TCP), in place.

    Bytes before a start marker are dropped; an incomplete frame stays in `stream` for
    the next read. A frame with a bad CRC comes out too, and the codec counts and drops
    it; so a false start marker in garbage costs at most one frame's length (280 bytes)
    of what follows it. TCP itself neither loses nor corrupts bytes.
    """
    out: list[bytes] = []
    i = 0
    n = len(stream)
    while i < n:
        magic = stream[i]
        if magic not in (_V1_MAGIC, _V2_MAGIC):
            i += 1
            continue
        if magic == _V2_MAGIC:
            if n - i < 3:
                break
            size = 12 + stream[i + 1] + (13 if stream[i + 2] & _SIGNED else 0)
        else:
            if n - i < 2:
                break
            size = 8 + stream[i + 1]
        if n - i < size:
            break
        out.append(bytes(stream[i : i + size]))
        i += size
    del stream[:i]
    return out


def _allow_unsigned(mav: mavlink.MAVLink, msg_id: int) -> bool:
    return msg_id in _UNSIGNED_ALLOWED
