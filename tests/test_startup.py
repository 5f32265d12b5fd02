"""Start-up stays light: commands import torch, Ray (and the other heavy libraries) only
when they need them. Each check runs the command in a fresh interpreter and reads sys.modules."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TINY = ROOT / "tests" / "fly" / "tiny.yaml"  # lawnmower only: no learned planner

_PROBE = """
import json, sys
from uavcover.cli import main
sys.argv = ["uavcover", *json.loads(sys.argv[1])]
try:
    main()
except SystemExit:
    pass
heavy = ["torch", "matplotlib", "uavcover.learn", "sim", "ray"]
print(json.dumps({m: m in sys.modules for m in heavy}), file=sys.stderr)
"""


def _loaded(args: list[str]) -> dict[str, bool]:
    """Which heavy modules `uavcover ARGS` imported (its own output is discarded)."""
    res = subprocess.run(
        [sys.executable, "-c", _PROBE, json.dumps(args)],
        capture_output=True, text=True, cwd=ROOT, timeout=120,
    )  # fmt: skip
    return json.loads(res.stderr.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def planned(tmp_path_factory) -> tuple[Path, dict[str, bool]]:
    """A plan of the classical-only mission: its log, and what the command imported."""
    out = tmp_path_factory.mktemp("startup") / "plan"
    loaded = _loaded(["plan", str(TINY), "--out", str(out), "--quiet"])
    assert (out / "plan.mcap").is_file()
    return out / "plan.mcap", loaded


def test_a_classical_plan_does_not_load_the_learned_planners(planned) -> None:
    loaded = planned[1]
    assert not loaded["torch"] and not loaded["uavcover.learn"] and not loaded["ray"], loaded


def test_help_imports_no_heavy_library() -> None:
    assert not any(_loaded(["--help"]).values())


def test_inspect_does_not_import_torch(planned) -> None:
    loaded = _loaded(["inspect", str(planned[0])])
    assert not any(loaded[m] for m in ("torch", "uavcover.learn", "sim", "ray")), loaded


def test_the_probe_sees_what_a_command_imports(planned) -> None:
    # the checks above can fail: plan draws plans.png, so it has imported matplotlib
    assert planned[1]["matplotlib"]


def test_planning_with_the_shipped_emac_does_not_import_torch(tmp_path) -> None:
    """The builtin EMAC acts through its numpy export (`learn/npactor.py`)."""
    out = tmp_path / "plan"
    mission = ROOT / "missions" / "example.yaml"
    loaded = _loaded(["plan", str(mission), "--planner", "emac", "--out", str(out), "--quiet"])
    assert (out / "plan.mcap").is_file()
    assert loaded["uavcover.learn"] and not loaded["torch"], loaded
