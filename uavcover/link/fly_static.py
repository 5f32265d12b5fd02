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
times), safety-checked like a plan, and uploaded.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from uavcover.env.rollout import collect
from uavcover.errors import MissionError
from uavcover.link import commands as cmd
from uavcover.link import mission as mc
from uavcover.link.envstate import flight_env
from uavcover.link.fly_base import Flight, FlightVehicle
from uavcover.mission.items import VehicleMission, build_items
from uavcover.mission.plan import plan_mission
from uavcover.mission.safety import check_missions


class StaticFlight(Flight):
    """The static mode: missions uploaded whole, re-planned on a loss. See the module."""

    def _choose_planner(self) -> tuple[str, Any]:
        return self.options.planner or self.mission.planners[0], None

    def on_activation(self) -> None:
        self._start_static()

    def on_active(self, alive: list[FlightVehicle], newly_lost: list[FlightVehicle]) -> str | None:
        all_done = all(v.done for v in alive)
        if newly_lost or all_done:
            if self.result.replans >= self.options.max_replans:
                if all_done:
                    return "missions flown, re-plan limit reached"
            else:
                self._replan(alive, "vehicle lost" if newly_lost else "missions flown")
        return None

    def _start_static(self) -> None:
        self.log.say(f"planning with {self.planner_name}")
        result = plan_mission(self.mission, self.out_dir / "plan", planners=[self.planner_name])
        run = result.runs[self.planner_name]
        self.log.plans({self.planner_name: run.missions})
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
            cmd.arm_for_flight(v.link, v.sysid)
            self.log.say(f"{v.vehicle_id}: armed")
        cmd.start_mission(v.link, v.sysid)
        v.done = False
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

    def _replan_paths(self, alive: list[FlightVehicle]) -> tuple[str, Any]:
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
