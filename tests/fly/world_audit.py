"""Audit a flight log against the world only the simulator knew (tests and docs/fly.md).

    .venv/bin/python tests/fly/world_audit.py FLIGHT.mcap MISSION.yaml WORLD.geojson [--json]

Every GLOBAL_POSITION_INT the vehicles sent (from the log's /mavlink/raw, not the thinned
/fly/<vehicle>/fix) is checked: inside a footprint at least as tall as its altitude above
home (a collision), inside a no-fly zone; and where each vehicle's last fix is (home, on
the ground). The ground never reads the world; this checker, outside it, does.
"""

from __future__ import annotations

import base64
import json
import math
import os
import sys
from pathlib import Path
from typing import Any

os.environ.setdefault("MAVLINK20", "1")
from mcap.reader import make_reader
from pymavlink.dialects.v20 import common as mavlink
from shapely.geometry import Point, shape

from sim.world import World
from uavcover.mission import load_mission


def audit(log: str | Path, mission_file: str | Path, world_file: str | Path) -> dict[str, Any]:
    """Fixes checked, fixes inside an obstacle or a no-fly zone, each vehicle's last fix."""
    mission = load_mission(mission_file)
    world = World.load(world_file)
    polys = [
        (shape({"type": "Polygon", "coordinates": [[(lo, la) for la, lo in r] for r in b.rings]}),
         b.height_m)
        for b in world.buildings
    ]  # fmt: skip
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True
    fixes = in_obstacle = in_no_fly = 0
    last: dict[int, Any] = {}
    with open(log, "rb") as f:
        for _, _, msg in make_reader(f).iter_messages(topics=["/mavlink/raw"]):
            frame = json.loads(msg.data)
            if frame["direction"] != "rx":
                continue
            for m in parser.parse_buffer(base64.b64decode(frame["data"])) or []:
                if m.get_type() != "GLOBAL_POSITION_INT":
                    continue
                fixes += 1
                lat, lon, alt = m.lat * 1e-7, m.lon * 1e-7, m.relative_alt * 1e-3
                last[m.get_srcSystem()] = (lat, lon, alt)
                p = Point(lon, lat)
                if alt > 0.5 and any(h >= alt and poly.contains(p) for poly, h in polys):
                    in_obstacle += 1
                if any(z.contains(p) for z in mission.no_fly):
                    in_no_fly += 1
    ends = {}
    for sysid, (lat, lon, alt) in sorted(last.items()):
        v = mission.team[sysid - 1]
        # the simulator starts vehicle i 5 i m east of home: that is where it returns
        la, lo = mission.home
        lo += 5.0 * (sysid - 1) / (111_320.0 * math.cos(math.radians(la)))
        d = math.hypot((lat - la) * 111_320.0, (lon - lo) * 111_320.0 * math.cos(math.radians(la)))
        ends[v.id] = {"from_home_m": round(d, 1), "alt_m": round(alt, 1)}
    return {"fixes": fixes, "in_obstacle": in_obstacle, "in_no_fly": in_no_fly, "last": ends}


def main(argv: list[str]) -> int:
    """Print the audit (one line, or JSON with --json)."""
    args = [a for a in argv if a != "--json"]
    if len(args) != 3:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    a = audit(*args)
    if "--json" in argv:
        print(json.dumps(a))
        return 0
    home = all(e["from_home_m"] < 3.0 and e["alt_m"] < 0.5 for e in a["last"].values())
    print(
        f"{a['fixes']} fixes: {a['in_obstacle']} inside an obstacle, {a['in_no_fly']} inside a "
        f"no-fly zone; every vehicle home on the ground: {'yes' if home else 'no'} ("
        + ", ".join(f"{k} {e['from_home_m']} m, {e['alt_m']} m up" for k, e in a["last"].items())
        + ")"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
