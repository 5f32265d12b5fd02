"""The layers (docs/architecture.md) point one way: a module imports its own layer and lower ones.

    geo <- env <- planners <- learn <- mission <- link <- cli
    record: a leaf (mcap + stdlib), importable from mission upwards
    errors, yamlfile and the package's __init__: importable from every layer
    sim: a separate package; may import only uavcover.geo; only the CLI may import it

planners and learn sit side by side in the diagram; learn may use the planners' interface
and evaluation harness, planners never import learn (the mission layer joins them).
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RANK = {"geo": 0, "env": 1, "planners": 2, "learn": 3, "mission": 4, "link": 5, "cli": 6}
# the error root, the version and YAML read with line numbers: importable everywhere
SHARED = {"errors", "__init__", "yamlfile"}


def _imports(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    names: list[str] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.append(node.module)
    return names


def _layer_of(path: Path) -> str:
    rel = path.relative_to(ROOT / "uavcover")
    return rel.parts[0].removesuffix(".py")


def _target(name: str) -> str | None:
    parts = name.split(".")
    if parts[0] != "uavcover":
        return None
    return parts[1] if len(parts) > 1 else "__init__"


def test_uavcover_layers_point_one_way() -> None:
    bad = []
    for path in sorted((ROOT / "uavcover").rglob("*.py")):
        layer = _layer_of(path)
        for name in _imports(path):
            if name.split(".")[0] == "sim" and layer != "cli":
                bad.append(f"{path.relative_to(ROOT)} imports the simulator ({name})")
                continue
            target = _target(name)
            if target is None or target in SHARED or target == layer:
                continue
            if layer == "record":
                bad.append(f"{path.relative_to(ROOT)}: record is a leaf but imports {name}")
            elif target == "record":
                if RANK.get(layer, 99) < RANK["mission"]:
                    bad.append(f"{path.relative_to(ROOT)}: {layer} may not import record ({name})")
            elif RANK.get(target, 99) > RANK.get(layer, 99):
                bad.append(f"{path.relative_to(ROOT)}: {layer} imports higher layer {name}")
    assert not bad, "\n".join(bad)


def test_sim_talks_to_uavcover_only_through_geo() -> None:
    sim = ROOT / "sim"
    bad = []
    for path in sorted(sim.rglob("*.py")) if sim.exists() else []:
        for name in _imports(path):
            target = _target(name)
            if target is not None and target not in ("geo", "errors", "__init__"):
                bad.append(f"{path.relative_to(ROOT)} imports {name}")
    assert not bad, "\n".join(bad)


def test_the_checker_sees_a_violation(tmp_path: Path) -> None:
    # A higher-layer import is what the test above must catch.
    f = tmp_path / "x.py"
    f.write_text("import uavcover.cli\nfrom uavcover.env import core\n")
    assert _imports(f) == ["uavcover.cli", "uavcover.env"]
    assert RANK[_target("uavcover.cli")] > RANK["env"]


def test_only_the_simulator_reads_the_world() -> None:
    """The world (obstacles the planner does not know) is the simulator's alone: the ground
    learns obstacles from OBSTACLE_DISTANCE. No uavcover module -- the CLI included, which
    only hands the file's path to `sim.launch` -- imports `sim.world` or builds a `World`,
    and nothing in the ground's layers mentions the simulator's world module."""
    bad = []
    for path in sorted((ROOT / "uavcover").rglob("*.py")):
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = {a.name for a in node.names}
                if node.module == "sim.world" or (node.module == "sim" and "world" in names):
                    bad.append(f"{path.relative_to(ROOT)} imports the world ({node.module})")
            elif isinstance(node, ast.Import):
                bad += [
                    f"{path.relative_to(ROOT)} imports {a.name}"
                    for a in node.names
                    if a.name.startswith("sim.world")
                ]
            elif (
                isinstance(node, ast.Attribute)
                and node.attr in ("from_geojson", "load")
                and isinstance(node.value, ast.Name)
                and node.value.id == "World"
            ):
                bad.append(f"{path.relative_to(ROOT)}:{node.lineno} builds a World")
    assert not bad, "\n".join(bad)
    # and the module that does read it is the simulator's
    world = (ROOT / "sim" / "world.py").read_text()
    assert "def load(" in world and "class World" in world


def test_the_world_rule_sees_a_violation(tmp_path: Path) -> None:
    f = tmp_path / "x.py"
    f.write_text("from sim.world import World\nw = World.load('w.geojson')\n")
    assert "sim.world" in _imports(f)
