"""Fixtures: a lockstep simulator on ephemeral loopback ports and a pymavlink ground."""

from __future__ import annotations

import math
from collections.abc import Iterator

import pytest
from sim_ground import Ground

from sim import PortPlan, SimConfig, Simulator


def make_sim(**overrides) -> Simulator:
    """A started lockstep simulator (ephemeral ports); the caller stops it."""
    overrides.setdefault("ports", PortPlan.ephemeral())
    overrides.setdefault("lockstep", True)
    return Simulator(SimConfig(**overrides)).start()


@pytest.fixture
def sim() -> Iterator[Simulator]:
    s = make_sim()
    yield s
    s.stop()


@pytest.fixture
def ground(sim: Simulator) -> Iterator[Ground]:
    g = Ground(sim)
    g.heartbeat()
    assert g.wait("HEARTBEAT", timeout_s=2.0) is not None
    yield g
    g.close()


def square_items(
    lat: float, lon: float, side_m: float = 100.0, alt_m: float = 20.0, rtl: bool = True
) -> list[tuple]:
    """Takeoff, a square north-east of (lat, lon), back to the start, then RTL."""
    dlat = side_m / 111_320.0
    dlon = dlat / math.cos(math.radians(lat))
    items = [(6, 22, 0.0, 0.0, 0.0, math.nan, lat, lon, alt_m)]
    for a, b in [(dlat, 0.0), (dlat, dlon), (0.0, dlon), (0.0, 0.0)]:
        items.append((6, 16, 0.0, 2.0, 0.0, math.nan, lat + a, lon + b, alt_m))
    if rtl:
        items.append((2, 20, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    return items
