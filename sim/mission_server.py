"""The vehicle side of the MAVLink mission protocol, for mission, fence and rally plans.

Follows the spec (mavlink.io services/mission) and PX4's `mavlink_mission.cpp` rules:
one transfer at a time, locked to one partner; the vehicle re-requests a missing item
every 250 ms (link time) and gives up after 5 s of silence; items out of order are
dropped (a later one triggers an immediate re-request of the expected one, an earlier
one is a duplicate and ignored); a new plan replaces the old only once complete and
valid; a final item that arrives again after completion is answered with the ACK again
(the ground lost it). Transport-free: messages in, messages out through `emit`.

Where seq 0 is home (ArduPilot), the item uploaded at seq 0 is accepted and stored as
the vehicle's actual home (`home_item`), so a download returns home there.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field

from sim.mav import GLOBAL_FRAMES, RELATIVE_FRAMES, mavlink

__all__ = ["MissionItem", "MissionServer", "Plan"]

RETRY_S = 0.25
TIMEOUT_S = 5.0
MAX_ITEMS = 2000

M = mavlink
MISSION, FENCE, RALLY, ALL = (
    M.MAV_MISSION_TYPE_MISSION,
    M.MAV_MISSION_TYPE_FENCE,
    M.MAV_MISSION_TYPE_RALLY,
    M.MAV_MISSION_TYPE_ALL,
)
_TYPES = (MISSION, FENCE, RALLY)

# Global frames (`sim.mav.GLOBAL_FRAMES`): QGC sends MISSION_ITEM_INT with the non-INT
# frames (GLOBAL, GLOBAL_RELATIVE_ALT, GLOBAL_TERRAIN_ALT) but x/y already in degE7, and
# PX4 accepts that, so both twins are global here.
_FRAME_MISSION = M.MAV_FRAME_MISSION

_FENCE_COMMANDS = {
    M.MAV_CMD_NAV_FENCE_RETURN_POINT,
    M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
    M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
    M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION,
    M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
}
_RALLY_COMMANDS = {M.MAV_CMD_NAV_RALLY_POINT}


@dataclass(frozen=True)
class MissionItem:
    """One stored item, as MISSION_ITEM_INT carries it (x/y in degE7 for global frames)."""

    seq: int
    frame: int
    command: int
    current: int
    autocontinue: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: int
    y: int
    z: float
    mission_type: int

    @property
    def is_global(self) -> bool:
        """Whether x/y are a position."""
        return self.frame in GLOBAL_FRAMES

    @property
    def lat_deg(self) -> float:
        return self.x * 1e-7

    @property
    def lon_deg(self) -> float:
        return self.y * 1e-7

    def alt_rel_m(self, home_alt_amsl_m: float) -> float:
        """The item's altitude above home, m."""
        return self.z if self.frame in RELATIVE_FRAMES else self.z - home_alt_amsl_m


@dataclass
class Plan:
    """A stored plan of one mission type and its id (a CRC32 of its items)."""

    items: list[MissionItem] = field(default_factory=list)
    plan_id: int = 0


@dataclass
class _Transfer:
    upload: bool
    mission_type: int
    partner: tuple[int, int]
    count: int
    next_seq: int = 0
    items: list[MissionItem] = field(default_factory=list)
    last_heard_s: float = 0.0
    last_request_s: float = 0.0
    retries: int = 0


def _item_from_msg(msg: mavlink.MAVLink_message, mission_type: int) -> MissionItem:
    x, y = msg.x, msg.y
    if msg.get_type() == "MISSION_ITEM" and msg.frame in GLOBAL_FRAMES:
        if not (math.isfinite(x) and math.isfinite(y)):
            x = y = 2**31 - 1  # out of range: refused by _validate
        else:
            x, y = round(x * 1e7), round(y * 1e7)  # the legacy float item carries degrees
    return MissionItem(
        msg.seq,
        msg.frame,
        msg.command,
        msg.current,
        msg.autocontinue,
        msg.param1,
        msg.param2,
        msg.param3,
        msg.param4,
        int(x),
        int(y),
        msg.z,
        mission_type,
    )


def _validate(item: MissionItem) -> int:
    """MAV_MISSION_RESULT for one item (MAV_MISSION_ACCEPTED if usable)."""
    if item.mission_type == FENCE and item.command not in _FENCE_COMMANDS:
        return mavlink.MAV_MISSION_UNSUPPORTED
    if item.mission_type == RALLY and item.command not in _RALLY_COMMANDS:
        return mavlink.MAV_MISSION_UNSUPPORTED
    if item.mission_type == MISSION and item.command in _FENCE_COMMANDS | _RALLY_COMMANDS:
        return mavlink.MAV_MISSION_UNSUPPORTED
    if item.frame not in GLOBAL_FRAMES and item.frame != _FRAME_MISSION:
        return mavlink.MAV_MISSION_UNSUPPORTED_FRAME
    if item.is_global and item.command != M.MAV_CMD_NAV_RETURN_TO_LAUNCH:  # no position
        if not (-90e7 <= item.x <= 90e7 and -180e7 <= item.y <= 180e7):
            return mavlink.MAV_MISSION_INVALID_PARAM5_X
        if not math.isfinite(item.z):
            return mavlink.MAV_MISSION_INVALID_PARAM7
    return mavlink.MAV_MISSION_ACCEPTED


def _plan_id(items: list[MissionItem]) -> int:
    crc = 0
    for it in items:
        crc = zlib.crc32(
            repr(
                (
                    it.frame,
                    it.command,
                    it.autocontinue,
                    it.param1,
                    it.param2,
                    it.param3,
                    it.param4,
                    it.x,
                    it.y,
                    it.z,
                )
            ).encode(),
            crc,
        )
    return crc or 1


class MissionServer:
    """Stores the three plans and runs the transfer state machine.

    home_item: where mission seq 0 is home (ArduPilot), the vehicle's home as a mission
    item; it replaces whatever a mission plan has at seq 0. None: seq 0 is an item.
    """

    def __init__(
        self,
        encoder: mavlink.MAVLink,
        emit: Callable[[mavlink.MAVLink_message], None],
        on_plan_replaced: Callable[[int], None],
        home_item: Callable[[], MissionItem] | None = None,
    ) -> None:
        self.plans = {t: Plan() for t in _TYPES}
        self._mav = encoder
        self._emit = emit
        self._on_replaced = on_plan_replaced
        self._home_item = home_item
        self._transfer: _Transfer | None = None
        # (partner, mission_type, count) of the last finished upload: a repeat of its final
        # item means the ground lost our ACK.
        self._last_upload: tuple[tuple[int, int], int, int] | None = None
        self.rejected_items = 0
        self.rerequests = 0

    @property
    def busy(self) -> bool:
        """Whether a transfer is in progress."""
        return self._transfer is not None

    def install(self, mission_type: int, items: list[MissionItem]) -> None:
        """Replace a plan directly (in-process use: the benchmark)."""
        self._replace(mission_type, items)

    # -- messages ----------------------------------------------------------------------

    def handle(self, msg: mavlink.MAVLink_message, now_s: float) -> None:
        """Process one mission-protocol message addressed to this vehicle."""
        kind = msg.get_type()
        partner = (msg.get_srcSystem(), msg.get_srcComponent())
        mission_type = getattr(msg, "mission_type", MISSION)
        if kind == "MISSION_COUNT":
            self._on_count(partner, msg.count, mission_type, now_s)
        elif kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            self._on_item(partner, msg, mission_type, now_s)
        elif kind == "MISSION_REQUEST_LIST":
            self._on_request_list(partner, mission_type, now_s)
        elif kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            self._on_request(partner, msg.seq, mission_type, now_s)
        elif kind == "MISSION_ACK":
            t = self._transfer
            if t is not None and t.partner == partner and t.mission_type == mission_type:
                self._transfer = None  # download finished, or the ground cancelled
        elif kind == "MISSION_CLEAR_ALL":
            self._on_clear(partner, mission_type)

    def _ack(self, partner: tuple[int, int], result: int, mission_type: int) -> None:
        self._emit(self._mav.mission_ack_encode(partner[0], partner[1], result, mission_type))

    def _request(self, t: _Transfer, now_s: float) -> None:
        self._emit(
            self._mav.mission_request_int_encode(
                t.partner[0], t.partner[1], t.next_seq, t.mission_type
            )
        )
        t.last_request_s = now_s

    def _on_count(
        self, partner: tuple[int, int], count: int, mission_type: int, now_s: float
    ) -> None:
        if mission_type not in _TYPES:
            self._ack(partner, mavlink.MAV_MISSION_UNSUPPORTED, mission_type)
            return
        t = self._transfer
        if t is not None and t.partner != partner:
            self._ack(partner, mavlink.MAV_MISSION_DENIED, mission_type)  # busy with another
            return
        if (
            t is not None
            and t.upload
            and t.mission_type == mission_type
            and t.count == count
            and t.next_seq == 0
        ):
            self._request(t, now_s)  # our first request was lost: send it again
            t.last_heard_s = now_s
            return
        if count > MAX_ITEMS:
            self._transfer = None
            self._ack(partner, mavlink.MAV_MISSION_NO_SPACE, mission_type)
            return
        if count == 0:
            self._transfer = None
            self._replace(mission_type, [])
            self._ack(partner, mavlink.MAV_MISSION_ACCEPTED, mission_type)
            return
        # a new upload (it restarts one from the same partner)
        self._transfer = _Transfer(True, mission_type, partner, count, last_heard_s=now_s)
        self._last_upload = None
        self._request(self._transfer, now_s)

    def _on_item(
        self,
        partner: tuple[int, int],
        msg: mavlink.MAVLink_message,
        mission_type: int,
        now_s: float,
    ) -> None:
        t = self._transfer
        if t is None or not t.upload or t.partner != partner or t.mission_type != mission_type:
            last = self._last_upload
            if t is None and last == (partner, mission_type, msg.seq + 1):
                self._ack(partner, mavlink.MAV_MISSION_ACCEPTED, mission_type)
            return
        t.last_heard_s = now_s
        if msg.seq != t.next_seq:
            if msg.seq > t.next_seq:
                self.rerequests += 1
                self._request(t, now_s)  # we missed one: ask for it now
            return  # a duplicate of one we have
        item = _item_from_msg(msg, mission_type)
        result = _validate(item)
        if result != mavlink.MAV_MISSION_ACCEPTED:
            self.rejected_items += 1
            self._transfer = None
            self._ack(partner, result, mission_type)
            return
        t.items.append(item)
        t.next_seq += 1
        t.retries = 0
        if t.next_seq < t.count:
            self._request(t, now_s)
            return
        self._transfer = None
        self._last_upload = (partner, mission_type, t.count)
        self._replace(mission_type, t.items)
        self._ack(partner, mavlink.MAV_MISSION_ACCEPTED, mission_type)

    def _on_request_list(self, partner: tuple[int, int], mission_type: int, now_s: float) -> None:
        if mission_type not in _TYPES:
            self._ack(partner, mavlink.MAV_MISSION_UNSUPPORTED, mission_type)
            return
        t = self._transfer
        if t is not None and t.partner != partner:
            self._ack(partner, mavlink.MAV_MISSION_DENIED, mission_type)
            return
        count = len(self.plans[mission_type].items)
        self._emit(self._mav.mission_count_encode(partner[0], partner[1], count, mission_type))
        self._transfer = (
            _Transfer(False, mission_type, partner, count, last_heard_s=now_s) if count else None
        )

    def _on_request(
        self, partner: tuple[int, int], seq: int, mission_type: int, now_s: float
    ) -> None:
        t = self._transfer
        if t is None or t.upload or t.partner != partner or t.mission_type != mission_type:
            return  # no download in progress: PX4 ignores these too
        t.last_heard_s = now_s
        items = self.plans[mission_type].items
        if not 0 <= seq < len(items):
            self._transfer = None
            self._ack(partner, mavlink.MAV_MISSION_INVALID_SEQUENCE, mission_type)
            return
        it = items[seq]
        self._emit(
            self._mav.mission_item_int_encode(
                partner[0],
                partner[1],
                it.seq,
                it.frame,
                it.command,
                it.current,
                it.autocontinue,
                it.param1,
                it.param2,
                it.param3,
                it.param4,
                it.x,
                it.y,
                it.z,
                mission_type,
            )
        )

    def _on_clear(self, partner: tuple[int, int], mission_type: int) -> None:
        if mission_type not in (*_TYPES, ALL):
            self._ack(partner, mavlink.MAV_MISSION_UNSUPPORTED, mission_type)
            return
        self._transfer = None
        for mt in _TYPES if mission_type == ALL else (mission_type,):
            self._replace(mt, [])
        self._ack(partner, mavlink.MAV_MISSION_ACCEPTED, mission_type)

    def _replace(self, mission_type: int, items: list[MissionItem]) -> None:
        items = list(items)
        if mission_type == MISSION and items and self._home_item is not None:
            items[0] = self._home_item()  # ArduPilot: seq 0 is home, whatever was sent
        self.plans[mission_type] = Plan(items, _plan_id(items) if items else 0)
        self._on_replaced(mission_type)

    # -- time --------------------------------------------------------------------------

    def tick(self, now_s: float) -> None:
        """Re-request missing items and time out a silent partner (link time, seconds)."""
        t = self._transfer
        if t is None:
            return
        if now_s - t.last_heard_s > TIMEOUT_S:
            self._transfer = None
            if t.upload:
                self._ack(t.partner, mavlink.MAV_MISSION_OPERATION_CANCELLED, t.mission_type)
            return
        if t.upload and now_s - t.last_request_s >= RETRY_S:
            t.retries += 1
            self.rerequests += 1
            self._request(t, now_s)
