"""Failsafes checked every tick while flying: battery, geofence, GCS link loss (PX4-like).

Each one fires once per occurrence (latched) so that a pilot can take over again; the
fence and link latches clear when the vehicle is back inside / the GCS is heard again.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from sim.mav import mavlink
from sim.modes import Mode

if TYPE_CHECKING:
    from sim.vehicle import Vehicle

__all__ = ["check_failsafes"]

M = mavlink
_RTL_ACTION = 2  # NAV_DLL_ACT: return
# GF_ACTION (PX4's enum): 0 none, 1 warning, 2 hold (loiter), 3 return, 4 terminate, 5 land
_GF_NONE, _GF_WARN, _GF_HOLD, _GF_RTL, _GF_TERMINATE, _GF_LAND = range(6)


def _return(v: Vehicle) -> None:
    if v.mode not in (Mode.RTL, Mode.LAND):
        v.set_mode(Mode.RTL)


def check_failsafes(v: Vehicle) -> None:
    """Trigger the failsafe actions whose conditions hold now."""
    if not v.armed or v.body.on_ground:
        return
    p, latched, frac = v.params, v.failsafe_latched, v.battery.frac
    if frac <= p["BAT_CRIT_THR"] and "battery_critical" not in latched:
        latched.add("battery_critical")
        v.statustext(M.MAV_SEVERITY_EMERGENCY, "Critical battery: landing")
        v.set_mode(Mode.LAND)
        return
    if frac <= p["BAT_LOW_THR"] and "battery_low" not in latched:
        latched.add("battery_low")
        v.statustext(M.MAV_SEVERITY_CRITICAL, "Low battery: returning to launch")
        _return(v)
        return
    if not v.fence.empty and int(p["GF_ACTION"]) != _GF_NONE:
        inside = v.fence.contains(v.body.east_m, v.body.north_m)
        if not inside and "fence" not in latched and v.mode not in (Mode.RTL, Mode.LAND):
            latched.add("fence")
            _fence_action(v, int(p["GF_ACTION"]))
            if not v.alive:
                return
        elif inside:
            latched.discard("fence")
    last = v.last_gcs_heartbeat_link_s
    if (
        int(p["NAV_DLL_ACT"]) == _RTL_ACTION
        and last is not None
        and "link" not in latched
        and v.link_time_s - last > p["COM_DL_LOSS_T"]
    ):
        latched.add("link")
        v.statustext(M.MAV_SEVERITY_CRITICAL, "Data link lost: returning to launch")
        _return(v)


def _fence_action(v: Vehicle, action: int) -> None:
    """PX4's geofence breach actions (GF_ACTION), each announced like PX4's navigator does."""
    if action == _GF_WARN:
        v.statustext(M.MAV_SEVERITY_CRITICAL, "Geofence breached")
    elif action == _GF_HOLD:
        v.statustext(M.MAV_SEVERITY_CRITICAL, "Geofence breached: holding")
        v.reposition_target = None  # hold where it is, not at an earlier reposition target
        v.set_mode(Mode.HOLD, force_reactivate=True)
    elif action == _GF_TERMINATE:
        v.statustext(M.MAV_SEVERITY_EMERGENCY, "Geofence breached: flight termination")
        v.kill("flight termination (geofence)")
    elif action == _GF_LAND:
        v.statustext(M.MAV_SEVERITY_CRITICAL, "Geofence breached: landing")
        v.set_mode(Mode.LAND)
    else:
        v.statustext(M.MAV_SEVERITY_CRITICAL, "Geofence breached: returning")
        _return(v)
