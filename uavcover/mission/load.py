"""Load mission.yaml: parse with line numbers, validate, check the geometry, freeze.

Every error is a `MissionError` of one line, `FILE:LINE field.path: problem`, so the CLI
can print it as is and exit with code 2: the file is read with line numbers and its
errors located through `uavcover.yamlfile`, as sweep files are.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import shapely
from shapely.geometry import shape
from shapely.geometry.base import BaseGeometry

from uavcover.errors import ConfigError, MissionError
from uavcover.geo import LocalFrame
from uavcover.mission.schema import MissionSpec, PolygonSpec
from uavcover.yamlfile import Located, parse_mapping, read_text

if TYPE_CHECKING:
    from uavcover.planners.base import PlannerInfo


def find_planner(name: str) -> PlannerInfo:
    """The planner registry's entry for `name`; ConfigError if no planner has that name.

    The registry is the one list of planner names. The learned planners register when
    `uavcover.learn` is imported, which loads torch, so that happens only for a name the
    classical planners do not have.
    """
    from uavcover.planners import planner_info

    try:
        return planner_info(name)
    except ConfigError:
        import uavcover.learn  # noqa: F401  (registers emac, iac, iql)

        return planner_info(name)


#: Launch points farther than this from the area are refused (the local frame stays exact).
MAX_LAUNCH_DISTANCE_M = 10_000.0
#: Grid side limit (cells): the coverage environment's arrays stay small enough to plan on.
MAX_GRID_SIDE = 1024


@dataclass(frozen=True)
class Vehicle:
    """One team member: id, sensor (hfov_deg or footprint_m), launch point (lat, lon), endurance."""

    id: str
    hfov_deg: float | None
    footprint_m: float | None
    launch: tuple[float, float]
    endurance_s: float | None = None
    """Flight time at cruise on a full battery, s; None: not given (the plan assumes
    `endurance.DEFAULT_ENDURANCE_S` and says so)."""


@dataclass(frozen=True)
class Mission:
    """A validated mission. Geometries are shapely, in (lon, lat) degrees as GeoJSON is.

    area:    Polygon or MultiPolygon (holes respected).
    no_fly:  one geometry per no-fly entry.
    heading_deg: None = auto (align with the area's minimum rotated rectangle).
    """

    name: str
    path: str
    text: str
    area: BaseGeometry
    no_fly: tuple[BaseGeometry, ...]
    cell_size_m: float
    heading_deg: float | None
    altitude_m: float
    speed_m_s: float
    home: tuple[float, float]
    team: tuple[Vehicle, ...]
    planners: tuple[str, ...]
    policy: str
    max_steps: int
    wind_speed_m_s: float
    wind_from_deg: float
    turbulence: float
    comm_delay_steps: int
    dropout_prob: float
    min_agents: int
    output: str | None
    min_altitude_m: float
    max_altitude_m: float
    max_items: int
    autopilot: str = "px4"
    """The vehicles' autopilot, px4 or ardupilot: what the mission files declare."""
    plan_rollouts: int | None = None
    """Rollouts a learned planner plans with: its greedy plan and plan_rollouts - 1 more,
    on the planner's own model of the mission; `best_row` keeps one of them
    (`mission.plan.search_rollout`). 1: the greedy plan alone; None (`auto`): as many as
    `mission.plan.search_size` gives the area and team."""
    plan_objective: str = "last_landing"
    """What a plan search keeps: `last_landing`, the full coverage whose last vehicle is
    home first (its search adds rollouts that send a vehicle to the far end first,
    `mission.dispatch`); `full_coverage`, the plan that covers the area first."""


def load_mission(path: str | Path) -> Mission:
    """Read, validate and freeze a mission file; raise MissionError (one line) if it is bad."""
    path = Path(path)
    text = read_text(path, MissionError, "the mission file", "a mission.yaml")
    return parse_mission(text, label=path.name, base_dir=path.parent, path=str(path))


def parse_mission(
    text: str, label: str = "mission.yaml", base_dir: Path | None = None, path: str = ""
) -> Mission:
    """Validate mission YAML text; `label` names the file in messages, base_dir resolves GeoJSON."""
    base_dir = base_dir or Path(".")
    where = parse_mapping(text, label, MissionError, "name:, area:, ...")
    spec = where.validate(MissionSpec, UNKNOWN_KEY)
    return _check(spec, where, base_dir, text, path or label)


#: What an unknown key in a mission file is told.
UNKNOWN_KEY = "unknown key (check the spelling against the mission.yaml schema v1)"


# -- geometry and cross-field checks ----------------------------------------------------------
def _check(spec: MissionSpec, where: Located, base_dir: Path, text: str, path: str) -> Mission:
    area = _polygon(spec.area, ("area",), where, base_dir)
    frame = LocalFrame(area.centroid.y, area.centroid.x)
    local = frame.geometry_to_local(area)
    area_m2 = float(local.area)
    x0, y0, x1, y1 = local.bounds
    side = math.hypot(x1 - x0, y1 - y0) / spec.grid.cell_size_m  # any rotation fits in this
    if side > MAX_GRID_SIDE:
        raise where.error(
            ("grid", "cell_size_m"),
            f"the area spans up to {side:.0f} cells of {spec.grid.cell_size_m:g} m; use a cell "
            f"size of at least {math.ceil(math.hypot(x1 - x0, y1 - y0) / MAX_GRID_SIDE)} m",
        )
    if area_m2 < spec.grid.cell_size_m**2:
        raise where.error(
            ("area",),
            f"the area ({area_m2:.0f} m^2) is smaller than one cell; "
            "check the [lat, lon] order or use a smaller grid.cell_size_m",
        )
    no_fly = []
    for i, zone in enumerate(spec.no_fly):
        geom = _polygon(zone, ("no_fly", i), where, base_dir)
        if not geom.intersects(area):
            raise where.error(
                ("no_fly", i), "the no-fly zone lies entirely outside the area; remove it or fix it"
            )
        no_fly.append(geom)
    if no_fly and area.difference(shapely.union_all(no_fly)).is_empty:
        raise where.error(("no_fly",), "the no-fly zones cover the whole area")

    ids = [v.id for v in spec.team]
    for i, vid in enumerate(ids):
        if vid in ids[:i]:
            raise where.error(
                ("team", i, "id"), f"duplicate vehicle id {vid!r}; ids must be unique"
            )
    team = []
    for i, v in enumerate(spec.team):
        if (v.sensor.hfov_deg is None) == (v.sensor.footprint_m is None):
            raise where.error(("team", i, "sensor"), "give exactly one of hfov_deg or footprint_m")
        launch = v.launch or spec.home
        loc = ("team", i, "launch") if v.launch else ("home",)
        _check_launch(launch, area, no_fly, frame, where, loc)
        team.append(
            Vehicle(v.id, v.sensor.hfov_deg, v.sensor.footprint_m, tuple(launch), v.endurance_s)
        )
    for i, name in enumerate(spec.planners):
        try:
            find_planner(name)
        except ConfigError:
            from uavcover.planners import planner_names

            raise where.error(
                ("planners", i),
                f"unknown planner {name!r}; choose from {', '.join(planner_names())}",
            ) from None
        if name in spec.planners[:i]:
            raise where.error(("planners", i), f"planner {name!r} is listed twice")
    if spec.factors.dropout.min_agents > len(team):
        raise where.error(
            ("factors", "dropout", "min_agents"), f"must be at most the team size ({len(team)})"
        )
    lim = spec.limits
    if lim.min_altitude_m >= lim.max_altitude_m:
        raise where.error(("limits", "min_altitude_m"), "must be below limits.max_altitude_m")
    # refused here, for every mode: a reactive flight has no planned items for the safety
    # check to catch it on, and a static plan should not be computed to be refused
    if not lim.min_altitude_m <= spec.altitude_m <= lim.max_altitude_m:
        raise where.error(
            ("altitude_m",),
            f"{spec.altitude_m:g} m is outside the limits [{lim.min_altitude_m:g}, "
            f"{lim.max_altitude_m:g}] m (limits.min_altitude_m / max_altitude_m)",
        )
    return Mission(
        name=spec.name,
        path=path,
        text=text,
        area=area,
        no_fly=tuple(no_fly),
        cell_size_m=spec.grid.cell_size_m,
        heading_deg=spec.grid.heading_deg,
        altitude_m=spec.altitude_m,
        speed_m_s=spec.speed_m_s,
        home=tuple(spec.home),
        team=tuple(team),
        planners=tuple(spec.planners),
        policy=_policy(spec.policy, base_dir),
        max_steps=spec.max_steps,
        wind_speed_m_s=spec.factors.wind.speed_m_s,
        wind_from_deg=spec.factors.wind.from_deg,
        turbulence=spec.factors.wind.turbulence,
        comm_delay_steps=spec.factors.comm_delay_steps,
        dropout_prob=spec.factors.dropout.prob,
        min_agents=spec.factors.dropout.min_agents,
        output=spec.output,
        min_altitude_m=lim.min_altitude_m,
        max_altitude_m=lim.max_altitude_m,
        max_items=lim.max_items,
        autopilot=spec.autopilot,
        plan_rollouts=spec.plan_rollouts,
        plan_objective=spec.plan_objective,
    )


def _policy(policy: str, base_dir: Path) -> str:
    """ "builtin", or a checkpoint path resolved against the mission file's folder."""
    if policy == "builtin" or Path(policy).is_absolute():
        return policy
    return str(base_dir / policy)


def _check_launch(launch, area, no_fly, frame, where, loc) -> None:
    point = shapely.Point(launch[1], launch[0])
    for geom in no_fly:
        if geom.contains(point):
            raise where.error(loc, "the launch point is inside a no-fly zone")
    e, n = frame.to_local(launch[0], launch[1])
    local = frame.geometry_to_local(area)
    if local.distance(shapely.Point(float(e), float(n))) > MAX_LAUNCH_DISTANCE_M:
        raise where.error(
            loc, f"the launch point is more than {MAX_LAUNCH_DISTANCE_M / 1000:g} km from the area"
        )


def _polygon(spec: PolygonSpec, loc: tuple[Any, ...], where: Located, base_dir: Path):
    if (spec.polygon is None) == (spec.geojson is None):
        raise where.error(loc, "give exactly one of polygon: [[lat, lon], ...] or geojson: FILE")
    if spec.polygon is not None:
        ploc = (*loc, "polygon")
        pts = [(lon, lat) for lat, lon in spec.polygon]
        if len(pts) > 1 and pts[0] == pts[-1]:
            pts = pts[:-1]
        if len(set(pts)) < 3:
            raise where.error(
                ploc, f"a polygon needs at least 3 distinct points, got {len(set(pts))}"
            )
        geom = shapely.Polygon(pts)
        _valid(geom, ploc, where)
        return geom
    gloc = (*loc, "geojson")
    file = (base_dir / spec.geojson).resolve()
    try:
        data = json.loads(file.read_text(encoding="utf-8"))
    except OSError as err:
        raise where.error(gloc, f"cannot read {spec.geojson} ({err.strerror})") from None
    except UnicodeDecodeError as err:
        raise where.error(
            gloc, f"{spec.geojson} is not a text file (byte {err.start} is not UTF-8)"
        ) from None
    except json.JSONDecodeError as err:
        raise where.error(gloc, f"{spec.geojson} is not valid JSON (line {err.lineno})") from None
    geoms = []
    for g in _geometries(data):
        if g.get("type") not in ("Polygon", "MultiPolygon"):
            continue
        try:
            geom = shape(g)
        except Exception as err:
            raise where.error(gloc, f"{spec.geojson}: bad {g.get('type')} ({err})") from None
        _valid(geom, gloc, where, f"{spec.geojson}: ")
        geoms.append(geom)
    if not geoms:
        raise where.error(gloc, f"{spec.geojson} holds no Polygon or MultiPolygon")
    return shapely.union_all(geoms) if len(geoms) > 1 else geoms[0]


def _geometries(data: Any) -> list[dict]:
    if not isinstance(data, dict):
        return []
    kind = data.get("type")
    if kind == "FeatureCollection":
        features = data.get("features")
        return [g for f in features for g in _geometries(f)] if isinstance(features, list) else []
    if kind == "Feature":
        return _geometries(data.get("geometry"))
    if kind == "GeometryCollection":
        parts = data.get("geometries")
        return [g for p in parts for g in _geometries(p)] if isinstance(parts, list) else []
    return [data]


def _valid(geom: BaseGeometry, loc, where: Located, prefix: str = "") -> None:
    if not geom.is_valid:
        reason = shapely.is_valid_reason(geom)
        hint = "self-intersecting" if "Self-intersection" in reason else reason
        raise where.error(
            loc, f"{prefix}invalid polygon ({hint}); order the points around the boundary"
        )
    if geom.area <= 1e-14:  # square degrees: collinear points up to float error
        raise where.error(loc, f"{prefix}the polygon has zero area")
