"""Static flight: upload each vehicle's planned mission, monitor it, re-plan around losses.

On activation the mission is planned as `uavcover plan` does (with the flown planner),
each vehicle's mission is uploaded and verified by downloading it back, its first item
made current, the vehicle armed and started (the mission's NAV_TAKEOFF is the takeoff).
On ArduPilot (HEARTBEAT.autopilot) the mission goes up with a home placeholder at seq 0
and the plan from seq 1 (`mission.for_autopilot`), seq 0 is left out of the
verification, seq 1 is made current, and the vehicle arms in GUIDED and starts with
AUTO + MISSION_START.

While active: when a vehicle is lost, or every mission is flown with cells uncovered,
every uncovered cell is re-planned among the remaining vehicles (up to `max_replans`
times), safety-checked like a plan, and uploaded. A vehicle on the ground is part of a
re-plan (it is armed and sent up again) if it has `RELAUNCH_MIN_PCT` of its battery left.

Sensed obstacles (`discovery`): whenever the vehicles sense something new, every vehicle
whose remaining route (the legs still to fly and the return home) enters a sensed cell is
told to hold, and a re-plan (up to `MAX_DISCOVERY_REPLANS` of them) routes the team around
what is now known: the env's blocked map holds the sensed cells, and the safety check
refuses a leg through a sensed surface as it refuses one through a no-fly zone. While
any re-plan is computed the team holds, and the planning and the uploads run in worker
threads while this one keeps the watch (telemetry, losses, a hold for any vehicle whose
route crosses what is sensed meanwhile).

Every re-plan's path ends with a way home over free cells where the straight return
would cross a no-fly zone or a sensed obstacle (`route.route_home`), as the first plan's
do: the return from where a re-plan leaves a vehicle is not the first plan's return.
"""

from __future__ import annotations

import concurrent.futures
import math
import time
from typing import Any

import numpy as np

from uavcover.env.rollout import collect
from uavcover.errors import LinkError, MissionError
from uavcover.link import commands as cmd
from uavcover.link import mission as mc
from uavcover.link.envstate import flight_env
from uavcover.link.fly_base import TICK_S, Flight, FlightVehicle
from uavcover.mission.items import VehicleMission, build_items
from uavcover.mission.load import Mission
from uavcover.mission.plan import flight_figures, plan_mission
from uavcover.mission.route import route_home
from uavcover.mission.safety import check_missions
from uavcover.mission.site import Site

#: Battery (percent) a landed vehicle needs to be sent up again by a re-plan.
RELAUNCH_MIN_PCT = 40.0
#: Re-plans for sensed obstacles, besides `FlyOptions.max_replans` for losses and leftovers.
MAX_DISCOVERY_REPLANS = 30


class StaticFlight(Flight):
    """The static mode: missions uploaded whole, re-planned on a loss. See the module."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._discovery_seen = 0  # the discovery version the routes were last checked at
        self._discovery_replans = 0
        self._other_replans = 0  # for losses and leftovers, against FlyOptions.max_replans
        self._lost_meanwhile: list[FlightVehicle] = []  # lost while a re-plan was computed
        self._replan_first: str | None = None  # the planner whose re-plan last covered all
        self._warm_replanners()

    def _replan_order(self) -> list[str]:
        """The planners a re-plan tries, in order: the flown one, the mission's others,
        frontier."""
        names = [self.planner_name, *self.mission.planners, "frontier"]
        return list(dict.fromkeys(names))

    def _warm_replanners(self) -> None:
        """A few steps of every re-plan planner on the ground, before anything flies:
        compiled code (numba) is built on its first call, holding the interpreter for
        seconds -- in the air that was a re-plan during which nobody watched the routes,
        and two vehicles flew into what their sensors reported."""
        for team in sorted({len(self.site.starts), 1}):
            env = flight_env(
                self.config, self.site, list(self.site.sensors)[:team],
                [tuple(c) for c in self.site.starts][:team],
                np.zeros(self.site.grid.shape, bool), 3,
            )  # fmt: skip
            for name in self._replan_order():
                try:
                    planner = self._make(name)
                except MissionError:
                    continue  # not buildable here (e.g. no policy): the re-plan skips it too
                planner.reset(env)
                env.step(planner(env))

    def _choose_planner(self) -> tuple[str, Any]:
        return self.options.planner or self.mission.planners[0], None

    def on_activation(self) -> None:
        self._start_static()

    def on_active(self, alive: list[FlightVehicle], newly_lost: list[FlightVehicle]) -> str | None:
        newly_lost = newly_lost + self._lost_meanwhile
        self._lost_meanwhile = []
        if self.discovery.version != self._discovery_seen:
            self._discovery_seen = self.discovery.version
            blocked = [v for v in alive if not v.done and self.route_crosses(v)]
            if blocked and self._discovery_replans < MAX_DISCOVERY_REPLANS:
                self._discovery_replans += 1
                self._each(self._hold, blocked)
                ids = ", ".join(v.vehicle_id for v in blocked)
                self._replan(alive, f"sensed obstacle on the route of {ids}")
                return None
        team = self._able(alive)
        if self.newly_home and team and self._other_replans < self.options.max_replans:
            self._other_replans += 1
            ids = ", ".join(v.vehicle_id for v in self.newly_home)
            self._replan(team, f"{ids} home for the battery reserve")
            return None
        if not team:
            left = int(self.tracker.uncovered().sum())
            why = ", ".join(f"{v.vehicle_id} {v.state.battery_pct:.0f} %" for v in alive)
            where = "home or going home" if any(v.returning for v in alive) else "down"
            return f"every vehicle is {where} with {left} cells uncovered (battery: {why})"
        all_done = all(v.done for v in alive)
        if newly_lost or all_done:
            if self._other_replans >= self.options.max_replans:
                if all_done:
                    return "missions flown, re-plan limit reached"
            else:
                self._other_replans += 1
                self._replan(team, "vehicle lost" if newly_lost else "missions flown")
        return None

    def expects_progress(self, v: FlightVehicle) -> bool:
        # a vehicle told to hold waits for its re-plan, which is no stall (a long re-plan
        # at 40x once cost a held vehicle its place in the team)
        return super().expects_progress(v) and not v.held

    def _able(self, alive: list[FlightVehicle]) -> list[FlightVehicle]:
        """The vehicles a re-plan may use: those in the air, and those on the ground with
        battery to spare (`RELAUNCH_MIN_PCT`) to be sent up again."""
        out = []
        for v in alive:
            pct = v.state.battery_pct
            if v.returning and not v.state.on_ground:
                continue  # on its way home for its reserve
            if not (v.done and v.state.on_ground) or math.isnan(pct) or pct >= RELAUNCH_MIN_PCT:
                out.append(v)
        return out

    def _hold(self, v: FlightVehicle, why: str = "its route crosses a sensed obstacle") -> None:
        cmd.set_mode(v.link, v.sysid, "HOLD")
        v.held = True  # until its next mission starts
        self.log.say(f"{v.vehicle_id}: hold ({why})", "warning")

    def _start_static(self) -> None:
        self.log.say(f"planning with {self.planner_name}")
        result = plan_mission(self.mission, self.out_dir / "plan", planners=[self.planner_name])
        run = result.runs[self.planner_name]
        self.log.plans({self.planner_name: run.missions})
        for warning in run.warnings():  # a share over its battery: the reserve watch acts
            self.log.say(f"battery: {warning}", "warning")
        for v, m in zip(self.vehicles, run.missions, strict=True):
            v.items = m.items
        self._clock_starts()
        self._each(self._upload_and_start, self.vehicles)

    def _upload_and_start(self, v: FlightVehicle) -> None:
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
            v.battery0 = None  # a new flight, a new drain measurement
            cmd.arm_for_flight(v.link, v.sysid)
            self.log.say(f"{v.vehicle_id}: armed")
        cmd.start_mission(v.link, v.sysid)
        v.done, v.held = False, False
        # progress counts from the new mission: a vehicle that waited on the ground for
        # it has not moved for a while, and that is not a stall
        if v.state.fix is not None:
            v.last_move_ms, v.last_move_pos = v.state.fix.boot_ms, None
        self.log.say(f"{v.vehicle_id}: mode MISSION")

    def _replan(self, alive: list[FlightVehicle], why: str) -> None:
        self.result.replans += 1
        uncovered = int(self.tracker.uncovered().sum())
        self.log.say(
            f"re-plan {self.result.replans} ({why}): {uncovered} uncovered cells among "
            + ", ".join(v.vehicle_id for v in alive),
            "warning",
        )
        used, episodes = self._plan_while_watching(alive)
        gone = [v.vehicle_id for v in alive if v.lost]
        if gone:  # its share is in this plan: plan again without it (next tick)
            # however it was lost (a failed command is not a heartbeat loss), the next
            # tick must see it as newly lost, or the held team waits for nothing
            self._lost_meanwhile += [v for v in alive if v.lost and v not in self._lost_meanwhile]
            self.log.say(
                f"re-plan {self.result.replans} dropped: {', '.join(gone)} lost while planning",
                "warning",
            )
            return
        known = self.discovery.known_site()
        missions = replan_missions(self.mission, self.site, known, alive, episodes.paths(0))
        name = f"{used}-replan-{self.result.replans}"
        try:  # a re-plan meets the same safety check as the plan before it is uploaded
            check_missions(
                name, missions, known, episodes.trail[0], episodes.trail_active[0],
                self.mission.min_altitude_m, self.mission.max_altitude_m, self.mission.max_items,
            )  # fmt: skip
        except MissionError as err:
            self.log.say(f"re-plan {self.result.replans} not uploaded: {err}", "error")
            for v in alive:
                if v.held:  # it keeps holding; it joins the re-plan when the others are done
                    v.done = True
            return
        for v, m in zip(alive, missions, strict=True):
            v.items = m.items
            v.returning, v.homing = False, ""
        self._say_endurance(alive, missions)
        self.log.plans({name: missions})
        # Uploaded while the watch goes on: an upload to a vehicle that died meanwhile
        # takes its full retry budget (9 s), and at 30x the others, already flying their
        # new missions unwatched, flew into what their sensors reported in those seconds.
        team = [v for v in alive if not v.lost]
        self._watching([lambda v=v: self._upload_or_lose(v) for v in team], team)

    def _upload_or_lose(self, v: FlightVehicle) -> None:
        """`_upload_and_start`, a link failure making `v` lost (as `_each` does)."""
        if v.lost:
            return
        try:
            self._upload_and_start(v)
        except LinkError as err:
            self._lose(v, str(err))

    def _say_endurance(self, team: list[FlightVehicle], missions: list[VehicleMission]) -> None:
        """The plan accounts for endurance: each vehicle's share (its track at cruise) set
        against its battery above the reserve at the measured drain; a share that does not
        fit is said, and the reserve return and a re-plan will take over its rest."""
        track_m, _ = flight_figures(missions, self.mission, self.site)  # airborne: no climb
        for v, track in zip(team, track_m, strict=True):
            share_s = float(track) / self.mission.speed_m_s
            left = self.endurance_s(v)
            if left is None:
                continue
            fits = "fits" if share_s <= left else "does NOT fit (it returns early; re-planned)"
            self.log.say(
                f"{v.vehicle_id}: share {share_s:.0f} s of flight, battery "
                f"{v.state.battery_pct:.0f} % = {left:.0f} s above the reserve: {fits}",
                "info" if share_s <= left else "warning",
            )

    def _plan_while_watching(self, alive: list[FlightVehicle]) -> tuple[str, Any]:
        """`_replan_paths` in a worker thread while this one keeps the watch: planning
        takes ground seconds (tens of flight seconds at a simulator's speed-up), and a
        vehicle flying its old route meanwhile must still be held when what its sensor
        reports crosses it (two vehicles once flew into such obstacles mid-re-plan)."""
        # The team holds while it is re-planned as well: the routes it would fly meanwhile
        # are the ones being replaced.
        flying = [v for v in alive if v.airborne and not v.state.on_ground and not v.returning]
        self._each(lambda v: self._hold(v, "while the team is re-planned"), flying)
        result = self._watching([lambda: self._replan_paths(alive)], alive)[0]
        self._lost_meanwhile += self._check_losses()  # up to the moment the plan is done
        return result

    def _watching(self, jobs: list[Any], team: list[FlightVehicle]) -> list[Any]:
        """Run `jobs` (callables) in worker threads while this thread keeps the watch:
        telemetry, losses, and a hold for any vehicle of `team` whose route crosses what
        is sensed meanwhile. Their results, in order (a job's exception is raised)."""
        with concurrent.futures.ThreadPoolExecutor(max(1, len(jobs))) as pool:
            futs = [pool.submit(job) for job in jobs]
            seen = self.discovery.version
            while not all(f.done() for f in futs):
                self._tick()
                self._lost_meanwhile += self._check_losses()
                if self.discovery.version != seen:
                    seen = self.discovery.version
                    for v in team:
                        if not (v.lost or v.done or v.held) and self.route_crosses(v):
                            try:
                                self._hold(v, "its route crosses a sensed obstacle")
                            except LinkError as err:
                                self._lose(v, str(err))
                time.sleep(TICK_S)
            return [f.result() for f in futs]

    def _replan_paths(self, alive: list[FlightVehicle]) -> tuple[str, Any]:
        """Plan the uncovered cells among `alive` with the flown planner; if its plan does
        not cover them within max_steps, with the mission's other planners in order (then
        frontier): a field crew would rather fly another planner's full plan than one
        that leaves cells unseen. Returns (planner used, its episodes)."""
        names = self._replan_order()
        if self._replan_first is not None:
            # the planner that last covered the rest goes first: one whose plans left
            # cells unseen is not rolled out again before it (each costs seconds)
            names = [self._replan_first, *names]
        best = None
        for name in dict.fromkeys(names):
            env = flight_env(
                self.config, self.discovery.known_site(),
                [self.site.sensors[v.index] for v in alive],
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
                self._replan_first = name
                break
            self.log.say(
                f"re-plan {self.result.replans} with {name} leaves {left} cells unseen after "
                f"{env.t} steps; trying the next planner",
                "warning",
            )
        assert best is not None
        return best[1], best[2]


def replan_missions(
    mission: Mission, site: Site, known: Site, team: list[FlightVehicle], paths: list[np.ndarray]
) -> list[VehicleMission]:
    """Each vehicle's re-planned mission from its (T, 2) cell path: the path, then a way
    home over the free cells of `known` (the site with what was sensed) wherever the
    straight return to its launch point would cross a no-fly zone or a sensed obstacle
    (`route.route_home`), as the first plan's missions do. A re-plan's path starts where
    the vehicle is, not at its launch cell, so its return is not the first plan's. In the
    air it flies on from its last fix (its takeoff item only climbs there)."""
    missions = []
    for v, path in zip(team, paths, strict=True):
        launch = mission.team[v.index].launch
        home_cell = tuple(int(c) for c in site.starts[v.index])
        path = route_home(path, known, home_cell, launch)
        items, cells = build_items(path, site.grid, launch, mission.altitude_m, mission.speed_m_s)
        f = v.state.fix
        start = (f.lat_deg, f.lon_deg) if v.airborne and f is not None else None
        missions.append(VehicleMission(v.vehicle_id, v.sysid, items, cells, launch, start))
    return missions
