"""`uavcover fly`: upload and fly a planned mission over MAVLink, react, record.

Modes:

- static: plan as `uavcover plan` does (with the flown planner), upload each vehicle's
  mission, verify it by downloading it back, set its first item current, arm, start (the
  mission's NAV_TAKEOFF is the takeoff), monitor. On ArduPilot (HEARTBEAT.autopilot) the
  mission goes up with a home placeholder at seq 0 and the plan from seq 1
  (`mission.for_autopilot`), seq 0 is left out of the verification, seq 1 is made
  current, and the vehicle arms in GUIDED and starts with AUTO + MISSION_START.
- reactive: arm, take off to the mission altitude, switch to offboard; then each decision
  step the ground maps each vehicle's reported position to its cell, builds the
  planner's environment from what the team has actually covered (`envstate`), runs the
  planner (the learned policy, or any registered planner) and streams each vehicle its
  next cell centre as a position target. A vehicle gets its next cell as soon as it is
  within 0.4 cell of its target (the others fly on), every vehicle after three
  cell-flight times without one.

Coverage is measured from telemetry (`coverage`). A vehicle is lost after
`loss_timeout_s` ground seconds without a heartbeat, or `stall_s` vehicle seconds without
moving while it should. Static mode then re-plans every uncovered cell among the
remaining vehicles and uploads their new missions (also when every mission is done and
cells are still uncovered); reactive mode simply plans without it from the next step.
The run ends when the area is covered, when no vehicle is left or at the time limit;
then every vehicle still flying is told to RTL and the ground waits for the landings.
Ctrl-C does the same without waiting for the landings.

Flight times are in the vehicles' clock (GLOBAL_POSITION_INT.time_boot_ms), which runs at
the simulator's speed-up, so they compare across speed-ups.
"""

from __future__ import annotations

import concurrent.futures
import math
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy import ndimage

from uavcover.env.actions import DELTAS
from uavcover.env.rollout import collect
from uavcover.errors import LinkError, MissionError
from uavcover.link import commands as cmd
from uavcover.link import mission as mc
from uavcover.link.connection import Link, connect
from uavcover.link.coverage import CoverageTracker
from uavcover.link.envstate import flight_env, free_cells
from uavcover.link.flightlog import FlightLog
from uavcover.link.mav import mavlink
from uavcover.link.telemetry import VehicleState
from uavcover.mission.items import VehicleMission, build_items
from uavcover.mission.load import Mission
from uavcover.mission.plan import default_planner_factory, plan_mission, task_config
from uavcover.mission.safety import check_missions
from uavcover.mission.site import Site, build_site

M = mavlink
_TICK_S = 0.02
_ACTION_OF = {(int(d[0]), int(d[1])): a for a, d in enumerate(DELTAS)}
#: A reactive vehicle is at its target cell within this many cells of the centre.
REACHED_CELLS = 0.4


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


@dataclass
class _Vehicle:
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
        }


StatusCallback = Callable[[list[dict[str, Any]], float, float], None]


class Flight:
    """One flight run; `run()` flies it. See the module docstring."""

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
        if options.mode not in ("static", "reactive"):
            raise MissionError(f"--mode: {options.mode!r} is not static or reactive")
        self.mission, self.urls, self.options = mission, urls, options
        self.out_dir = Path(out_dir)
        if self.out_dir.exists() and any(self.out_dir.iterdir()):
            raise MissionError(f"{self.out_dir}: exists and is not empty; choose another --out")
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
        self.log = FlightLog(self.log_path, mission, self.site, meta)
        self.result = FlightResult(options.mode, self.planner_name, self.log_path, self.out_dir)
        env = flight_env(
            self.config, self.site, list(self.site.sensors),
            [tuple(c) for c in self.site.starts], np.zeros(self.site.grid.shape, bool), 1,
        )  # fmt: skip
        self.tracker = CoverageTracker(mission, self.site, env.needed_map()[0])
        if self._planner is not None:
            # Decisions before any vehicle flies (the whole team, and a team of one as after
            # losses): compiled code (numba) is built now, not in the air, where a pause of
            # seconds is a vehicle that stops progressing.
            for team in {len(self.site.starts), 1}:
                warm = flight_env(
                    self.config, self.site, list(self.site.sensors)[:team],
                    [tuple(c) for c in self.site.starts][:team],
                    np.zeros(self.site.grid.shape, bool), 1,
                )  # fmt: skip
                self._planner.reset(warm)
                self._planner(warm)
        self.links: list[Link] = []
        self.vehicles: list[_Vehicle] = []

    # -- set-up --------------------------------------------------------------------------

    def _choose_planner(self) -> tuple[str, Any]:
        name = self.options.planner
        if self.options.mode == "static":
            name = name or self.mission.planners[0]
            return name, None
        if name is not None:
            return name, self._make(name)
        try:
            return "emac", self._make("emac")
        except MissionError:
            return "frontier", self._make("frontier")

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
            v = _Vehicle(i, self.mission.team[i].id, sysid, link, st)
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

    def _each(self, fn: Callable[[_Vehicle], None], vehicles: list[_Vehicle]) -> None:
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
            if self.options.mode == "static":
                self._start_static()
            else:
                self._start_reactive()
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

    def _start_static(self) -> None:
        self.log.say(f"planning with {self.planner_name}")
        result = plan_mission(self.mission, self.out_dir / "plan", planners=[self.planner_name])
        run = result.runs[self.planner_name]
        self.log.plans({self.planner_name: run.missions})
        for v, m in zip(self.vehicles, run.missions, strict=True):
            v.items = m.items
        self._clock_starts()
        self._each(self._upload_and_start, self.vehicles)

    def _upload_and_start(self, v: _Vehicle) -> None:
        t0 = time.monotonic()
        autopilot = v.state.autopilot
        launch = self.mission.team[v.index].launch
        home = (launch[0], launch[1], v.state.home_alt_amsl_m or 0.0)
        wire = mc.for_autopilot(v.items, autopilot, home)
        skip_home = mc.home_at_seq0(autopilot)
        resent = mc.upload_verified(
            v.link, v.sysid, wire, self.options.timeouts, skip_home, compact=skip_home
        )
        self.log.say(
            f"{v.vehicle_id}: uploaded and verified {len(v.items)} items"
            + (" after home at seq 0" if skip_home else "")
            + f" in {time.monotonic() - t0:.2f} s ({resent} resent)"
        )
        mc.set_current(v.link, v.sysid, mc.first_seq(autopilot), self.options.timeouts)
        if not v.state.armed:
            cmd.arm_for_flight(v.link, v.sysid)
            self.log.say(f"{v.vehicle_id}: armed")
        cmd.start_mission(v.link, v.sysid)
        v.done = False
        # progress counts from the new mission: a vehicle that waited on the ground for
        # it has not moved for a while, and that is not a stall
        if v.state.fix is not None:
            v.last_move_ms, v.last_move_pos = v.state.fix.boot_ms, None
        self.log.say(f"{v.vehicle_id}: mode MISSION")

    def _start_reactive(self) -> None:
        self.log.say(f"reactive flight, decisions by {self.planner_name}")
        alt = self.mission.altitude_m

        def launch(v: _Vehicle) -> None:
            cmd.arm_for_flight(v.link, v.sysid)
            self.log.say(f"{v.vehicle_id}: armed")
            cmd.takeoff(v.link, v.sysid, alt)
            cmd.change_speed(v.link, v.sysid, self.mission.speed_m_s)
            self.log.say(f"{v.vehicle_id}: taking off to {alt:g} m")

        self._clock_starts()
        self._each(launch, self.vehicles)
        deadline = time.monotonic() + self.options.land_timeout_s
        while time.monotonic() < deadline:
            self._tick()
            flying = [v for v in self.vehicles if not v.lost]
            if all(v.state.fix and v.state.fix.alt_rel_m >= alt - 1.0 for v in flying):
                break
            time.sleep(_TICK_S)
        for v in self.vehicles:
            if not v.lost:
                v.target = self._cell_of(v)
        self._stream_targets()

        def offboard(v: _Vehicle) -> None:
            cmd.set_mode(v.link, v.sysid, "OFFBOARD")
            self.log.say(f"{v.vehicle_id}: mode OFFBOARD")

        self._each(offboard, [v for v in self.vehicles if not v.lost])
        self._decide_at = 0.0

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

    def _check_losses(self) -> list[_Vehicle]:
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
            should_move = v.airborne and not v.done and v.state.armed
            if self.options.mode == "reactive":
                should_move = should_move and v.target is not None and not self._reached(v)
            if (
                f is not None
                and should_move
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

    def _lose(self, v: _Vehicle, why: str) -> None:
        if v.lost:
            return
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
            if self.options.mode == "static":
                all_done = all(v.done for v in alive)
                if newly or all_done:
                    if self.result.replans >= self.options.max_replans:
                        if all_done:
                            self.result.end_reason = "missions flown, re-plan limit reached"
                            break
                    else:
                        self._replan(alive, "vehicle lost" if newly else "missions flown")
            else:
                self._reactive_step(alive)
                self._stream_targets()
            time.sleep(_TICK_S)
        self.log.stats(self.tracker, self._flight_s())
        self.log.coverage(self.tracker)

    def _rows(self) -> list[dict[str, Any]]:
        rows = []
        for v in self.vehicles:
            s = v.state.snapshot()
            s["vehicle"] = v.vehicle_id
            s["status"] = f"lost ({v.lost})" if v.lost else ("done" if v.done else "flying")
            rows.append(s)
        return rows

    # -- static re-plan ------------------------------------------------------------------

    def _cell_of(self, v: _Vehicle) -> tuple[int, int]:
        f = v.state.fix
        if f is None:
            return tuple(int(x) for x in self.site.starts[v.index])
        r, c = self.tracker.position(f.lat_deg, f.lon_deg)
        return math.floor(r), math.floor(c)

    def _replan(self, alive: list[_Vehicle], why: str) -> None:
        self.result.replans += 1
        uncovered = int(self.tracker.uncovered().sum())
        self.log.say(
            f"re-plan {self.result.replans} ({why}): {uncovered} uncovered cells among "
            + ", ".join(v.vehicle_id for v in alive),
            "warning",
        )
        used, episodes = self._replan_paths(alive)
        missions = []
        for v, path in zip(alive, episodes.paths(0), strict=True):
            launch = self.mission.team[v.index].launch
            items, cells = build_items(
                path, self.site.grid, launch, self.mission.altitude_m, self.mission.speed_m_s
            )
            # in the air it flies on from where it is (its takeoff item only climbs there)
            f = v.state.fix
            start = (f.lat_deg, f.lon_deg) if v.airborne and f is not None else None
            missions.append(VehicleMission(v.vehicle_id, v.sysid, items, cells, launch, start))
        name = f"{used}-replan-{self.result.replans}"
        try:  # a re-plan meets the same safety check as the plan before it is uploaded
            check_missions(
                name, missions, self.site, episodes.trail[0], episodes.trail_active[0],
                self.mission.min_altitude_m, self.mission.max_altitude_m, self.mission.max_items,
            )  # fmt: skip
        except MissionError as err:
            self.log.say(f"re-plan {self.result.replans} not uploaded: {err}", "error")
            return
        for v, m in zip(alive, missions, strict=True):
            v.items = m.items
        self.log.plans({name: missions})
        self._each(self._upload_and_start, alive)

    def _replan_paths(self, alive: list[_Vehicle]) -> tuple[str, Any]:
        """Plan the uncovered cells among `alive` with the flown planner; if its plan does
        not cover them within max_steps, with the mission's other planners in order (then
        frontier): a field crew would rather fly another planner's full plan than one
        that leaves cells unseen. Returns (planner used, its episodes)."""
        names = [self.planner_name] + [
            n for n in [*self.mission.planners, "frontier"] if n != self.planner_name
        ]
        best = None
        for name in dict.fromkeys(names):
            env = flight_env(
                self.config, self.site, [self.site.sensors[v.index] for v in alive],
                [self._cell_of(v) for v in alive], self.tracker.covered, self.mission.max_steps,
            )  # fmt: skip
            planner = self._make(name)
            planner.reset(env)
            while not env.done.all():
                env.step(planner(env))
            left = int(env.remaining[0])
            if best is None or left < best[0]:
                best = (left, name, collect(env, np.array([env.t])))
            if left == 0:
                break
            self.log.say(
                f"re-plan {self.result.replans} with {name} leaves {left} cells unseen after "
                f"{env.t} steps; trying the next planner",
                "warning",
            )
        assert best is not None
        return best[1], best[2]

    # -- reactive ------------------------------------------------------------------------

    def _reached(self, v: _Vehicle) -> bool:
        f = v.state.fix
        if f is None or v.target is None:
            return False
        r, c = self.tracker.position(f.lat_deg, f.lon_deg)
        dr, dc = r - v.target[0] - 0.5, c - v.target[1] - 0.5
        if math.hypot(dr, dc) <= REACHED_CELLS:
            return True
        # flying on towards the cell beyond: past the target's centre counts as reached
        return v.heading != (0, 0) and dr * v.heading[0] + dc * v.heading[1] >= 0

    def _reactive_step(self, alive: list[_Vehicle]) -> None:
        """Decide for the vehicles at their targets (all of them after a step's timeout).

        The env holds every remaining vehicle on its current target cell (where the ones
        still on their way will be), so the decision for one vehicle knows where the
        others go; only the vehicles that arrived get a new target, the others fly on.
        """
        flight_s = self._flight_s()
        timed_out = flight_s >= self._decide_at
        ready = alive if timed_out else [v for v in alive if self._reached(v)]
        if not ready:
            return
        self._decide_at = flight_s + 3 * self.site.grid.cell_m / self.mission.speed_m_s
        ready_ids = {v.sysid for v in ready}
        # the vehicles deciding are where they are; the others where they are going
        cells = [
            self._cell_of(v) if v.sysid in ready_ids or v.target is None else v.target
            for v in alive
        ]
        env = flight_env(
            self.config, self.site, [self.site.sensors[v.index] for v in alive], cells,
            self.tracker.covered, self.mission.max_steps,
            [_ACTION_OF.get(v.heading, 0) for v in alive],
        )  # fmt: skip
        if env.done.all():
            return
        self._planner.reset(env)
        actions = np.asarray(self._planner(env))[0]
        free = free_cells(self.site)
        pos = env.pos[0]
        taken = {
            (int(p[0]), int(p[1]))
            for v, p in zip(alive, pos, strict=True)
            if v.sysid not in ready_ids
        }
        for v, a, p in zip(alive, actions, pos, strict=True):
            here = (int(p[0]), int(p[1]))
            if v.sysid not in ready_ids:
                v.target = here
                continue
            nxt = (here[0] + int(DELTAS[a][0]), here[1] + int(DELTAS[a][1]))
            inside = 0 <= nxt[0] < free.shape[0] and 0 <= nxt[1] < free.shape[1]
            if nxt in taken or not inside or not free[nxt] or nxt == here:
                # stay, or a refused move, while cells are uncovered: head for the nearest
                nxt = self._toward_uncovered(v, here, taken)
            taken.add(nxt)
            v.heading = (nxt[0] - here[0], nxt[1] - here[1])
            v.target = nxt

    def _toward_uncovered(
        self, v: _Vehicle, here: tuple[int, int], taken: set[tuple[int, int]]
    ) -> tuple[int, int]:
        """The first move of a shortest free path to a cell from which this vehicle's
        footprint sees an uncovered cell (here, if none is reachable or here is one)."""
        k = self.site.sensors[v.index]
        useful = ndimage.binary_dilation(
            self.tracker.uncovered(), structure=np.ones((k, k), bool)
        ) & free_cells(self.site)
        if useful[here]:
            return here
        free = free_cells(self.site)
        h, w = free.shape
        prev: dict[tuple[int, int], tuple[int, int]] = {here: here}
        queue = deque([here])
        while queue:
            cell = queue.popleft()
            if useful[cell]:
                while prev[cell] != here:
                    cell = prev[cell]
                return cell if cell not in taken else here
            for dr, dc in DELTAS[1:]:
                r, c = cell[0] + int(dr), cell[1] + int(dc)
                if not (0 <= r < h and 0 <= c < w) or (r, c) in prev or not free[r, c]:
                    continue
                if dr and dc and not (free[cell[0] + dr, cell[1]] and free[cell[0], cell[1] + dc]):
                    continue
                prev[(r, c)] = cell
                queue.append((r, c))
        return here

    def _stream_targets(self) -> None:
        """Stream each vehicle's position target: the centre of its target cell, or, while
        it moves, of the cell beyond it in the same direction (when that cell is free), so
        that it does not brake before every cell; the next decision comes before it."""
        alt = self.mission.altitude_m
        free = free_cells(self.site)
        h, w = free.shape
        for v in self.vehicles:
            if v.lost or v.target is None:
                continue
            aim = v.target
            beyond = (aim[0] + v.heading[0], aim[1] + v.heading[1])
            if v.heading != (0, 0) and 0 <= beyond[0] < h and 0 <= beyond[1] < w and free[beyond]:
                aim = beyond
            lat, lon = self.site.grid.cell_to_geo(np.array([aim]))[0]
            cmd.position_target(v.link, v.sysid, float(lat), float(lon), alt)

    # -- the end -------------------------------------------------------------------------

    def _land_all(self, wait: bool) -> None:
        # a vehicle lost for lack of progress may still hear us: send it home too
        flying = [
            v
            for v in self.vehicles
            if not v.state.on_ground and v.state.heartbeat_age_s < self.options.loss_timeout_s
        ]

        def go_home(v: _Vehicle) -> None:
            cmd.rtl(v.link, v.sysid)
            self.log.say(f"{v.vehicle_id}: RTL")

        self._each(go_home, flying)
        if not wait:
            return
        deadline = time.monotonic() + self.options.land_timeout_s
        while time.monotonic() < deadline:
            self._tick()
            self._check_losses()
            if all(
                v.state.on_ground or v.state.heartbeat_age_s > self.options.loss_timeout_s
                for v in self.vehicles
            ):
                break
            time.sleep(_TICK_S)
        self.log.say("every vehicle landed or lost")

    def _finish(self) -> None:
        r = self.result
        r.covered_fraction = self.tracker.fraction
        r.completed = self.tracker.complete
        r.flight_s = self._flight_s()
        r.distance_m = {v.vehicle_id: self.tracker.path_m.get(v.index, 0.0) for v in self.vehicles}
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


def fly(
    mission: Mission,
    urls: list[str],
    out_dir: str | Path,
    options: FlyOptions = FlyOptions(),
    meta: dict[str, str] | None = None,
    on_status: StatusCallback | None = None,
    on_tick: Callable[[float], None] | None = None,
) -> FlightResult:
    """Fly `mission` with the vehicles on `urls`; write out_dir/flight.mcap (see the module).

    on_status(rows, coverage, flight_s) twice a second (the display); on_tick(flight_s)
    every monitor tick (the CLI injects simulator faults at flight times with it).
    """
    return Flight(mission, urls, Path(out_dir), options, meta, on_status, on_tick).run()
