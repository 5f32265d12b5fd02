"""Whether each vehicle's share of a plan fits its battery (docs/mission.md, *Endurance*).

A vehicle's share is the flight time of its mission: the climb after takeoff, the transit
from its launch point, the survey, the return and the descent (`plan._figures`: track at
cruise plus climb and descent). It fits when it is at most the vehicle's endurance less
the battery reserve that `uavcover fly` keeps for the landing and the unforeseen
(`RESERVE_PCT`, the same reserve the flight's battery watch sends vehicles home at).

A share that does not fit is a warning, not a refusal: the plan is written, and the
printed table, summary.json and the log say which vehicle is short by how much. The
flight brings such a vehicle home at its reserve and re-plans its rest; a crew may also
swap batteries. What a crew must not get is a plan that silently cannot be flown.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

#: Battery (percent of a full pack) kept for landing and the unforeseen: a plan's share
#: must fit in the rest, and a flight sends a vehicle home before it dips below it.
RESERVE_PCT = 20.0
#: Flight time at cruise on a full pack when `team[].endurance_s` is not set, seconds:
#: about what the simulator's default pack (SIM_BAT_FLT_S = 1500 s of hover, a little
#: more drain in fast flight: 1324 s at 8 m/s) gives, rounded down.
DEFAULT_ENDURANCE_S = 1300.0


@dataclass(frozen=True)
class EnduranceCheck:
    """One vehicle's share against its battery.

    flight_s:    the share's flight time (climb, transit, survey, return, descent), s.
    endurance_s: flight time at cruise on a full pack, s (`DEFAULT_ENDURANCE_S` if unset).
    usable_s:    endurance_s less the `RESERVE_PCT` reserve, s.
    assumed:     True when the mission does not give this vehicle's endurance_s.
    """

    vehicle_id: str
    flight_s: float
    endurance_s: float
    usable_s: float
    assumed: bool

    @property
    def fits(self) -> bool:
        """Whether the share is flown before the reserve is reached."""
        return self.flight_s <= self.usable_s

    def row(self) -> dict[str, Any]:
        """The JSON form (summary.json, `plan --json`)."""
        return {
            "vehicle": self.vehicle_id,
            "flight_s": round(self.flight_s, 1),
            "endurance_s": round(self.endurance_s, 1),
            "usable_s": round(self.usable_s, 1),
            "endurance_assumed": self.assumed,
            "fits": self.fits,
        }

    def warning(self) -> str | None:
        """One line with the numbers when the share does not fit, else None."""
        if self.fits:
            return None
        source = "the default; set team[].endurance_s" if self.assumed else "team[].endurance_s"
        return (
            f"{self.vehicle_id}: share {self.flight_s:.0f} s of flight is over its "
            f"{self.usable_s:.0f} s above the {RESERVE_PCT:g} % reserve (endurance "
            f"{self.endurance_s:.0f} s, {source}) by {self.flight_s - self.usable_s:.0f} s; "
            "`uavcover fly` brings it home at the reserve and re-plans the rest, a .plan "
            "flown alone will not finish (add a vehicle or a battery change)"
        )


def check_endurance(
    vehicle_ids: list[str], endurance_s: list[float | None], flight_s: list[float]
) -> list[EnduranceCheck]:
    """Per vehicle, its share's flight time (s) against its endurance (s; None: the
    default) less the reserve."""
    out = []
    for vid, end, t in zip(vehicle_ids, endurance_s, flight_s, strict=True):
        e = DEFAULT_ENDURANCE_S if end is None else float(end)
        out.append(EnduranceCheck(vid, float(t), e, e * (1.0 - RESERVE_PCT / 100.0), end is None))
    return out
