"""Fixtures: a lockstep simulator on ephemeral loopback ports and a pymavlink ground."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from sim_ground import Ground, make_sim

from sim import Simulator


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
