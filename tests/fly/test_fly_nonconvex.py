"""Reactive EMAC flies non-convex free space to full coverage: a no-fly wall with a gap
(U-shaped free space) and an L-shaped area with a no-fly hole and a narrow passage.

Slow (a few minutes of simulated flight each at 40x): `make test-slow`.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from uavcover.cli import app

MISSIONS = Path(__file__).resolve().parents[2] / "missions"
runner = CliRunner()


@pytest.mark.slow
@pytest.mark.parametrize("mission", ["u-wall.yaml", "l-hole.yaml"])
def test_reactive_emac_covers_non_convex_free_space(tmp_path: Path, mission: str) -> None:
    res = runner.invoke(
        app,
        [
            "fly",
            str(MISSIONS / mission),
            "--sim",
            "--speedup",
            "40",
            "--mode",
            "reactive",
            "--out",
            str(tmp_path / "run"),
            "--json",
        ],
    )
    assert res.exit_code == 0, res.output
    out = json.loads(res.output.strip().splitlines()[-1])
    assert out["covered_fraction"] >= 0.99, out
    assert not out["losses"], out
