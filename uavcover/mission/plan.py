"""`uavcover plan`: rasterize, run every planner, convert, check, write -- all or nothing.

The planning rollout runs each planner in the coverage environment built from the site:
the area mask, the no-fly cells as obstacles, the vehicles' launch cells and sensor sizes,
and the mission's factors mapped onto the task's:

- `factors.wind.turbulence` -> `TaskConfig.wind` (probability that a move is replaced by a
  neighbouring direction); wind speed and direction are for the simulator only;
- `factors.comm_delay_steps` -> `comm_delay`; `factors.dropout` -> `dropout_prob`,
  `min_agents`;
- collisions use mode "stop": in a plan a refused move keeps the vehicle where it is
  (the paper's "deactivate" is an evaluation rule, not something to fly).

One step is the time to fly one cell at `speed_m_s`; log times are the run's wall-clock
start plus steps times that.
"""

from __future__ import annotations

import contextlib
import math
import os
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
import shapely
import shapely.prepared

from uavcover.env import CoverageEnv, MapSpec, TaskConfig
from uavcover.env.rollout import Episodes
from uavcover.errors import ConfigError, MissionError
from uavcover.mission.dispatch import Dispatch, dispatch_classes
from uavcover.mission.endurance import EnduranceCheck, check_endurance
from uavcover.mission.items import MAV_CMD_NAV_WAYPOINT, VehicleMission, build_items, waypoint_track
from uavcover.mission.load import Mission, find_planner
from uavcover.mission.outdir import require_empty_dir
from uavcover.mission.route import free_path
from uavcover.mission.safety import check_missions
from uavcover.mission.site import Site, build_site
from uavcover.mission.trace import RunRecorder

#: Climb and descent speed assumed for the mission-time estimate (m/s).
VERTICAL_SPEED_M_S = 2.0

PlannerFactory = Callable[[str], Any]


@dataclass
class PlannerRun:
    """One planner's plan: rollout results, per-vehicle missions and the figures of merit.

    snapshots: (step, seen (H, W) bool) pairs for the coverage grid.
    track_m:   (n,) flown track length per vehicle (launch, waypoints, return), metres.
    time_s:    (n,) estimated mission time per vehicle, seconds.
    endurance: per vehicle, its share (time_s) against its battery less the reserve.
    """

    name: str
    episodes: Episodes
    needed: np.ndarray
    snapshots: list[tuple[int, np.ndarray]]
    missions: list[VehicleMission] = field(default_factory=list)
    track_m: np.ndarray | None = None
    time_s: np.ndarray | None = None
    endurance: list[EnduranceCheck] = field(default_factory=list)
    rollouts: int = 1
    """rollouts the plan was chosen from (`search_rollout`; 1: the planner's one rollout)"""
    objective: str | None = None
    """how the plan was chosen among them (`Mission.plan_objective`); None: one rollout"""

    @property
    def completed(self) -> bool:
        return bool(self.episodes.completed[0])

    @property
    def completion_step(self) -> int | None:
        return int(self.episodes.completion_time[0]) if self.completed else None

    @property
    def coverage(self) -> float:
        return float(self.episodes.coverage[0])

    @property
    def waypoints(self) -> int:
        return sum(1 for m in self.missions for it in m.items if it.command == MAV_CMD_NAV_WAYPOINT)

    def row(self) -> dict[str, Any]:
        """The comparison-table row (also the JSON form)."""
        return {
            "planner": self.name,
            "steps_to_full_coverage": self.completion_step,
            "steps": int(self.episodes.end_step[0]),
            "rollouts": self.rollouts,
            "plan_objective": self.objective,
            "coverage": round(self.coverage, 4),
            "path_length_km": round(float(np.sum(self.track_m)) / 1000, 3),
            "mission_time_s": round(float(np.sum(self.time_s)), 1),
            "longest_vehicle_time_s": round(float(np.max(self.time_s)), 1),
            "waypoints": self.waypoints,
            "endurance": [c.row() for c in self.endurance],
            "warnings": self.warnings(),
        }

    def warnings(self) -> list[str]:
        """One line per vehicle whose share does not fit its battery above the reserve."""
        return [w for c in self.endurance if (w := c.warning()) is not None]


@dataclass
class PlanResult:
    """What `plan_mission` produced; files are paths relative to out_dir."""

    mission: Mission
    site: Site
    runs: dict[str, PlannerRun]
    out_dir: Path
    files: list[str]
    timings_s: dict[str, float]


def task_config(mission: Mission, site: Site) -> TaskConfig:
    """The coverage task of the planning rollout (see the module docstring for the mapping)."""
    return TaskConfig(
        size=site.grid.shape,
        agents=len(mission.team),
        sensors=site.sensors,
        obstacle_density=0.0,
        max_steps=mission.max_steps,
        collision="stop",
        comm_delay=mission.comm_delay_steps,
        wind=mission.turbulence,
        dropout_prob=mission.dropout_prob,
        min_agents=mission.min_agents,
    )


def default_planner_factory(mission: Mission) -> PlannerFactory:
    """get_planner from uavcover.planners; learned ones get the mission's policy."""

    def make(name: str) -> Any:
        from uavcover.planners import get_planner, planner_names

        try:
            info = find_planner(name)
        except ConfigError:
            raise MissionError(
                f"planners: unknown planner {name!r}; choose from {', '.join(planner_names())}"
            ) from None
        if not info.learned:
            return get_planner(name)
        try:
            return get_planner(name, policy=mission.policy)
        except ConfigError as err:
            raise MissionError(
                f"policy: {name} cannot load {mission.policy!r} ({err}); set policy: to a "
                "checkpoint written by `uavcover train`, or plan with planners: [nrl]"
            ) from None

    return make


def rollout(env: CoverageEnv, planner: Any, snapshot_every: int) -> tuple[Episodes, list]:
    """Run planner on env (one episode, seed 0); keep seen-map snapshots every few steps.

    The planners' one rollout (`planners.rollout`), its step hook taking the snapshots:
    (step, seen (H, W) bool) at step 0, every `snapshot_every` steps and at the end.
    """
    from uavcover.planners import rollout as run

    snaps: list[tuple[int, np.ndarray]] = []

    def snapshot(env: CoverageEnv) -> None:
        if env.t % snapshot_every == 0 or env.done.all():
            snaps.append((env.t, env.seen_map()[0].copy()))

    return run(env, planner, 0, on_step=snapshot), snaps


def search_rollout(
    config: TaskConfig,
    spec: MapSpec,
    planner: Any,
    rollouts: int,
    snapshot_every: int,
    landing: Callable[[Episodes], np.ndarray] | None = None,
) -> tuple[Episodes, list]:
    """The best of `rollouts` plans of one planner, as `rollout` returns one plan.

    A decision-time search over the planner's own model of the mission: the rollouts run
    side by side in one batch on the same map and the same draws of wind and dropout
    (seed 0 in every row, as the one-plan rollout), row 0 acting greedily and the others
    sampling from the policy (`planner` is a learned planner's `searching()` copy, whose
    bias may steer some rows: `mission.dispatch`). The kept row is `best_row`'s: with
    `landing` (per row, seconds until its last vehicle is home), the full coverage whose
    last vehicle lands first; without, the row that covers the area first.
    """
    from uavcover.planners import rollout as run

    env = CoverageEnv(config, num_envs=rollouts, map_spec=spec)
    snaps: list[tuple[int, np.ndarray]] = []

    def snapshot(env: CoverageEnv) -> None:
        if env.t % snapshot_every == 0 or env.done.all():
            snaps.append((env.t, env.seen_map().copy()))

    episodes = run(env, planner, np.zeros(rollouts, dtype=np.int64), on_step=snapshot)
    best = best_row(episodes, None if landing is None else landing(episodes))
    end = int(episodes.end_step[best])
    kept = [(t, seen[best]) for t, seen in snaps if t < end]
    kept.append((end, env.seen_map()[best].copy()))  # a finished row's map no longer changes
    return _one_row(episodes, best, end), kept


def best_row(episodes: Episodes, landing_s: np.ndarray | None = None) -> int:
    """The row of a batch of plans that covers the area first (if none does, the one that
    covers most); ties go to the shortest longest path, then the shortest total path,
    then the lowest row. landing_s: (E,) seconds until each row's last vehicle is home;
    given, it ranks the rows that cover the area in full before all else."""
    done_at = np.where(episodes.completed, episodes.completion_time, np.iinfo(np.int64).max)
    rows = np.arange(len(done_at))
    lengths = episodes.path_length
    keys: tuple[np.ndarray, ...] = (
        rows,
        lengths.sum(axis=1),
        lengths.max(axis=1),
        -episodes.coverage,
        done_at,
    )
    if landing_s is not None:
        keys = (*keys, np.where(episodes.completed, landing_s, np.inf))
    return int(np.lexsort(keys)[0])


def landing_times(mission: Mission, site: Site, episodes: Episodes) -> np.ndarray:
    """(E,) seconds until each row's last vehicle is home, as the plan's table gives it
    (`longest_vehicle_time_s`: its missions, ways home included); inf where the row does
    not cover the area in full."""
    out = np.full(len(episodes.completed), np.inf)
    for r in np.flatnonzero(episodes.completed):
        one = _one_row(episodes, int(r), int(episodes.end_step[r]))
        _, time_s = flight_figures(to_missions(mission, site, one), mission, site)
        out[r] = float(time_s.max())
    return out


#: What `plan_rollouts: auto` spends: rollouts times free cells times vehicles. A rollout's
#: cost grows with both (each vehicle's features search the whole known map every step);
#: this budget keeps a search on the shipped missions to about 2 s, the large one ~5 s.
SEARCH_BUDGET = 256_000
#: Bounds of `plan_rollouts: auto`.
SEARCH_ROLLOUTS = (8, 128)


def search_size(free_cells: int, vehicles: int) -> int:
    """Rollouts of `plan_rollouts: auto`: SEARCH_BUDGET / (free cells x vehicles), within
    SEARCH_ROLLOUTS (a small area gets the widest search, a large one the narrowest)."""
    lo, hi = SEARCH_ROLLOUTS
    return int(min(hi, max(lo, SEARCH_BUDGET // max(1, free_cells * vehicles))))


def plan_rollouts(mission: Mission, site: Site) -> int:
    """The rollouts a learned planner's search plays: the mission's `plan_rollouts`, or
    for `auto` the `search_size` of its free cells and team."""
    return mission.plan_rollouts or search_size(int(site.free.sum()), len(mission.team))


def plan_search(
    mission: Mission,
    site: Site,
    config: TaskConfig,
    searching: Callable[..., Any],
    rollouts: int,
    snapshot_every: int,
) -> tuple[Episodes, list]:
    """A learned planner's plan search, as the mission's `plan_objective` asks.

    searching: the planner's `searching` (a copy that samples, with an optional logit
    bias). `full_coverage`: `rollouts` rows of the policy alone, the first to cover kept.
    `last_landing`: the rows are shared between the policy alone and dispatch rows that
    send one vehicle of each class to the far end first (`mission.dispatch`), and the
    full coverage whose last vehicle is home first is kept.
    """
    spec = MapSpec(area=site.area, obstacles=site.obstacles, starts=site.starts)
    if mission.plan_objective != "last_landing":
        return search_rollout(config, spec, searching(), rollouts, snapshot_every)
    kinds = [(v.launch, k) for v, k in zip(mission.team, site.sensors, strict=True)]
    agent = search_rows(rollouts, dispatch_classes(kinds))
    reach = np.asarray(site.sensors) // 2  # within its sensor's reach of the far cell
    bias = Dispatch(site.free, site.starts, agent, reach)
    return search_rollout(
        config,
        spec,
        searching(bias=bias),
        rollouts,
        snapshot_every,
        lambda episodes: landing_times(mission, site, episodes),
    )


def search_rows(rollouts: int, classes: list[int]) -> np.ndarray:
    """(rollouts,) int: per row of a dispatching plan search, the vehicle it sends to the
    far end first (-1: none). The rows are shared out in blocks, as evenly as they go:
    the policy alone first (row 0, the greedy plan, among them), then one block for each
    class's first vehicle (`mission.dispatch.dispatch_classes`)."""
    groups = np.asarray([-1, *classes], dtype=np.int64)
    return groups[np.arange(rollouts) * len(groups) // rollouts]


def _one_row(episodes: Episodes, row: int, end: int) -> Episodes:
    """Episodes of row `row` alone, its time axis cut at its last step `end`."""
    timed = {"coverage_curve", "trail", "trail_active"}
    return Episodes(
        **{
            f.name: (
                getattr(episodes, f.name)[row : row + 1, : end + 1]
                if f.name in timed
                else getattr(episodes, f.name)[row : row + 1]
            )
            for f in fields(Episodes)
        }
    )


def to_missions(mission: Mission, site: Site, episodes: Episodes) -> list[VehicleMission]:
    """Per vehicle, its mission from its cell path in the rollout (plus a way home if needed)."""
    out = []
    free = site.free
    zones = [shapely.prepared.prep(z) for z in site.no_fly_local]
    for i, (v, path) in enumerate(zip(mission.team, episodes.paths(0), strict=True)):
        if zones and len(path) > 1:
            end = site.grid.cell_centre_local(path[-1])
            e, n = site.frame.to_local(*v.launch)
            back = shapely.LineString([tuple(end), (float(e), float(n))])
            if any(z.intersects(back) and not z.touches(back) for z in zones):
                way = free_path(
                    free, tuple(int(c) for c in path[-1]), tuple(int(c) for c in path[0])
                )
                if way is not None:
                    path = np.concatenate([path, way[1:]])
        items, cells = build_items(path, site.grid, v.launch, mission.altitude_m, mission.speed_m_s)
        out.append(VehicleMission(v.id, i + 1, items, cells, v.launch))
    return out


def flight_figures(
    missions: list[VehicleMission], mission: Mission, site: Site
) -> tuple[np.ndarray, np.ndarray]:
    """Per vehicle mission (n,): the flown track's length in metres (launch, waypoints,
    return) and the estimated flight time in seconds (that track at cruise speed, plus the
    climb and the descent)."""
    lengths = []
    for m in missions:
        track = waypoint_track(m)
        e, n = site.frame.to_local(track[:, 0], track[:, 1])
        lengths.append(float(np.sum(np.hypot(np.diff(e), np.diff(n)))))
    track_m = np.asarray(lengths)
    return track_m, track_m / mission.speed_m_s + 2 * mission.altitude_m / VERTICAL_SPEED_M_S


def _figures(run: PlannerRun, mission: Mission, site: Site) -> None:
    run.track_m, run.time_s = flight_figures(run.missions, mission, site)
    run.endurance = check_endurance(
        [m.vehicle_id for m in run.missions],
        [v.endurance_s for v in mission.team],  # the missions are in team order
        [float(t) for t in run.time_s],
    )


def plan_mission(
    mission: Mission,
    out_dir: str | Path,
    planners: list[str] | None = None,
    planner_factory: PlannerFactory | None = None,
    provenance: dict[str, str] | None = None,
    start_ns: int | None = None,
    on_phase: Callable[[str, float], None] | None = None,
) -> PlanResult:
    """Plan the mission with every planner and write all outputs to out_dir, atomically.

    Outputs go to a hidden sibling directory first and are renamed to out_dir only when
    everything passed; on any error nothing is left at out_dir. planners: override the
    mission's list. provenance: settings/versions/git revision for the log's metadata.
    """
    from uavcover.mission.write import write_outputs  # the exports pull in matplotlib

    timings: dict[str, float] = {}

    def phase(name: str, t0: float) -> None:
        timings[name] = time.perf_counter() - t0
        if on_phase:
            on_phase(name, timings[name])

    out_dir = Path(out_dir)
    require_empty_dir(out_dir)
    names = list(planners or mission.planners)
    make = planner_factory or default_planner_factory(mission)
    start_ns = start_ns if start_ns is not None else time.time_ns()

    t0 = time.perf_counter()
    site = build_site(mission)
    phase("rasterize", t0)

    config = task_config(mission, site)
    spec = MapSpec(area=site.area, obstacles=site.obstacles, starts=site.starts)
    planner_objs = {name: make(name) for name in names}  # fail on a bad name before any work
    snapshot_every = max(1, math.ceil(mission.max_steps / 50))
    runs: dict[str, PlannerRun] = {}

    # Everything is written under tmp and renamed at the end; the log is written as the run
    # goes, so a run killed half-way leaves tmp/plan.mcap for `uavcover inspect` to recover.
    tmp = out_dir.parent / f".{out_dir.name}.partial-{os.getpid()}"
    if tmp.exists():
        shutil.rmtree(tmp)
    made = [p for p in reversed(out_dir.parents) if not p.exists()]  # outermost first
    tmp.mkdir(parents=True)
    recorder = None
    write_s = 0.0
    try:
        t0 = time.perf_counter()
        recorder = RunRecorder(
            tmp / "plan.mcap", mission, site, names, config, provenance or {}, start_ns
        )
        write_s += time.perf_counter() - t0
        for name, planner in planner_objs.items():
            t0 = time.perf_counter()
            env = CoverageEnv(config, num_envs=1, map_spec=spec)
            search = getattr(planner, "searching", None)  # learned planners can search
            if search is not None and (rollouts := plan_rollouts(mission, site)) > 1:
                episodes, snaps = plan_search(
                    mission, site, config, search, rollouts, snapshot_every
                )
                env.reset(0)  # the needed map of the (shared) mission map
            else:
                rollouts = 1
                episodes, snaps = rollout(env, planner, snapshot_every)
            runs[name] = PlannerRun(
                name,
                episodes,
                env.needed_map()[0].copy(),
                snaps,
                rollouts=rollouts,
                objective=mission.plan_objective if rollouts > 1 else None,
            )
            phase(f"plan:{name}", t0)
            t0 = time.perf_counter()
            recorder.planner(runs[name])
            write_s += time.perf_counter() - t0

        t0 = time.perf_counter()
        for run in runs.values():
            run.missions = to_missions(mission, site, run.episodes)
            check_missions(
                run.name,
                run.missions,
                site,
                run.episodes.trail[0],
                run.episodes.trail_active[0],
                mission.min_altitude_m,
                mission.max_altitude_m,
                mission.max_items,
            )
            _figures(run, mission, site)
        phase("convert", t0)

        t0 = time.perf_counter()
        recorder.finish(runs)
        files = [*write_outputs(tmp, mission, site, runs, config), "plan.mcap", "layout.json"]
        if out_dir.exists():
            out_dir.rmdir()
        os.replace(tmp, out_dir)
        timings["write"] = write_s + time.perf_counter() - t0
        if on_phase:
            on_phase("write", timings["write"])
    except BaseException:
        if recorder is not None:
            recorder.close()
        shutil.rmtree(tmp, ignore_errors=True)
        for p in reversed(made):  # folders this run created for --out, innermost first
            with contextlib.suppress(OSError):
                p.rmdir()
        raise
    return PlanResult(mission, site, runs, out_dir, files, timings)
