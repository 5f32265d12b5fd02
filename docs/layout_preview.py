"""Draw a preview of a log's Foxglove layout (the README's picture): the four panels of the
`layout.json` beside the log, in its arrangement, from the log's own messages.

    python docs/layout_preview.py logs/<run>/flight.mcap docs/foxglove-layout.png

Reads only what the layout names, at a playhead (when the first plotted series reaches
60 % coverage): the Map's fix tracks up to it (in the layout's colours) over the last
`/mission/geojson`, the 3D panel's visible grid as it was then (shaded as the layout's
gradient; cells drawn unrotated), the Plot's series with the playhead, the Log's last
lines. It is a matplotlib drawing of the data, not a screenshot of Foxglove.
"""

from __future__ import annotations

import base64
import json
import sys
from collections import defaultdict
from datetime import UTC, datetime
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import LinearSegmentedColormap, to_rgba
from mcap.reader import make_reader

from uavcover.record.layout import LOG_ID, MAP_ID, PLOT_ID, THREE_D_ID

LEVELS = {1: "DEBUG", 2: "INFO", 3: "WARN", 4: "ERROR", 5: "FATAL"}


def _messages(log: Path) -> dict[str, list[tuple[int, dict]]]:
    out: dict[str, list[tuple[int, dict]]] = defaultdict(list)
    with open(log, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages(log_time_order=True):
            if channel.topic != "/mavlink/raw":
                out[channel.topic].append((message.log_time, json.loads(message.data)))
    return out


def _draw_geojson(ax: plt.Axes, fc: dict) -> None:
    for feature in fc["features"]:
        geom, style = feature["geometry"], feature["properties"].get("style", {})
        kind = feature["properties"].get("kind", "")
        if kind == "grid":
            continue  # the cell outlines would hide the tracks at this size
        colour = style.get("color", "#333333")
        polys = {"Polygon": [geom["coordinates"]], "MultiPolygon": geom["coordinates"]}
        for poly in polys.get(geom["type"], []):
            ring = np.asarray(poly[0])
            ax.fill(ring[:, 0], ring[:, 1], color=colour, alpha=style.get("fillOpacity", 0.1))
            ax.plot(ring[:, 0], ring[:, 1], color=colour, lw=1.2,
                    ls="--" if style.get("dashArray") else "-")  # fmt: skip
        if geom["type"] == "LineString":
            line = np.asarray(geom["coordinates"])
            ax.plot(line[:, 0], line[:, 1], color=colour, lw=0.6, alpha=0.35)


def main(log: Path, png: Path) -> None:
    """Draw the preview of log's layout.json into png."""
    layout = json.loads(log.with_name("layout.json").read_text())
    panels = layout["configById"]
    everything = _messages(log)
    first = panels[PLOT_ID]["paths"][0]["value"].rsplit(".", 1)
    stats = everything[first[0]]
    playhead = next((t for t, d in stats if d[first[1]] >= 0.6), stats[-1][0])
    msgs = {k: [(t, d) for t, d in v if t <= playhead] for k, v in everything.items()}
    t0 = min(t for v in everything.values() for t, _ in v)
    fig = plt.figure(figsize=(13, 7.2))
    grid = fig.add_gridspec(3, 2, width_ratios=[55, 45], height_ratios=[45, 27.5, 27.5])
    fig.suptitle(
        f"layout.json of {log.name}, at {(playhead - t0) / 1e9:.1f} s (preview)",
        fontsize=11,
    )

    ax = fig.add_subplot(grid[:, 0])
    m = panels[MAP_ID]
    geo = [t for t, c in m["topicConfig"].items() if c.get("historyMode") == "none"]
    for topic in geo:
        if msgs.get(topic):
            _draw_geojson(ax, json.loads(msgs[topic][-1][1]["geojson"]))
    for topic, colour in m["topicColors"].items():
        pts = np.array([(d["longitude"], d["latitude"]) for _, d in msgs.get(topic, [])])
        if len(pts):
            ax.plot(pts[:, 0], pts[:, 1], color=colour, lw=1.6, label=topic)
            ax.plot(*pts[-1], "o", color=colour, ms=6)
    ax.set_aspect(1 / np.cos(np.radians(m["center"]["lat"])))
    ax.ticklabel_format(useOffset=False, style="plain")
    ax.legend(loc="lower left", fontsize=8)
    ax.set_title("Map", loc="left", fontsize=10)
    ax.tick_params(labelsize=7)

    ax = fig.add_subplot(grid[0, 1])
    shown = {t: c for t, c in panels[THREE_D_ID]["topics"].items() if c["visible"]}
    for topic, cfg in shown.items():
        if not msgs.get(topic):
            continue
        g = msgs[topic][-1][1]
        raw = np.frombuffer(base64.b64decode(g["data"]), np.uint8)
        cells = raw.reshape(-1, g["row_stride"])[:, :: g["cell_stride"]][:, : g["column_count"]]
        lo, hi = (to_rgba(c) for c in cfg["gradient"])
        cmap = LinearSegmentedColormap.from_list("layout", [lo, hi])
        # cell corners in frame `map` (east/north metres): the grid's pose, x along columns
        pose = g["pose"]
        q = pose["orientation"]
        yaw = 2 * np.arctan2(q["z"], q["w"])
        rows, cols = cells.shape
        cc, rr = np.meshgrid(np.arange(cols + 1) * g["cell_size"]["x"],
                             np.arange(rows + 1) * g["cell_size"]["y"])  # fmt: skip
        east = pose["position"]["x"] + cc * np.cos(yaw) - rr * np.sin(yaw)
        north = pose["position"]["y"] + cc * np.sin(yaw) + rr * np.cos(yaw)
        ax.pcolormesh(east, north, cells, cmap=cmap, vmin=cfg["minValue"], vmax=cfg["maxValue"])
        ax.set_aspect(1)
        ax.set_title(f"3D (from above): {topic}", loc="left", fontsize=10)
    ax.set_facecolor("#2b2b2b")  # the 3D panel's dark background
    ax.tick_params(labelsize=7)

    ax = fig.add_subplot(grid[1, 1])
    ax.axvline((playhead - t0) / 1e9, color="#888888", lw=1, ls=":")
    for path in panels[PLOT_ID]["paths"]:
        topic, field = path["value"].rsplit(".", 1)
        series = everything.get(topic, [])
        ax.plot([(t - t0) / 1e9 for t, _ in series], [d[field] for _, d in series],
                label=path["label"], alpha=1.0 if path["enabled"] else 0.3)  # fmt: skip
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("s since the log's start", fontsize=8)
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title("Plot: covered_fraction", loc="left", fontsize=10)
    ax.tick_params(labelsize=7)

    ax = fig.add_subplot(grid[2, 1])
    ax.axis("off")
    lines = msgs.get(panels[LOG_ID].get("topicToRender", "/log"), [])[-9:]
    text = "\n".join(
        f"{datetime.fromtimestamp(t / 1e9, UTC):%H:%M:%S}  {LEVELS.get(d['level'], '?'):5} "
        f"{d['message'][:70]}"
        for t, d in lines
    )
    ax.text(0, 1, text, va="top", family="monospace", fontsize=7.5, transform=ax.transAxes)
    ax.set_title("Log: /log (last lines)", loc="left", fontsize=10)
    fig.tight_layout()
    fig.savefig(png, dpi=110)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: python docs/layout_preview.py LOG.mcap PNG")
    main(Path(sys.argv[1]), Path(sys.argv[2]))
