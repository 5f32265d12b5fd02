"""The built-in MAVLink vehicle simulator: kinematic PX4-style multicopters with wind.

A separate package from `uavcover`: it speaks MAVLink 2 over UDP (PX4 SITL's port
convention) and imports only pymavlink, numpy and `uavcover.geo`, so the ground side is
tested against the same protocol a real autopilot speaks.

    from sim import SimConfig, Simulator
    with Simulator(SimConfig(vehicles=3, speedup=10)) as sim:
        for e in sim.endpoints:
            print(e.describe())
"""

from sim.config import FaultConfig, PortPlan, SimConfig, WindConfig
from sim.server import Endpoint, Simulator

__all__ = ["Endpoint", "FaultConfig", "PortPlan", "SimConfig", "Simulator", "WindConfig"]
