"""layout.json beside every plan.mcap and flight.mcap: valid, in the format Foxglove's
*Import layout* reads, naming only topics its log has; the shipped one is the flight's."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from mcap.reader import make_reader

from uavcover.record.layout import (
    FIX,
    FLIGHT_TOPICS,
    GRID,
    LOG_ID,
    MAP_ID,
    PLOT_ID,
    STATS,
    THREE_D_ID,
    View,
    build_layout,
    layout_topics,
    shipped_layout,
)

TINY = Path(__file__).resolve().parents[1] / "fly" / "tiny.yaml"


def _log_topics(path: Path) -> dict[str, str]:
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    return {ch.topic: summary.schemas[ch.schema_id].name for ch in summary.channels.values()}


def _leaves(node: object) -> list[str]:
    if isinstance(node, str):
        return [node]
    assert isinstance(node, dict) and node["direction"] in ("row", "column")
    assert 0 < node["splitPercentage"] < 100
    return _leaves(node["first"]) + _leaves(node["second"])


def _check_format(layout: dict) -> None:
    """The keys of the layout Foxglove exports and imports, every panel placed once."""
    assert {"configById", "layout", "globalVariables", "userNodes", "playbackConfig"} <= set(layout)
    leaves = _leaves(layout["layout"])
    assert sorted(leaves) == sorted(layout["configById"])
    assert {leaf.split("!")[0] for leaf in leaves} == {"map", "3D", "Plot", "RosOut"}
    json.dumps(layout, allow_nan=False)  # strict JSON: no NaN or infinities


@pytest.fixture(scope="module")
def planned(tmp_path_factory) -> Path:
    from uavcover.mission import load_mission
    from uavcover.mission.plan import plan_mission

    out = tmp_path_factory.mktemp("plan") / "out"
    result = plan_mission(load_mission(TINY), out, planners=["lawnmower", "frontier"])
    assert "layout.json" in result.files
    return out


def test_plan_layout_names_only_the_logs_topics(planned: Path):
    layout = json.loads((planned / "layout.json").read_text())
    _check_format(layout)
    topics = _log_topics(planned / "plan.mcap")
    named = layout_topics(layout)
    assert named <= set(topics), named - set(topics)
    panels = layout["configById"]
    flown = {t for t in topics if t.startswith("/plan/lawnmower/")}
    other = {t for t in topics if t.startswith("/plan/frontier/")}
    fixes = {t for t, s in topics.items() if s == FIX}
    # the map: every vehicle of every planner named; the flown ones coloured and shown
    assert fixes == set(panels[MAP_ID]["topicConfig"]) - {"/mission/geojson"}
    assert set(panels[MAP_ID]["topicColors"]) == fixes & flown
    assert set(panels[MAP_ID]["disabledTopics"]) == fixes & other
    assert "/mission/geojson" in panels[MAP_ID]["topicConfig"]
    centre = panels[MAP_ID]["center"]
    assert 47.397 < centre["lat"] < 47.400 and 8.545 < centre["lon"] < 8.549
    # 3D: the flown planner's coverage grid visible, the other's listed and hidden
    grids = panels[THREE_D_ID]["topics"]
    assert set(grids) == {t for t, s in topics.items() if s == GRID}
    assert grids["/plan/lawnmower/coverage"]["visible"] is True
    assert grids["/plan/frontier/coverage"]["visible"] is False
    assert grids["/plan/lawnmower/coverage"]["colorField"] == "coverage"
    # the plot compares every planner
    assert {p["value"] for p in panels[PLOT_ID]["paths"]} == {
        f"{t}.covered_fraction" for t, s in topics.items() if s == STATS
    }
    assert all(p["enabled"] for p in panels[PLOT_ID]["paths"])
    assert panels[LOG_ID]["topicToRender"] == "/log"


def test_flight_layout_names_only_the_logs_topics(tmp_path):
    """A short static flight: layout.json at the start (expected topics), then rewritten
    from what the log holds."""
    from sim import Simulator
    from sim.launch import flight_sim_config
    from uavcover.link.fly import FlyOptions, fly
    from uavcover.mission import load_mission

    mission = load_mission(TINY)
    config = flight_sim_config(len(mission.team), mission.home[0], mission.home[1], 20.0)
    with Simulator(config) as simulator:
        result = fly(
            mission, [e.url for e in simulator.endpoints], tmp_path / "run",
            FlyOptions(time_limit_s=25, land_timeout_s=60),
        )  # fmt: skip
    layout = json.loads((tmp_path / "run" / "layout.json").read_text())
    _check_format(layout)
    topics = _log_topics(result.log_path)
    assert layout_topics(layout) <= set(topics)
    panels = layout["configById"]
    assert set(panels[MAP_ID]["topicColors"]) == {"/fly/a/fix", "/fly/b/fix"}
    assert panels[THREE_D_ID]["topics"]["/fly/coverage"]["visible"] is True
    assert [p["value"] for p in panels[PLOT_ID]["paths"]] == ["/fly/stats.covered_fraction"]
    # the static flight's plan folder has its own
    plan_layout = json.loads((tmp_path / "run" / "plan" / "layout.json").read_text())
    assert layout_topics(plan_layout) <= set(_log_topics(tmp_path / "run" / "plan" / "plan.mcap"))


def test_layout_without_some_panels_topics_names_nothing_else():
    layout = build_layout({"/log": "foxglove.Log"})
    _check_format(layout)
    assert layout_topics(layout) == {"/log"}
    layout = build_layout({"/x/fix": FIX}, hidden=["/x/fix"])
    assert layout["configById"][MAP_ID]["disabledTopics"] == ["/x/fix"]
    assert layout_topics(layout) == {"/x/fix"}
    assert "topicToRender" not in layout["configById"][LOG_ID]


def test_the_shipped_layout_is_the_flights_and_is_package_data():
    shipped = shipped_layout()
    assert shipped == json.loads(json.dumps(build_layout(FLIGHT_TOPICS)))
    _check_format(shipped)
    assert layout_topics(shipped) == set(FLIGHT_TOPICS)


@pytest.mark.parametrize("extent", [200, 600, 5000, 1e6])
def test_map_zoom_is_the_closest_that_fits_the_area(extent):
    import math

    def pixels(z: int) -> float:  # the area and its margin on a web map at zoom z
        return 1.5 * extent / (156_543.03 * math.cos(math.radians(47.4)) / 2**z)

    z = View(47.4, 8.5, extent).zoom()
    assert pixels(z) <= 500 < pixels(z + 1)


# Keys of the layout format the app exports that the SDK's newer layout model has no field
# for: the panel title (kept in the panel's config in that format) and the Map's centre.
_LEGACY_KEYS = {"title", "center"}


def _camel(name: str) -> str:
    head, *rest = name.split("_")
    return head + "".join(w.capitalize() for w in rest)


def _check_against(config: dict, cls: type, where: str) -> None:
    """Every key of config is a field of the SDK's generated settings class cls (foxglove-sdk
    `foxglove.layouts`, generated from the app's own panel settings), and every value of a
    field typed as a set of literals is one of them."""
    import dataclasses
    import typing

    hints = typing.get_type_hints(cls)
    fields = {_camel(f.name): hints[f.name] for f in dataclasses.fields(cls)}
    for key, value in config.items():
        assert key in fields or key in _LEGACY_KEYS, f"{where}.{key}: not a {cls.__name__} field"
        literals = [
            a for a in typing.get_args(fields.get(key)) if typing.get_origin(a) is typing.Literal
        ] + ([fields[key]] if typing.get_origin(fields.get(key)) is typing.Literal else [])
        allowed = {v for lit in literals for v in typing.get_args(lit)}
        if allowed:
            assert value in allowed, f"{where}.{key}: {value!r} is not one of {sorted(allowed)}"


def test_panel_settings_are_the_apps_own(planned: Path):
    """Checked against foxglove-sdk's layout model, so Import layout finds what it expects."""
    fl = pytest.importorskip("foxglove.layouts")
    panels = json.loads((planned / "layout.json").read_text())["configById"]
    m, d3, plot, log = panels[MAP_ID], panels[THREE_D_ID], panels[PLOT_ID], panels[LOG_ID]
    _check_against(m, fl.MapConfig, "map")
    for topic, settings in m["topicConfig"].items():
        _check_against(settings, fl.MapTopicSettings, f"map.topicConfig[{topic}]")
    _check_against(d3, fl.ThreeDeeConfig, "3D")
    _check_against(d3["cameraState"], fl.ThreeDeeCameraState, "3D.cameraState")
    _check_against(d3["publish"], fl.ThreeDeePublishSettings, "3D.publish")
    for topic, settings in d3["topics"].items():
        _check_against(settings, fl.BaseRendererGridTopicSettings, f"3D.topics[{topic}]")
    _check_against(plot, fl.PlotConfig, "Plot")
    for i, series in enumerate(plot["paths"]):
        _check_against(series, fl.PlotSeries, f"Plot.paths[{i}]")
    _check_against(log, fl.LogConfig, "Log")
