"""mission.yaml -> validated mission -> rasterized site -> planned, checked MAVLink missions.

Exports the files ground stations open (`.plan`, `.waypoints`, GeoJSON, a PNG map) and the
MCAP log of the planning run (docs/architecture.md, layer mission and the `plan` flow).
"""

from uavcover.mission.load import Mission, Vehicle, load_mission, parse_mission

__all__ = ["Mission", "Vehicle", "load_mission", "parse_mission"]
