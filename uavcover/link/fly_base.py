"""What every `uavcover fly` mode shares: connections, the clock, coverage, losses, the log.

`Flight` is the ground side's counterpart of a PX4 navigator mode's base class. It owns
the machinery both modes use -- discovering the team on its links, the flight clock (the
vehicles' own), coverage from telemetry, loss detection (heartbeat and stall), the
monitor loop, the landings and the log -- and calls a mode's hooks:

- `_choose_planner()`: the planner's name, and the planner object if the mode decides
  in the air;
- `on_activation()`: once, after the team is found (plan and upload, or take off);
- `on_active(alive, newly_lost)`: every monitor tick while the run goes on; a mode
  returns an end reason to stop the run;
- `expects_progress(vehicle)`: whether a vehicle should be moving now (stall detection).

The modes are `fly_static.StaticFlight` and `fly_reactive.ReactiveFlight`; `fly.fly`
picks one by `FlyOptions.mode`.

Over 400 lines on purpose: the tick that both modes run (losses, what is sensed, the
battery reserve, relaunch, the ways home) reads and writes one team state; what stands
alone already lives apart (`discovery.py`, `obstacles.py`, `coverage.py`, `mission.py`).
"""

from __future__ import annotations

import concurrent.futures
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uavcover.errors import LinkError
from uavcover.link import commands as cmd
from uavcover.link import mission as mc
from uavcover.link.connection import Link, connect
from uavcover.link.coverage import CoverageTracker
from uavcover.link.discovery import Discovery, cells_of
from uavcover.link.envstate import flight_env
from uavcover.link.flightlog import FlightLog
from uavcover.link.mav import mavlink
from uavcover.link.telemetry import VehicleState
from uavcover.mission.endurance import RESERVE_PCT  # the plan's reserve: one figure
from uavcover.mission.fence import Fence, fence_items, mission_fence
from uavcover.mission.items import MAV_CMD_NAV_WAYPOINT, build_items
from uavcover.mission.load import Mission
from uavcover.mission.outdir import require_empty_dir
from uavcover.mission.plan import default_planner_factory, task_config
from uavcover.mission.route import route_home
from uavcover.mission.site import Site, build_site
from uavcover.record import LogSink

M = mavlink
#: Seconds between two monitor ticks (ground clock).
TICK_S = 0.02
#: A vehicle whose last fix was this close to a sensed obstacle (metres) when it fell
#: silent is reported as most likely lost to a collision.
COLLISION_M = 4.0
#: Seconds of flight in the air before the drain rate is trusted.
DRAIN_WATCH_S = 20.0
_RTL_ALT_M, _LAND_M_S = 30.0, 0.7  # PX4's defaults: RTL_RETURN_ALT, MPC_LAND_SPEED


@dataclass(frozen=True)
class FlyOptions:
    """How to fly (validated by the CLI)."""

    mode: str = "static"
    """static | reactive."""
    planner: str | None = None
    """Static: the planner flown (default the mission's first); reactive: the decision
    planner (default emac with the mission's policy, else frontier)."""
    time_limit_s: float = 3600.0
    """Flight seconds (vehicle clock) after which the run ends."""
    loss_timeout_s: float = 3.0
    """Ground seconds without a heartbeat after which a vehicle is lost."""
    stall_s: float = 60.0
    """Vehicle seconds without moving 1 m, while it should, after which it is lost."""
    land_timeout_s: float = 120.0
    """Ground seconds to wait for the landings at the end."""
    discover_timeout_s: float = 10.0
    timeouts: mc.Timeouts = field(default_factory=mc.Timeouts)
    signing_key: bytes | None = None
    max_replans: int = 6
    sense_obstacles: bool = True
    """Use the vehicles' OBSTACLE_DISTANCE (False: fly blind to it, as before sensing)."""
    sinks: tuple[LogSink, ...] = ()
    """Where the flight log also goes as it is written (`fly --live`: the WebSocket server);
    each must return at once, as it is called from the flight loop and the link threads."""


@dataclass
class FlightVehicle:
    """One team member as the ground sees it during a flight."""

    index: int
    vehicle_id: str
    sysid: int
    link: Link
    state: VehicleState
    boot0_ms: int | None = None
    lost: str = ""
    airborne: bool = False
    done: bool = False
    items: tuple = ()
    target: tuple[int, int] | None = None
    heading: tuple[int, int] = (0, 0)
    last_move_ms: int = 0
    last_move_pos: tuple[float, float] | None = None
    returning: bool = False
    """Sent home to keep its battery reserve (`Flight._check_reserve`)."""
    held: bool = False
    """Told to hold (static: its route crossed a sensed obstacle) until its next mission."""
    homing: str = ""
    """How it was sent home: "rtl" (straight), "mission" (a way home over free cells in
    `items`), "" not sent. `Flight._guard_homing` re-routes it when that crosses a
    newly sensed obstacle."""
    battery0: tuple[float, float] | None = None
    """(flight s, battery %) when it was first seen in the air: the drain is measured from it."""


@dataclass
class FlightResult:
    """The outcome of a flight (also the log's `uavcover.flight_outcome` metadata)."""

    mode: str
    planner: str
    log_path: Path
    out_dir: Path
    covered_fraction: float = 0.0
    completed: bool = False
    completion_s: float | None = None
    flight_s: float = 0.0
    losses: list[str] = field(default_factory=list)
    replans: int = 0
    distance_m: dict[str, float] = field(default_factory=dict)
    interrupted: bool = False
    end_reason: str = ""
    lost: list[dict[str, Any]] = field(default_factory=list)
    """Each vehicle lost: vehicle, flight seconds, why, metres from a sensed obstacle."""
    obstacles: dict[str, Any] = field(default_factory=dict)
    """What was sensed (`Discovery.outcome`)."""

    def outcome(self) -> dict[str, Any]:
        return {
            "mode": self.mode,
            "planner": self.planner,
            "covered_fraction": round(self.covered_fraction, 4),
            "completed": self.completed,
            "completion_s": None if self.completion_s is None else round(self.completion_s, 1),
            "flight_s": round(self.flight_s, 1),
            "losses": self.losses,
            "replans": self.replans,
            "distance_m": {k: round(v, 1) for k, v in self.distance_m.items()},
            "interrupted": self.interrupted,
            "end_reason": self.end_reason,
            "lost": self.lost,
            "obstacles": self.obstacles,
        }


StatusCallback = Callable[[list[dict[str, Any]], float, float], None]


class Flight:
    """One flight run, the part every mode shares; a mode subclass supplies the hooks.

    `run()` flies it and returns the `FlightResult`. See the module docstring.
    """

    def __init__(
        self,
        mission: Mission,
        urls: list[str],
        out_dir: Path,
        options: FlyOptions,
        meta: dict[str, str] | None = None,
        on_status: StatusCallback | None = None,
        on_tick: Callable[[float], None] | None = None,
    ) -> None:
        self.mission, self.urls, self.options = mission, urls, options
        self.out_dir = Path(out_dir)
        require_empty_dir(self.out_dir)
        self.on_status = on_status
        self.on_tick = on_tick
        self.site: Site = build_site(mission)
        self.config = task_config(mission, self.site)
        self._make = default_planner_factory(mission)
        self.planner_name, self._planner = self._choose_planner()
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.log_path = self.out_dir / "flight.mcap"
        meta = dict(meta or {})
        meta.update(mode=options.mode, planner=self.planner_name, links=" ".join(urls))
        self.log = FlightLog(self.log_path, mission, self.site, meta, options.sinks)
        self.result = FlightResult(options.mode, self.planner_name, self.log_path, self.out_dir)
        env = flight_env(
            self.config, self.site, list(self.site.sensors),
            [tuple(c) for c in self.site.starts], np.zeros(self.site.grid.shape, bool), 1,
        )  # fmt: skip
        self.tracker = CoverageTracker(mission, self.site, env.needed_map()[0])
        self.links: list[Link] = []
        self.vehicles: list[FlightVehicle] = []
        self.discovery = Discovery(self.site)
        self._homing_seen = 0  # the discovery version the ways home were last checked at
        self.newly_home: list[FlightVehicle] = []
        """Vehicles sent home this tick to keep their battery reserve (a mode re-plans)."""
        self.fence: Fence | None = None
        self._obstacles_logged = (0, 0.0)  # (discovery version, ground time) last logged

    # -- set-up --------------------------------------------------------------------------

    def _choose_planner(self) -> tuple[str, Any]:
        """(planner name, planner or None): the mode's choice from options and mission."""
        raise NotImplementedError

    def on_activation(self) -> None:
        """Once the team is found: get every vehicle going (the mode's start)."""
        raise NotImplementedError

    def on_active(self, alive: list[FlightVehicle], newly_lost: list[FlightVehicle]) -> str | None:
        """Every monitor tick while the run goes on; an end reason stops the run."""
        raise NotImplementedError

    def expects_progress(self, v: FlightVehicle) -> bool:
        """Whether `v` should be moving now: not moving 1 m for stall_s then is a loss."""
        return v.airborne and not v.done and v.state.armed

    def _connect(self) -> None:
        key = self.options.signing_key
        for url in self.urls:

            def on_frame(d: str, s: int, data: bytes, t: int, url: str = url) -> None:
                self.log.frame(url, d, s, data, t)

            self.links.append(connect(url, signing_key=key, on_frame=on_frame))
        n = len(self.mission.team)
        found: list[tuple[int, Link, VehicleState]] = []
        deadline = time.monotonic() + self.options.discover_timeout_s
        while time.monotonic() < deadline:
            by_id = {s: (s, lk, st) for lk in self.links for s, st in lk.vehicles.items()}
            found = [by_id[s] for s in sorted(by_id)]
            if len(found) >= n and all(st.fix is not None for _, _, st in found[:n]):
                break
            time.sleep(0.05)
        if len(found) < n:
            raise LinkError(
                f"found {len(found)} vehicle(s) on {', '.join(self.urls)}; the team has {n}"
            )
        for i, (sysid, link, st) in enumerate(found[:n]):
            v = FlightVehicle(i, self.mission.team[i].id, sysid, link, st)
            self.vehicles.append(v)
            # the ground does not use attitude: stop that stream to save the link
            link.send(
                link.mav.command_long_encode(
                    sysid, 1, M.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                    M.MAVLINK_MSG_ID_ATTITUDE, -1, 0, 0, 0, 0, 0,
                ),
                sysid,
            )  # fmt: skip
            self.log.say(f"{v.vehicle_id}: system id {sysid} on {link.url}")

    def _upload_fences(self) -> None:
        """Before anything arms, in every mode: the mission's geofence to every vehicle,
        verified by download (`mission.fence`: an inclusion polygon around the area, home,
        the launch points and where each vehicle stands -- so every transit lies inside --
        and the no-fly zones as exclusions). The autopilot then enforces it itself."""
        points = [self.mission.home] + [t.launch for t in self.mission.team]
        points += [(v.state.fix.lat_deg, v.state.fix.lon_deg) for v in self.vehicles if v.state.fix]
        self.fence = mission_fence(
            self.mission.area, self.mission.no_fly, points, margin_m=self.site.grid.cell_m
        )
        items = fence_items(self.fence)

        def upload(v: FlightVehicle) -> None:
            t0 = time.monotonic()
            compact = mc.home_at_seq0(v.state.autopilot)  # ArduPilot stores a compact form
            resent = mc.upload_fence_verified(
                v.link, v.sysid, items, self.options.timeouts, compact
            )
            self.log.say(
                f"{v.vehicle_id}: geofence uploaded and verified ({len(self.fence.inclusion)}"
                f"-vertex inclusion, {len(self.fence.exclusions)} exclusion zone(s), "
                f"{len(items)} items in {time.monotonic() - t0:.2f} s, {resent} resent)"
            )

        self._each(upload, self.vehicles)

    def _each(self, fn: Callable[[FlightVehicle], None], vehicles: list[FlightVehicle]) -> None:
        """Run fn for every vehicle at once; a failure marks that vehicle lost."""
        with concurrent.futures.ThreadPoolExecutor(max(1, len(vehicles))) as pool:
            futures = {pool.submit(fn, v): v for v in vehicles}
            for fut, v in futures.items():
                try:
                    fut.result()
                except LinkError as err:
                    self._lose(v, str(err))

    # -- the flight ----------------------------------------------------------------------

    def run(self) -> FlightResult:
        try:
            self._connect()
            self._upload_fences()
            self.on_activation()
            self._monitor()
            self._land_all(wait=True)
        except KeyboardInterrupt:
            self.result.interrupted = True
            self.result.end_reason = "interrupted (Ctrl-C)"
            self.log.say("interrupted: every vehicle told to RTL", "warning")
            self._land_all(wait=False)
        finally:
            self._finish()
        return self.result

    # -- monitoring ----------------------------------------------------------------------

    def _clock_starts(self) -> None:
        """Flight time counts from now (after planning), in each vehicle's clock."""
        self._tick()
        for v in self.vehicles:
            if v.state.fix is not None:
                v.boot0_ms = v.last_move_ms = v.state.fix.boot_ms

    def _flight_s(self) -> float:
        best = 0.0
        for v in self.vehicles:
            f = v.state.fix
            if f is not None and v.boot0_ms is not None and not v.lost:
                best = max(best, (f.boot_ms - v.boot0_ms) / 1000.0)
        return best

    def _tick(self) -> None:
        if self.on_tick is not None:
            self.on_tick(self._flight_s())
        for v in self.vehicles:
            if not self.options.sense_obstacles:
                v.state.take_scans()  # flying blind to the sensor: what it says is dropped
            new = self.discovery.take(v.vehicle_id, v.state, self._flight_s())
            if new:
                self.log.say(
                    f"{v.vehicle_id}: obstacle sensed in cell(s) {cells_of(new)}", "warning"
                )
            fixes = v.state.take_track()
            if not fixes:
                continue
            self.tracker.add(v.index, fixes)
            for f in fixes[:: max(1, len(fixes) // 4)]:
                self.log.fix(v.vehicle_id, f.lat_deg, f.lon_deg, f.alt_rel_m)
            last = fixes[-1]
            if last.alt_rel_m > 2.0:
                v.airborne = True
            pos = (last.lat_deg, last.lon_deg)
            if v.last_move_pos is None or _dist_m(v.last_move_pos, pos) > 1.0:
                v.last_move_pos, v.last_move_ms = pos, last.boot_ms
        if self.tracker.complete and self.result.completion_s is None:
            self.result.completion_s = self._flight_s()
            self.log.say(f"area covered after {self.result.completion_s:.1f} s of flight")

    def _check_losses(self) -> list[FlightVehicle]:
        newly = []
        for v in self.vehicles:
            if v.lost:
                continue
            age = v.state.heartbeat_age_s
            if age > self.options.loss_timeout_s:
                self._lose(v, f"no heartbeat for {age:.1f} s")
                newly.append(v)
                continue
            f = v.state.fix
            if (
                f is not None
                and self.expects_progress(v)
                and f.boot_ms - v.last_move_ms > self.options.stall_s * 1e3
            ):
                self._lose(v, f"no progress for {self.options.stall_s:g} s")
                newly.append(v)
            if v.airborne and v.state.on_ground:
                if not v.done:
                    self.log.say(f"{v.vehicle_id}: landed")
                v.done = True
                v.airborne = False  # until it takes off again (a re-plan may send it up)
        return newly

    def _lose(self, v: FlightVehicle, why: str) -> None:
        if v.lost:
            return
        age = v.state.heartbeat_age_s
        if age > self.options.loss_timeout_s and not why.startswith("no heartbeat"):
            why = f"no heartbeat for {age:.1f} s ({why})"  # what failed is a symptom of that
        f = v.state.fix
        near = math.inf if f is None else self.discovery.near_obstacle_m(f.lat_deg, f.lon_deg)
        if near <= COLLISION_M and why.startswith("no heartbeat"):
            why += f"; last fix {near:.1f} m from a sensed obstacle: most likely a collision"
        self.result.lost.append(
            {
                "vehicle": v.vehicle_id,
                "at_s": round(self._flight_s(), 1),
                "why": why,
                "near_obstacle_m": None if math.isinf(near) else round(near, 1),
            }
        )
        v.lost = why
        self.result.losses.append(f"{v.vehicle_id}: {why}")
        self.log.say(f"{v.vehicle_id} lost: {why}", "error")

    def _monitor(self) -> None:
        last_stats = 0.0
        while True:
            self._tick()
            newly = self._check_losses()
            alive = [v for v in self.vehicles if not v.lost]
            flight_s = self._flight_s()
            now = time.monotonic()
            if now - last_stats >= 0.5:
                self.log.stats(self.tracker, flight_s)
                self.log.coverage(self.tracker)
                self._log_obstacles()
                if self.on_status:
                    self.on_status(self._rows(), self.tracker.fraction, flight_s)
                last_stats = now
            if self.tracker.complete:
                self.result.end_reason = "area covered"
                break
            if not alive:
                self.result.end_reason = "no vehicle left"
                break
            if flight_s >= self.options.time_limit_s:
                self.result.end_reason = f"time limit ({self.options.time_limit_s:g} s)"
                break
            self.newly_home = self._check_reserve(alive)
            self._guard_homing()
            end = self.on_active(alive, newly)
            if end is not None:
                self.result.end_reason = end
                break
            time.sleep(TICK_S)
        self.log.stats(self.tracker, self._flight_s())
        self.log.coverage(self.tracker)

    def drain_pct_s(self, v: FlightVehicle) -> float | None:
        """`v`'s measured battery drain in the air (percent per flight second), or None
        before DRAIN_WATCH_S of flight."""
        f, pct = v.state.fix, v.state.battery_pct
        if v.battery0 is None or f is None or v.boot0_ms is None or math.isnan(pct):
            return None
        t = (f.boot_ms - v.boot0_ms) / 1000.0
        t0, pct0 = v.battery0
        if t - t0 < DRAIN_WATCH_S or pct0 <= pct:
            return None
        return (pct0 - pct) / (t - t0)

    def endurance_s(self, v: FlightVehicle) -> float | None:
        """Flight seconds `v` has left above its reserve at the measured drain, or None."""
        rate = self.drain_pct_s(v)
        if rate is None:
            return None
        return max(0.0, (v.state.battery_pct - RESERVE_PCT) / rate)

    def _check_reserve(self, alive: list[FlightVehicle]) -> list[FlightVehicle]:
        """Send home every vehicle whose battery, less what the way home costs at its
        measured drain, would fall below RESERVE_PCT (before the autopilot's own low-battery
        failsafe, which would land it with nothing left to give). The vehicles sent."""
        out = []
        for v in alive:
            f, pct = v.state.fix, v.state.battery_pct
            if f is None or math.isnan(pct) or v.returning or not v.airborne:
                continue
            if v.battery0 is None and v.boot0_ms is not None:
                v.battery0 = ((f.boot_ms - v.boot0_ms) / 1000.0, pct)
            rate = self.drain_pct_s(v)
            if rate is None:
                continue
            launch = self.mission.team[v.index].launch
            # the way home: straight at cruise (a detour over free cells is at most a few
            # cells longer; the 1.3 covers it and the wind), an RTL's climb to its return
            # altitude (PX4's RTL_RETURN_ALT is 30 m by default) and the landing, slow near
            # the ground (PX4's MPC_LAND_SPEED 0.7 m/s)
            home_s = 1.3 * _dist_m((f.lat_deg, f.lon_deg), launch) / self.mission.speed_m_s
            home_s += max(f.alt_rel_m, _RTL_ALT_M) / _LAND_M_S + 10.0
            if pct - rate * home_s > RESERVE_PCT:
                continue
            v.returning, v.done = True, True
            self.log.say(
                f"{v.vehicle_id}: battery {pct:.0f} %, {rate * home_s:.0f} % to get home: "
                f"home now to keep the {RESERVE_PCT:g} % reserve",
                "warning",
            )
            try:
                if not self._way_home(v):
                    cmd.rtl(v.link, v.sysid)
                    v.homing = "rtl"
            except LinkError as err:
                self._lose(v, str(err))
            out.append(v)
        return out

    def _log_obstacles(self, force: bool = False) -> None:
        """The sensed obstacles on /fly/obstacles when they changed (at most once a second)."""
        version, at = self._obstacles_logged
        now = time.monotonic()
        if self.discovery.version != version and (force or now - at >= 1.0):
            self.log.obstacles(self.discovery.geojson())
            self._obstacles_logged = (self.discovery.version, now)

    def _rows(self) -> list[dict[str, Any]]:
        rows = []
        for v in self.vehicles:
            s = v.state.snapshot()
            s["vehicle"] = v.vehicle_id
            s["status"] = f"lost ({v.lost})" if v.lost else ("done" if v.done else "flying")
            rows.append(s)
        return rows

    def _cell_of(self, v: FlightVehicle) -> tuple[int, int]:
        f = v.state.fix
        if f is None:
            return tuple(int(x) for x in self.site.starts[v.index])
        r, c = self.tracker.position(f.lat_deg, f.lon_deg)
        return math.floor(r), math.floor(c)

    # -- the end -------------------------------------------------------------------------

    def _land_all(self, wait: bool) -> None:
        # a vehicle lost for lack of progress may still hear us: send it home too
        flying = [
            v
            for v in self.vehicles
            if not v.state.on_ground and v.state.heartbeat_age_s < self.options.loss_timeout_s
        ]

        def go_home(v: FlightVehicle) -> None:
            if wait and self._way_home(v):
                return
            cmd.rtl(v.link, v.sysid)
            v.homing = "rtl"
            self.log.say(f"{v.vehicle_id}: RTL")

        self._each(go_home, flying)
        if not wait:
            return
        deadline = time.monotonic() + self.options.land_timeout_s
        while time.monotonic() < deadline:
            self._tick()
            self._check_losses()
            self._guard_homing()
            if all(
                v.state.on_ground or v.state.heartbeat_age_s > self.options.loss_timeout_s
                for v in self.vehicles
            ):
                break
            time.sleep(TICK_S)
        self.log.say("every vehicle landed or lost")

    def _way_home(self, v: FlightVehicle) -> bool:
        """Where the straight RTL from `v` would cross a no-fly zone or a sensed obstacle:
        upload and fly a mission home over free cells instead (its RTL item then lands
        it). False where the straight return is clear (or `v` is off the grid)."""
        known = self.discovery.known_site()
        cell = self._cell_of(v)
        if not (0 <= cell[0] < known.grid.rows and 0 <= cell[1] < known.grid.cols):
            return False
        launch = self.mission.team[v.index].launch
        home_cell = tuple(int(c) for c in self.site.starts[v.index])
        path = route_home(np.array([cell]), known, home_cell, launch)
        if len(path) == 1:
            return False
        items, _ = build_items(
            path, self.site.grid, launch, self.mission.altitude_m, self.mission.speed_m_s
        )
        autopilot = v.state.autopilot
        wire = mc.for_autopilot(items, autopilot, (*launch, v.state.home_alt_amsl_m or 0.0))
        skip = mc.home_at_seq0(autopilot)
        mc.upload_verified(v.link, v.sysid, wire, self.options.timeouts, skip, compact=skip)
        mc.set_current(v.link, v.sysid, mc.first_seq(autopilot), self.options.timeouts)
        cmd.start_mission(v.link, v.sysid)
        v.items, v.homing = items, "mission"
        self.log.say(
            f"{v.vehicle_id}: home over {len(path) - 1} free cells (the straight return "
            "crosses a no-fly zone or a sensed obstacle)"
        )
        return True

    def route_crosses(self, v: FlightVehicle, straight_home: bool = False) -> bool:
        """Whether what `v` has still to fly -- from where it is through the waypoints of
        its mission still ahead (none if `straight_home`: an RTL) and home -- enters a
        sensed cell."""
        f = v.state.fix
        if f is None:
            return False
        wps: list = []
        if not straight_home:
            # MISSION_CURRENT's seq counts ArduPilot's home at seq 0; our items do not
            seq = v.state.mission_seq - mc.first_seq(v.state.autopilot)
            wps = [it for it in v.items if it.command == MAV_CMD_NAV_WAYPOINT and it.seq >= seq]
        launch = self.mission.team[v.index].launch
        lat = [f.lat_deg] + [w.lat_deg for w in wps] + [launch[0]]
        lon = [f.lon_deg] + [w.lon_deg for w in wps] + [launch[1]]
        rc = np.array([self.tracker.position(a, b) for a, b in zip(lat, lon, strict=True)])
        return self.discovery.crosses(rc)

    def _guard_homing(self) -> None:
        """A vehicle on its way home whose way now crosses a newly sensed obstacle: hold,
        then home over the free cells known now. (The straight RTL crosses ground nobody
        has sensed; the vehicle's sensor sees 2.5 cells ahead, time enough to stop.)"""
        if self.discovery.version == self._homing_seen:
            return
        self._homing_seen = self.discovery.version
        for v in self.vehicles:
            if not v.homing or v.lost or v.state.on_ground:
                continue
            if not self.route_crosses(v, straight_home=v.homing == "rtl"):
                continue
            try:
                cmd.set_mode(v.link, v.sysid, "HOLD")
                self.log.say(f"{v.vehicle_id}: hold (its way home crosses a sensed obstacle)")
                if not self._way_home(v):
                    cmd.rtl(v.link, v.sysid)
                    v.homing = "rtl"
            except LinkError as err:
                self._lose(v, str(err))

    def _finish(self) -> None:
        r = self.result
        r.covered_fraction = self.tracker.fraction
        r.completed = self.tracker.complete
        # flight time of the whole team, the lost included (all lost: when the last fell)
        ends = [
            (v.state.fix.boot_ms - v.boot0_ms) / 1000.0
            for v in self.vehicles
            if v.state.fix is not None and v.boot0_ms is not None
        ]
        r.flight_s = max([self._flight_s(), *ends])
        r.distance_m = {v.vehicle_id: self.tracker.path_m.get(v.index, 0.0) for v in self.vehicles}
        r.obstacles = self.discovery.outcome()
        self._log_obstacles(force=True)
        self.log.say(
            f"flight ended ({r.end_reason}): coverage {r.covered_fraction:.3f}, "
            f"{len(r.losses)} lost, {r.replans} re-plans"
        )
        self.log.finish(r.outcome())
        for link in self.links:
            link.close()


def _dist_m(a: tuple[float, float], b: tuple[float, float]) -> float:
    dn = (b[0] - a[0]) * 111_320.0
    de = (b[1] - a[1]) * 111_320.0 * math.cos(math.radians(a[0]))
    return math.hypot(dn, de)
