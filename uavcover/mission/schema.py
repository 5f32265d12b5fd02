"""The mission.yaml schema v1 (docs/mission.md) as pydantic models, validated once at the edge.

Unknown keys are rejected. Range errors say "must be between A and B" so that the loader's
one-line message (`mission.yaml:12 team[1].sensor.hfov_deg: must be between 1 and 179`)
reads as a fix. Geometry (polygon validity, no-fly inside the area) is checked by the
loader, which knows where each polygon is in the file.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BaseModel, BeforeValidator, ConfigDict, Field, StrictStr


def _between(lo: float, hi: float, unit: str = ""):
    def check(v: float) -> float:
        if not lo <= v <= hi:
            raise ValueError(f"must be between {lo:g} and {hi:g}{unit}, got {v:g}")
        return v

    return AfterValidator(check)


def _at_least(lo: float, strict: bool = False):
    def check(v: float) -> float:
        if v < lo or (strict and v == lo):
            raise ValueError(
                f"must be {'greater than' if strict else 'at least'} {lo:g}, got {v:g}"
            )
        return v

    return AfterValidator(check)


def _heading(v: Any) -> Any:
    if isinstance(v, str):
        if v != "auto":
            raise ValueError(f"must be 'auto' or a number of degrees, got {v!r}")
        return None
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError(f"must be 'auto' or a number of degrees, got {v!r}")
    if not -360.0 <= float(v) <= 360.0:
        raise ValueError(f"must be between -360 and 360 degrees, got {v:g}")
    return float(v)


def _rollouts(v: Any) -> Any:
    if v == "auto":
        return None
    if isinstance(v, bool) or not isinstance(v, int):
        raise ValueError(f"must be 'auto' or a whole number of rollouts, got {v!r}")
    if not 1 <= v <= 256:
        raise ValueError(f"must be 'auto' or between 1 and 256, got {v}")
    return v


Lat = Annotated[float, _between(-90, 90)]
Lon = Annotated[float, _between(-180, 180)]
LatLon = tuple[Lat, Lon]
Probability = Annotated[float, _between(0, 1)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class PolygonSpec(_Strict):
    """A polygon as [lat, lon] pairs, or a GeoJSON file (lon, lat) relative to mission.yaml."""

    polygon: list[LatLon] | None = None
    geojson: StrictStr | None = None


class GridSpec(_Strict):
    cell_size_m: Annotated[float, _between(0.5, 1000, " m")]
    heading_deg: Annotated[float | None, BeforeValidator(_heading)] = None


class SensorSpec(_Strict):
    hfov_deg: Annotated[float, _between(1, 179)] | None = None
    footprint_m: Annotated[float, _at_least(0, strict=True)] | None = None


class VehicleSpec(_Strict):
    id: Annotated[StrictStr, Field(pattern=r"^[A-Za-z0-9_.-]{1,32}$")]
    sensor: SensorSpec
    launch: LatLon | None = None
    endurance_s: Annotated[float, _between(10, 36000, " s")] | None = None
    """Flight time at cruise on a full battery; None: `endurance.DEFAULT_ENDURANCE_S`."""


class WindSpec(_Strict):
    speed_m_s: Annotated[float, _between(0, 40, " m/s")] = 0.0
    from_deg: Annotated[float, _between(0, 360)] = 0.0
    turbulence: Probability = 0.0


class DropoutSpec(_Strict):
    prob: Probability = 0.0
    min_agents: Annotated[int, _at_least(1)] = 1


class FactorsSpec(_Strict):
    wind: WindSpec = WindSpec()
    comm_delay_steps: Annotated[int, _between(0, 100)] = 0
    dropout: DropoutSpec = DropoutSpec()


class LimitsSpec(_Strict):
    """Safety limits (an optional section beyond the README's example; defaults shown)."""

    min_altitude_m: Annotated[float, _between(0, 10000, " m")] = 5.0
    max_altitude_m: Annotated[float, _between(1, 10000, " m")] = 120.0
    max_items: Annotated[int, _between(4, 100000)] = 1000


class MissionSpec(_Strict):
    name: Annotated[StrictStr, Field(pattern=r"^[A-Za-z0-9_.-]{1,64}$")]
    area: PolygonSpec
    no_fly: list[PolygonSpec] = []
    grid: GridSpec
    altitude_m: Annotated[float, _between(1, 10000, " m")]
    speed_m_s: Annotated[float, _between(0.5, 50, " m/s")]
    home: LatLon
    team: Annotated[list[VehicleSpec], Field(min_length=1, max_length=64)]
    planners: Annotated[list[StrictStr], Field(min_length=1)] = ["nrl"]
    policy: StrictStr = "builtin"
    plan_rollouts: Annotated[int | None, BeforeValidator(_rollouts)] = None  # None: auto
    plan_objective: Literal["last_landing", "full_coverage"] = "last_landing"
    max_steps: Annotated[int, _between(1, 100000)] = 400
    factors: FactorsSpec = FactorsSpec()
    output: StrictStr | None = None
    limits: LimitsSpec = LimitsSpec()
    autopilot: Literal["px4", "ardupilot"] = "px4"
