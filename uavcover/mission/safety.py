"""The safety check every mission passes before anything is written.

- every survey leg (waypoint to waypoint) lies inside the area, within half a cell;
- every leg, including the transit from launch to the first waypoint and the return to
  launch, stays out of every no-fly zone (touching a boundary is allowed);
- every positional item's altitude is within [min_altitude_m, max_altitude_m];
- the item count is within max_items;
- no two active vehicles are in one cell at the same step of the planning rollout.

A violation raises `MissionError` naming the planner, the vehicle, the item and the zone.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import shapely

from uavcover.errors import MissionError
from uavcover.mission.items import MAV_CMD_NAV_WAYPOINT, VehicleMission
from uavcover.mission.site import Site


def check_missions(
    planner: str,
    missions: Sequence[VehicleMission],
    site: Site,
    trail: np.ndarray,
    trail_active: np.ndarray,
    min_altitude_m: float,
    max_altitude_m: float,
    max_items: int,
) -> None:
    """Raise MissionError on the first violation. trail (T+1, n, 2), trail_active (T+1, n)."""
    tol = 0.5 * site.grid.cell_m
    inside = site.area_local.buffer(tol + 1e-6)
    shapely.prepare(inside)
    zones = list(site.no_fly_local)
    for z in zones:
        shapely.prepare(z)
    for m in missions:
        who = f"safety check ({planner}): vehicle {m.vehicle_id}"
        if len(m.items) > max_items:
            raise MissionError(
                f"{who}: {len(m.items)} mission items exceed the limit of {max_items} "
                "(raise limits.max_items or use a larger grid.cell_size_m)"
            )
        for it in m.items:
            if it.is_positional and not min_altitude_m <= it.z <= max_altitude_m:
                raise MissionError(
                    f"{who} item {it.seq}: altitude {it.z:g} m is outside the limits "
                    f"[{min_altitude_m:g}, {max_altitude_m:g}] m"
                )
        wps = [it for it in m.items if it.command == MAV_CMD_NAV_WAYPOINT]
        if not wps:
            continue
        first = m.start or m.home
        lat = np.array([first[0]] + [w.lat_deg for w in wps] + [m.home[0]])
        lon = np.array([first[1]] + [w.lon_deg for w in wps] + [m.home[1]])
        e, n = site.frame.to_local(lat, lon)
        pts = np.stack([e, n], axis=1)
        seqs = [wps[0].seq] + [w.seq for w in wps] + [m.items[-1].seq]
        legs = shapely.linestrings(np.stack([pts[:-1], pts[1:]], axis=1))
        survey = shapely.points(pts[1:2]) if len(wps) == 1 else legs[1:-1]
        bad = ~shapely.covered_by(survey, inside)
        if bad.any():
            i = int(np.argmax(bad))
            seq = wps[i + 1].seq if len(wps) > 1 else wps[0].seq
            raise MissionError(
                f"{who} item {seq}: the leg leaves the area by more than half a cell"
            )
        for zi, zone in enumerate(zones):
            hit = shapely.intersects(legs, zone) & ~shapely.touches(legs, zone)
            if hit.any():
                i = int(np.argmax(hit))
                what = (
                    ("transit from launch" if m.start is None else "transit from where it is")
                    if i == 0
                    else ("return to launch" if i == len(legs) - 1 else "leg")
                )
                raise MissionError(
                    f"{who} item {seqs[i + 1]}: the {what} crosses no-fly zone no_fly[{zi}]"
                )
    _check_separation(planner, missions, trail, trail_active)


def _check_separation(planner, missions, trail: np.ndarray, active: np.ndarray) -> None:
    t_len, n = active.shape
    if n < 2:
        return
    flat = trail[..., 0].astype(np.int64) * 65536 + trail[..., 1].astype(np.int64)
    # Inactive vehicles get unique sentinel keys so that they never clash.
    sentinel = -1 - np.arange(n)[None, :] - n * np.arange(t_len)[:, None]
    keys = np.where(active, flat, sentinel)
    srt = np.sort(keys, axis=1)
    clash = np.any(srt[:, 1:] == srt[:, :-1], axis=1)
    if clash.any():
        t = int(np.argmax(clash))
        row = keys[t]
        both = [i for i in range(n) if (row == row[i]).sum() > 1]
        ids = ", ".join(missions[i].vehicle_id for i in both)
        cell = tuple(int(v) for v in trail[t, both[0]])
        raise MissionError(
            f"safety check ({planner}): vehicles {ids} share cell {cell} at step {t}"
        )
