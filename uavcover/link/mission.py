"""The mission protocol client: upload, download, verify, clear, set current.

As the spec says (mavlink.io services/mission): MISSION_COUNT, then the vehicle pulls each
item with MISSION_REQUEST_INT and ends with MISSION_ACK. The ground waits `ack_timeout_s`
(1500 ms) for the first answer and `item_timeout_s` (250 ms) for each later one, and
repeats what it last sent after each timeout, at most `retries` (5) times in a row
before it cancels -- while the vehicle stays silent; while its telemetry still arrives a
timeout is a lost packet and up to 4 x `retries` tries are made. Requests for an item
already sent are answered again (the item was lost); a request for an earlier item after
a later one is served too (the vehicle decides the order); a repeated final item draws
the ACK again from a vehicle that lost it. Any error ACK ends the transfer with a
`MissionTransferError` naming the MAV_MISSION_RESULT and the item it came after. An
upload is checked by downloading it back (`verify`).

ArduPilot keeps its home at mission seq 0: `for_autopilot` puts a home placeholder there
and the planned items from seq 1 (as MAVSDK's plan importer and Mission Planner do), the
vehicle stores its own home over the placeholder, so `verify(..., skip_home=True)`
compares everything but seq 0, and the mission is started from seq 1 (`first_seq`).

Longer than 400 lines on purpose: it is one protocol, and every transfer (upload,
download, clear, set current) runs on the same retry budget and `_ask` loop; split
apart, the timeouts of one exchange would live away from the others they must match.
"""

from __future__ import annotations

import dataclasses
import math
import struct
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from uavcover.errors import LinkError
from uavcover.link.connection import Link, Subscription
from uavcover.link.mav import mavlink, mission_result_name
from uavcover.mission.items import PLAIN_FRAME_OF, MissionItem

M = mavlink
MISSION = M.MAV_MISSION_TYPE_MISSION
FENCE = M.MAV_MISSION_TYPE_FENCE
RALLY = M.MAV_MISSION_TYPE_RALLY


def home_at_seq0(autopilot: int) -> bool:
    """Whether this autopilot (HEARTBEAT.autopilot) keeps its home at mission seq 0."""
    return autopilot == M.MAV_AUTOPILOT_ARDUPILOTMEGA


def first_seq(autopilot: int) -> int:
    """The seq a mission starts from on this autopilot: 1 on ArduPilot (0 is home), else 0."""
    return 1 if home_at_seq0(autopilot) else 0


def for_autopilot(
    items: Sequence[MissionItem], autopilot: int, home: tuple[float, float, float]
) -> list[MissionItem]:
    """The planned `items` as `autopilot` numbers a mission on the wire.

    ArduPilot (MAV_AUTOPILOT_ARDUPILOTMEGA): a home placeholder at seq 0 -- NAV_WAYPOINT in
    MAV_FRAME_GLOBAL_INT at `home` = (lat_deg, lon_deg, alt_amsl_m), current -- then the
    items renumbered from 1 (not current). The vehicle replaces the placeholder with its
    own home. Any other autopilot: the items renumbered from 0, the first one current.
    An empty mission stays empty (uploading it clears the vehicle's).
    """
    if not items:
        return []
    if not home_at_seq0(autopilot):
        return [dataclasses.replace(it, seq=i, current=int(i == 0)) for i, it in enumerate(items)]
    lat_deg, lon_deg, alt_amsl_m = home
    placeholder = MissionItem(
        0, M.MAV_FRAME_GLOBAL_INT, M.MAV_CMD_NAV_WAYPOINT, 1, 1, 0.0, 0.0, 0.0, 0.0,
        round(lat_deg * 1e7), round(lon_deg * 1e7), float(alt_amsl_m),
    )  # fmt: skip
    return [placeholder] + [
        dataclasses.replace(it, seq=i, current=0) for i, it in enumerate(items, start=1)
    ]


@dataclass(frozen=True)
class Timeouts:
    """The spec's mission protocol timing (QGC uses exactly these)."""

    ack_timeout_s: float = 1.5
    item_timeout_s: float = 0.25
    retries: int = 5


class MissionTransferError(LinkError):
    """A mission transfer that failed: the vehicle's MAV_MISSION_RESULT (or a timeout)."""

    def __init__(self, system_id: int, operation: str, result: str, seq: int | None, detail: str):
        self.system_id, self.operation, self.result, self.seq = system_id, operation, result, seq
        where = f" at item {seq}" if seq is not None else ""
        super().__init__(
            f"vehicle {system_id}: mission {operation} failed{where}: {result} ({detail})"
        )


#: While the vehicle is heard from (telemetry arrives), a timeout is a lost packet, not a
#: dead partner: it may be retried this many times `retries` in a row.
LOSSY_FACTOR = 4


class _Budget:
    """The retries of one exchange: `retries` in a row while the vehicle is silent, up to
    LOSSY_FACTOR times as many while it is heard from (the link drops, the vehicle lives)."""

    def __init__(self, link: Link, sysid: int, retries: int) -> None:
        self.link, self.sysid, self.retries = link, sysid, retries
        self.silent = self.misses = 0
        self.since = time.monotonic()

    def start(self) -> None:
        """A new wait begins now."""
        self.since = time.monotonic()

    def miss(self) -> bool:
        """The wait timed out; True while another try is allowed."""
        st = self.link.vehicles.get(self.sysid)
        heard = st is not None and st.last_message_mono_s >= self.since
        self.misses += 1
        self.silent = 0 if heard else self.silent + 1
        return self.silent <= self.retries and self.misses <= self.retries * LOSSY_FACTOR

    def hit(self) -> None:
        """An answer came: the counts start again."""
        self.silent = self.misses = 0


def _ask(
    link: Link,
    sysid: int,
    sub: Subscription,
    msg: mavlink.MAVLink_message,
    timeout_s: float,
    retries: int,
    wanted: Callable[[mavlink.MAVLink_message], bool] = lambda m: True,
) -> mavlink.MAVLink_message | None:
    """Send `msg` and wait (timeout_s per message) for an answer from the subscription
    `sub` that `wanted` accepts, sending again after each wait that times out while the
    retry budget (`_Budget`) lasts; the answer, or None."""
    budget = _Budget(link, sysid, retries)
    while True:
        link.send(msg, sysid)
        budget.start()
        while (m := sub.get(timeout_s)) is not None and not wanted(m):
            pass  # another item's answer (a late duplicate): keep waiting for ours
        if m is not None:
            return m
        if not budget.miss():
            return None


def _mission_msg(sysid: int, kinds: tuple[str, ...], mission_type: int, errors_only: bool = False):
    """A predicate for this vehicle's mission messages of these kinds; errors_only: only
    error ACKs (a download ignores the ACCEPTED a vehicle repeats for an upload's last item)."""

    def pred(m: mavlink.MAVLink_message) -> bool:
        return (
            m.get_srcSystem() == sysid
            and m.get_type() in kinds
            and getattr(m, "mission_type", 0) == mission_type
            and not (
                errors_only and m.get_type() == "MISSION_ACK" and m.type == M.MAV_MISSION_ACCEPTED
            )
        )

    return pred


def upload(
    link: Link,
    sysid: int,
    items: Sequence[MissionItem],
    mission_type: int = MISSION,
    timeouts: Timeouts = Timeouts(),
) -> int:
    """Upload `items` to vehicle `sysid`; returns the number of retransmissions it took."""
    if not items:
        clear(link, sysid, mission_type, timeouts)
        return 0
    count = len(items)
    kinds = ("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK")
    resent = 0
    with link.subscribe(_mission_msg(sysid, kinds, mission_type)) as sub:
        last = link.mav.mission_count_encode(sysid, 1, count, mission_type)
        link.send(last, sysid)
        timeout, highest, sent_seq = timeouts.ack_timeout_s, -1, None
        budget = _Budget(link, sysid, timeouts.retries)
        while True:
            budget.start()
            m = sub.get(timeout)
            if m is None:
                if not budget.miss():
                    _cancel(link, sysid, mission_type)
                    raise MissionTransferError(
                        sysid,
                        "upload",
                        "TIMEOUT",
                        sent_seq,
                        f"no answer after {timeouts.retries} retries",
                    )
                link.send(last, sysid)
                resent += 1
                continue
            budget.hit()
            if m.get_type() == "MISSION_ACK":
                if m.type == M.MAV_MISSION_ACCEPTED and highest == count - 1:
                    return resent
                if m.type == M.MAV_MISSION_ACCEPTED:
                    continue  # a stale ACK (an earlier upload's), not ours
                raise MissionTransferError(
                    sysid, "upload", mission_result_name(m.type), sent_seq, "refused by the vehicle"
                )
            seq = m.seq
            if not 0 <= seq < count:
                _cancel(link, sysid, mission_type)
                raise MissionTransferError(
                    sysid,
                    "upload",
                    "MAV_MISSION_INVALID_SEQUENCE",
                    seq,
                    f"vehicle asked for item {seq} of {count}",
                )
            if seq == sent_seq:
                resent += 1  # the vehicle asks again: our item was lost
            last = _item_msg(link, sysid, items[seq], seq, mission_type)
            link.send(last, sysid)
            sent_seq, highest = seq, max(highest, seq)
            timeout = timeouts.item_timeout_s


def _item_msg(link: Link, sysid: int, it: MissionItem, seq: int, mission_type: int):
    return link.mav.mission_item_int_encode(
        sysid,
        1,
        seq,
        it.frame,
        it.command,
        int(seq == 0),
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


def _cancel(link: Link, sysid: int, mission_type: int) -> None:
    link.send(
        link.mav.mission_ack_encode(sysid, 1, M.MAV_MISSION_OPERATION_CANCELLED, mission_type),
        sysid,
    )


def download(
    link: Link, sysid: int, mission_type: int = MISSION, timeouts: Timeouts = Timeouts()
) -> list[MissionItem]:
    """The vehicle's stored plan, item by item."""
    kinds = ("MISSION_COUNT", "MISSION_ACK")
    with link.subscribe(_mission_msg(sysid, kinds, mission_type, errors_only=True)) as sub:
        ask = link.mav.mission_request_list_encode(sysid, 1, mission_type)
        count_msg = _ask(link, sysid, sub, ask, timeouts.ack_timeout_s, timeouts.retries)
        if count_msg is None:
            raise MissionTransferError(sysid, "download", "TIMEOUT", None, "no MISSION_COUNT")
        if count_msg.get_type() == "MISSION_ACK":
            raise MissionTransferError(
                sysid, "download", mission_result_name(count_msg.type), None,
                "refused by the vehicle",
            )  # fmt: skip
    count = count_msg.count
    out: list[MissionItem] = []
    kinds = ("MISSION_ITEM_INT", "MISSION_ACK")
    with link.subscribe(_mission_msg(sysid, kinds, mission_type, errors_only=True)) as sub:
        for seq in range(count):
            ask = link.mav.mission_request_int_encode(sysid, 1, seq, mission_type)
            got = _ask(
                link, sysid, sub, ask, timeouts.item_timeout_s, timeouts.retries,
                wanted=lambda m, seq=seq: m.get_type() == "MISSION_ACK" or m.seq == seq,
            )  # fmt: skip
            if got is None:
                raise MissionTransferError(
                    sysid, "download", "TIMEOUT", seq, f"no answer after {timeouts.retries} retries"
                )
            if got.get_type() == "MISSION_ACK":
                raise MissionTransferError(
                    sysid, "download", mission_result_name(got.type), seq, "refused by the vehicle"
                )
            out.append(
                MissionItem(
                    got.seq,
                    got.frame,
                    got.command,
                    got.current,
                    got.autocontinue,
                    got.param1,
                    got.param2,
                    got.param3,
                    got.param4,
                    got.x,
                    got.y,
                    got.z,
                )
            )
    link.send(link.mav.mission_ack_encode(sysid, 1, M.MAV_MISSION_ACCEPTED, mission_type), sysid)
    return out


def _f32(v: float) -> float:
    return struct.unpack("<f", struct.pack("<f", v))[0]


def _same(a: float, b: float) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return _f32(a) == _f32(b)


def differences(
    sent: Sequence[MissionItem],
    stored: Sequence[MissionItem],
    skip_home: bool = False,
    compact: bool = False,
) -> list[str]:
    """What differs between two missions, item by item ([] when equal).

    skip_home: seq 0 is the vehicle's home, which it rewrites (ArduPilot): not compared.
    compact: the vehicle stores a compact form of each item (ArduPilot's AP_Mission) and
    downloads it back as such: a frame equals its _INT twin, and of the four params only
    param1 (e.g. a waypoint's hold time) is kept, so only it is compared.
    """
    if len(sent) != len(stored):
        return [f"{len(stored)} items stored, {len(sent)} sent"]
    out = []
    start = 1 if skip_home else 0
    twin = PLAIN_FRAME_OF if compact else {}  # (`mission.items`: a frame and its _INT twin)
    for a, b in zip(sent[start:], stored[start:], strict=True):
        same_frame = twin.get(a.frame, a.frame) == twin.get(b.frame, b.frame)
        if not same_frame:
            out.append(f"item {a.seq} frame: sent {a.frame}, stored {b.frame}")
        for name in ("command", "autocontinue", "x", "y"):
            if getattr(a, name) != getattr(b, name):
                out.append(
                    f"item {a.seq} {name}: sent {getattr(a, name)}, stored {getattr(b, name)}"
                )
        params = ("param1", "z") if compact else ("param1", "param2", "param3", "param4", "z")
        for name in params:
            if not _same(getattr(a, name), getattr(b, name)):
                out.append(
                    f"item {a.seq} {name}: sent {getattr(a, name)}, stored {getattr(b, name)}"
                )
    return out


def verify(
    link: Link,
    sysid: int,
    items: Sequence[MissionItem],
    timeouts: Timeouts = Timeouts(),
    skip_home: bool = False,
    compact: bool = False,
    mission_type: int = MISSION,
) -> None:
    """Download the plan back and compare it item by item; MissionTransferError if not equal.

    skip_home: seq 0 is home and not compared (ArduPilot; see `for_autopilot`); compact:
    the vehicle stores a compact form (ArduPilot; see `differences`); mission_type:
    MAV_MISSION_TYPE_MISSION, _FENCE or _RALLY.
    """
    stored = download(link, sysid, mission_type, timeouts)
    diffs = differences(items, stored, skip_home, compact)
    if diffs:
        raise MissionTransferError(sysid, "verify", "MISMATCH", None, "; ".join(diffs[:3]))


def upload_verified(
    link: Link,
    sysid: int,
    items: Sequence[MissionItem],
    timeouts: Timeouts = Timeouts(),
    skip_home: bool = False,
    compact: bool = False,
    mission_type: int = MISSION,
) -> int:
    """Upload, then verify (skip_home: not seq 0; compact: see `differences`) a plan of
    `mission_type`; the retransmissions it took."""
    resent = upload(link, sysid, items, mission_type, timeouts)
    verify(link, sysid, items, timeouts, skip_home, compact, mission_type)
    return resent


def upload_fence_verified(
    link: Link,
    sysid: int,
    items: Sequence[MissionItem],
    timeouts: Timeouts = Timeouts(),
    compact: bool = False,
) -> int:
    """Upload a geofence (MAV_MISSION_TYPE_FENCE: `mission.fence.fence_items`) and verify it
    by downloading it back; the retransmissions it took. The autopilot enforces it from
    then on (PX4: GF_ACTION; ArduPilot: FENCE_ACTION once FENCE_ENABLE is set)."""
    return upload_verified(link, sysid, items, timeouts, False, compact, FENCE)


def clear(
    link: Link, sysid: int, mission_type: int = MISSION, timeouts: Timeouts = Timeouts()
) -> None:
    """MISSION_CLEAR_ALL, retried until the vehicle ACKs."""
    with link.subscribe(_mission_msg(sysid, ("MISSION_ACK",), mission_type)) as sub:
        msg = link.mav.mission_clear_all_encode(sysid, 1, mission_type)
        m = _ask(link, sysid, sub, msg, timeouts.ack_timeout_s, timeouts.retries)
    if m is None:
        raise MissionTransferError(sysid, "clear", "TIMEOUT", None, "no MISSION_ACK")
    if m.type != M.MAV_MISSION_ACCEPTED:
        raise MissionTransferError(
            sysid, "clear", mission_result_name(m.type), None, "refused by the vehicle"
        )


def set_current(link: Link, sysid: int, seq: int, timeouts: Timeouts = Timeouts()) -> None:
    """Make item `seq` current (MAV_CMD_DO_SET_MISSION_CURRENT; waits for MISSION_CURRENT)."""
    from uavcover.link.commands import CommandError, command

    def current(m: mavlink.MAVLink_message) -> bool:
        return m.get_srcSystem() == sysid and m.get_type() == "MISSION_CURRENT" and m.seq == seq

    with link.subscribe(current) as sub:
        try:
            command(link, sysid, M.MAV_CMD_DO_SET_MISSION_CURRENT, float(seq), 0.0)
        except CommandError as err:
            raise MissionTransferError(sysid, "set current", err.result, seq, str(err)) from None
        if sub.get(timeouts.ack_timeout_s * (timeouts.retries + 1)) is None:
            raise MissionTransferError(sysid, "set current", "TIMEOUT", seq, "no MISSION_CURRENT")
