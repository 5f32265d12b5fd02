"""The ground side of MAVLink: connections, the mission protocol client, commands,
telemetry, signing -- and `fly`, which flies a planned mission through them.

Talks to vehicles only over MAVLink (pymavlink), so it works the same against the
built-in simulator and a PX4 or ArduPilot autopilot.
"""

from uavcover.link.commands import CommandError
from uavcover.link.connection import Link, connect
from uavcover.link.mission import MissionTransferError, Timeouts
from uavcover.link.telemetry import Fix, VehicleState

__all__ = [
    "CommandError",
    "Fix",
    "Link",
    "MissionTransferError",
    "Timeouts",
    "VehicleState",
    "connect",
]
