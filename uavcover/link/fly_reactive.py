"""Reactive flight: the planner in the loop, each vehicle streamed its next cell.

On activation every vehicle arms, takes off to the mission altitude and switches to
offboard. While active, each decision step the ground maps each vehicle's reported
position to its cell, builds the planner's environment from what the team has actually
covered (`envstate`), runs the planner (the learned policy, or any registered planner)
and streams each vehicle its next cell centre as a position target. A vehicle gets its
next cell as soon as it is within `REACHED_CELLS` of its target (the others fly on),
every vehicle after three cell-flight times without one. A lost vehicle is simply
planned without from the next step.

What the vehicles sense (`discovery`) is in the planner's knowledge at once: the env of
each decision is built on the known site, whose blocked map holds every sensed cell, as
the paper's agents add the obstacles they discover to their map. Targets and the
fallback paths avoid sensed cells too.

No progress: when the team's coverage has not risen for `NO_PROGRESS_CELLS` cell-flight
times of decisions while cells are uncovered, each vehicle is sent along a shortest free
path to its nearest useful cell instead of the planner's move, until coverage rises.

A vehicle that landed (the battery failsafe, a reserve return) is sent up again if it
has `RELAUNCH_MIN_PCT` of its battery left; when every vehicle is down and none can go
up again, the flight ends at once and says so.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
from scipy import ndimage

from uavcover.env.actions import DELTAS
from uavcover.errors import LinkError, MissionError
from uavcover.link import commands as cmd
from uavcover.link.discovery import Discovery
from uavcover.link.envstate import flight_env
from uavcover.link.fly_base import TICK_S, Flight, FlightVehicle
from uavcover.link.fly_static import RELAUNCH_MIN_PCT
from uavcover.planners.grid import UNREACHED, bfs_distance, path_to

_ACTION_OF = {(int(d[0]), int(d[1])): a for a, d in enumerate(DELTAS)}
#: A reactive vehicle is at its target cell within this many cells of the centre.
REACHED_CELLS = 0.4
#: Coverage that has not risen for this many cell-flight times (cell / speed) of flight is
#: no progress: the fallback takes over until it rises.
NO_PROGRESS_CELLS = 8.0


class ReactiveFlight(Flight):
    """The reactive mode: a decision per step, position targets streamed. See the module."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._decide_at = 0.0
        self._progress = (0, 0.0)  # (covered cells, flight s) when coverage last rose
        self._fallback = False
        self._fallback_until = 0.0  # flight s: the fallback holds at least one window
        self._climbing: set[int] = set()  # sysids sent up again, not yet at altitude
        self._targets_seen = 0  # the discovery version the targets were last checked at
        self._redecide: set[int] = set()  # sysids whose target a new sensing made unsafe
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

    def _choose_planner(self) -> tuple[str, Any]:
        name = self.options.planner
        if name is not None:
            return name, self._make(name)
        try:
            return "emac", self._make("emac")
        except MissionError:
            return "frontier", self._make("frontier")

    def on_activation(self) -> None:
        self._start_reactive()

    def on_active(self, alive: list[FlightVehicle], newly_lost: list[FlightVehicle]) -> str | None:
        down = [v for v in alive if v.done and v.state.on_ground and not v.state.armed]
        for v in down:
            pct = v.state.battery_pct
            if math.isnan(pct) or pct >= RELAUNCH_MIN_PCT:
                self._relaunch(v)
        self._climbed()
        flying = [v for v in alive if not v.done and v.sysid not in self._climbing]
        if not flying and not self._climbing:
            left = int(self.tracker.uncovered().sum())
            why = ", ".join(f"{v.vehicle_id} {v.state.battery_pct:.0f} %" for v in alive)
            return f"every vehicle is down with {left} cells uncovered (battery: {why})"
        unseen = self._unseeable()
        if unseen:
            return (
                f"area covered but for {unseen} cells no vehicle can see from a free cell "
                "(inside sensed obstacles wider than its footprint)"
            )
        self._watch_progress()
        self._check_targets(flying)
        if flying:
            self._reactive_step(flying)
        self._stream_targets()
        return None

    def _relaunch(self, v: FlightVehicle) -> None:
        """Send a landed vehicle with battery to spare up again (arm, take off); it joins
        the decisions in offboard once at altitude (`_climbed`)."""
        try:
            cmd.arm_for_flight(v.link, v.sysid)
            cmd.takeoff(v.link, v.sysid, self.mission.altitude_m)
            cmd.change_speed(v.link, v.sysid, self.mission.speed_m_s)
        except LinkError as err:
            self.log.say(f"{v.vehicle_id}: cannot be sent up again: {err}", "warning")
            v.done = True
            return
        v.done, v.target, v.heading, v.returning, v.homing = False, None, (0, 0), False, ""
        v.battery0 = None  # a new flight, a new drain measurement
        self._climbing.add(v.sysid)
        if v.state.fix is not None:  # waiting on the ground was no stall
            v.last_move_ms, v.last_move_pos = v.state.fix.boot_ms, None
        self.log.say(f"{v.vehicle_id}: sent up again ({v.state.battery_pct:.0f} % battery)")

    def _climbed(self) -> None:
        """Vehicles sent up again that reached the mission altitude: into offboard."""
        for v in self.vehicles:
            if v.sysid not in self._climbing or v.lost:
                self._climbing.discard(v.sysid)
                continue
            f = v.state.fix
            if f is None or f.alt_rel_m < self.mission.altitude_m - 1.0:
                continue
            v.target = self._cell_of(v)
            self._stream_targets()
            try:
                cmd.set_mode(v.link, v.sysid, "OFFBOARD")
            except LinkError as err:
                self._lose(v, str(err))
            self._climbing.discard(v.sysid)
            self.log.say(f"{v.vehicle_id}: mode OFFBOARD again")

    def _unseeable(self) -> int:
        """How many cells are uncovered, if every uncovered cell is out of sight of every
        free cell the team could fly to (its largest footprint around each); else 0."""
        uncovered = self.tracker.uncovered()
        if not uncovered.any() or not self.discovery.version:
            return 0
        k = max(self.site.sensors)
        seen_from = ndimage.binary_dilation(
            self.discovery.known_site().free, structure=np.ones((k, k), bool)
        )
        return 0 if (uncovered & seen_from).any() else int(uncovered.sum())

    def _watch_progress(self) -> None:
        """No progress: coverage flat for NO_PROGRESS_CELLS cell-flight times (see module)."""
        covered, flight_s = self.tracker.covered_cells, self._flight_s()
        window = NO_PROGRESS_CELLS * self.site.grid.cell_m / self.mission.speed_m_s
        if covered > self._progress[0]:
            self._progress = (covered, flight_s)
            # back to the planner once coverage rises and the fallback has had a window
            # (leaving at the first new cell handed the vehicles back to the same trap)
            if self._fallback and flight_s >= self._fallback_until:
                self._fallback = False
                self.log.say(f"coverage rising again: decisions by {self.planner_name}")
            return
        if not self._fallback and flight_s - self._progress[1] > window:
            self._fallback = True
            self._fallback_until = flight_s + window
            self.log.say(
                f"no progress for {flight_s - self._progress[1]:.0f} s (coverage "
                f"{self.tracker.fraction:.3f}): each vehicle takes a shortest free path to "
                "its nearest uncovered cells",
                "warning",
            )

    def expects_progress(self, v: FlightVehicle) -> bool:
        # a vehicle holding at its target waits for its next decision, which is no stall
        return super().expects_progress(v) and v.target is not None and not self._reached(v)

    def _start_reactive(self) -> None:
        self.log.say(f"reactive flight, decisions by {self.planner_name}")
        alt = self.mission.altitude_m

        def launch(v: FlightVehicle) -> None:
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
            time.sleep(TICK_S)
        for v in self.vehicles:
            if not v.lost:
                v.target = self._cell_of(v)
        self._stream_targets()

        def offboard(v: FlightVehicle) -> None:
            cmd.set_mode(v.link, v.sysid, "OFFBOARD")
            self.log.say(f"{v.vehicle_id}: mode OFFBOARD")

        self._each(offboard, [v for v in self.vehicles if not v.lost])
        self._decide_at = 0.0
        # progress is watched from the first decision, not from the takeoff
        self._progress = (self.tracker.covered_cells, self._flight_s())

    def _reached(self, v: FlightVehicle) -> bool:
        f = v.state.fix
        if f is None or v.target is None:
            return False
        r, c = self.tracker.position(f.lat_deg, f.lon_deg)
        dr, dc = r - v.target[0] - 0.5, c - v.target[1] - 0.5
        if math.hypot(dr, dc) <= REACHED_CELLS:
            return True
        # flying on towards the cell beyond: past the target's centre counts as reached
        return v.heading != (0, 0) and dr * v.heading[0] + dc * v.heading[1] >= 0

    def _reactive_step(self, alive: list[FlightVehicle]) -> None:
        """Decide for the vehicles at their targets (all of them after a step's timeout).

        The env holds every remaining vehicle on its current target cell (where the ones
        still on their way will be), so the decision for one vehicle knows where the
        others go; only the vehicles that arrived get a new target, the others fly on.
        """
        flight_s = self._flight_s()
        timed_out = flight_s >= self._decide_at
        ready = [v for v in alive if timed_out or v.sysid in self._redecide or self._reached(v)]
        self._redecide.clear()
        if not ready:
            return
        self._decide_at = flight_s + 3 * self.site.grid.cell_m / self.mission.speed_m_s
        ready_ids = {v.sysid for v in ready}
        # the vehicles deciding are where they are; the others where they are going
        cells = [
            self._cell_of(v) if v.sysid in ready_ids or v.target is None else v.target
            for v in alive
        ]
        known = self.discovery.known_site()
        env = flight_env(
            self.config, known, [self.site.sensors[v.index] for v in alive], cells,
            self.tracker.covered, self.mission.max_steps,
            [_ACTION_OF.get(v.heading, 0) for v in alive],
        )  # fmt: skip
        if env.done.all():
            return
        self._planner.reset(env)
        actions = np.asarray(self._planner(env))[0]
        free = known.free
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
            if self._fallback or nxt in taken or not inside or not free[nxt] or nxt == here:
                # stay, or a refused move, while cells are uncovered: head for the nearest
                nxt = self._toward_uncovered(v, here, taken)
            taken.add(nxt)
            v.heading = (nxt[0] - here[0], nxt[1] - here[1])
            v.target = nxt

    def _check_targets(self, flying: list[FlightVehicle]) -> None:
        """When something new is sensed: a vehicle whose target cell is now blocked, or
        whose way there from where it is enters a sensed cell, gets a new decision at
        once. A target is chosen on what was known at its decision; at 40x under load a
        vehicle once flew on to such a target, sensed 2 to 5 flight seconds before it got
        there, and hit the building."""
        if self.discovery.version == self._targets_seen:
            return
        self._targets_seen = self.discovery.version
        for v in flying:
            f = v.state.fix
            if v.target is None or f is None:
                continue
            here = self.tracker.position(f.lat_deg, f.lon_deg)
            if target_unsafe(self.discovery, here, v.target):
                self._redecide.add(v.sysid)
                self.log.say(
                    f"{v.vehicle_id}: target {v.target} crosses what was just sensed: "
                    "decided again",
                    "warning",
                )

    def _toward_uncovered(
        self, v: FlightVehicle, here: tuple[int, int], taken: set[tuple[int, int]]
    ) -> tuple[int, int]:
        """The first move of a shortest free path to a cell from which this vehicle's
        footprint sees an uncovered cell (here, if none is reachable or here is one)."""
        k = self.site.sensors[v.index]
        free = self.discovery.known_site().free
        useful = (
            ndimage.binary_dilation(self.tracker.uncovered(), structure=np.ones((k, k), bool))
            & free
        )
        if useful[here]:
            return here
        # the planners' BFS (the env's move rule), from here to the nearest useful cell
        sources = np.zeros(free.shape, dtype=bool)
        sources[here] = True
        dist = bfs_distance(free[None], sources[None])[0]
        to_useful = np.where(useful, dist, UNREACHED)
        goal = np.unravel_index(int(np.argmin(to_useful)), to_useful.shape)
        if to_useful[goal] >= UNREACHED:
            return here
        first = path_to(dist, free, (int(goal[0]), int(goal[1])))[0]
        return first if first not in taken else here

    def _stream_targets(self) -> None:
        """Stream each vehicle's position target: the centre of its target cell, or, while
        it moves, of the cell beyond it in the same direction (when that cell is free), so
        that it does not brake before every cell; the next decision comes before it."""
        alt = self.mission.altitude_m
        free = self.discovery.known_site().free
        h, w = free.shape
        for v in self.vehicles:
            if v.lost or v.done or v.target is None:
                continue
            aim = v.target
            beyond = (aim[0] + v.heading[0], aim[1] + v.heading[1])
            if v.heading != (0, 0) and 0 <= beyond[0] < h and 0 <= beyond[1] < w and free[beyond]:
                aim = beyond
            lat, lon = self.site.grid.cell_to_geo(np.array([aim]))[0]
            cmd.position_target(v.link, v.sysid, float(lat), float(lon), alt)


def target_unsafe(
    discovery: Discovery, here_rc: tuple[float, float], target: tuple[int, int]
) -> bool:
    """Whether a vehicle at continuous grid position `here_rc` (row, col; a cell's centre
    is its index + 0.5) flying straight to the centre of cell `target` enters a sensed
    cell (the target included)."""
    rc = np.array([here_rc, (target[0] + 0.5, target[1] + 0.5)], dtype=float)
    return discovery.crosses(rc)
