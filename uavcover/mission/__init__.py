"""mission.yaml -> validated mission -> rasterized site -> planned, checked MAVLink missions.

Exports the files ground stations open (`.plan`, `.waypoints`, GeoJSON, a PNG map) and the
MCAP log of the planning run (see DESIGN.md, layer mission).
"""

from uavcover.mission.load import Mission, Vehicle, load_mission, parse_mission

__all__ = ["Mission", "Vehicle", "load_mission", "parse_mission"]
