"""Reactive flight: the planner in the loop, each vehicle streamed its next cell.

On activation every vehicle arms, takes off to the mission altitude and switches to
offboard. While active, each decision step the ground maps each vehicle's reported
position to its cell, builds the planner's environment from what the team has actually
covered (`envstate`), runs the planner (the learned policy, or any registered planner)
and streams each vehicle its next cell centre as a position target. A vehicle gets its
next cell as soon as it is within `REACHED_CELLS` of its target (the others fly on),
every vehicle after three cell-flight times without one. A lost vehicle is simply
planned without from the next step.
"""

from __future__ import annotations

import math
import time
from collections import deque
from typing import Any

import numpy as np
from scipy import ndimage

from uavcover.env.actions import DELTAS
from uavcover.errors import MissionError
from uavcover.link import commands as cmd
from uavcover.link.envstate import flight_env, free_cells
from uavcover.link.fly_base import TICK_S, Flight, FlightVehicle

_ACTION_OF = {(int(d[0]), int(d[1])): a for a, d in enumerate(DELTAS)}
#: A reactive vehicle is at its target cell within this many cells of the centre.
REACHED_CELLS = 0.4


class ReactiveFlight(Flight):
    """The reactive mode: a decision per step, position targets streamed. See the module."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._decide_at = 0.0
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
        self._reactive_step(alive)
        self._stream_targets()
        return None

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
        self, v: FlightVehicle, here: tuple[int, int], taken: set[tuple[int, int]]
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
