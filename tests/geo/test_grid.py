"""The geo-referenced grid: round trip, rasterization, auto heading, sensor size."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from pyproj import Geod

from uavcover.geo import LocalFrame, auto_heading_deg, grid_over, rasterize, sensor_cells

GEOD = Geod(ellps="WGS84")


@pytest.mark.parametrize("lat0", [0.0, 47.37, -33.9, 65.0])
@pytest.mark.parametrize("heading", [0.0, 17.5, -40.0])
def test_cell_geo_round_trip_is_exact_to_a_millimetre_within_10_km(lat0, heading):
    frame = LocalFrame(lat0, 8.54)
    area = shapely.Point(0, 0).buffer(10_000)
    grid = grid_over(frame, area, 10.0, heading)
    rng = np.random.default_rng(1)
    cells = np.stack([rng.integers(0, grid.rows, 500), rng.integers(0, grid.cols, 500)], axis=1)
    centres = grid.cell_centre_local(cells)
    keep = np.hypot(centres[:, 0], centres[:, 1]) <= 10_000
    cells, centres = cells[keep], centres[keep]
    latlon = grid.cell_to_geo(cells)
    # back to cells exactly, and back to metres within a millimetre
    assert np.array_equal(grid.geo_to_cell(latlon[:, 0], latlon[:, 1]), cells)
    e, n = frame.to_local(latlon[:, 0], latlon[:, 1])
    assert np.max(np.hypot(e - centres[:, 0], n - centres[:, 1])) < 1e-3
    # and the local distance from the origin is the geodesic one
    _, _, dist = GEOD.inv(
        np.full(len(latlon), 8.54), np.full(len(latlon), lat0), latlon[:, 1], latlon[:, 0]
    )
    assert np.max(np.abs(dist - np.hypot(centres[:, 0], centres[:, 1]))) < 1e-3


def test_grid_axes_follow_the_heading():
    frame = LocalFrame(47.0, 8.0)
    area = shapely.box(-100, -100, 100, 100)
    g = grid_over(frame, area, 10.0, 30.0)
    c00 = g.cell_centre_local(np.array([0, 0]))
    down = g.cell_centre_local(np.array([1, 0])) - c00  # next row: against heading
    right = g.cell_centre_local(np.array([0, 1])) - c00
    th = math.radians(30.0)
    assert np.allclose(down, -10 * np.array([math.sin(th), math.cos(th)]))
    assert np.allclose(right, 10 * np.array([math.cos(th), -math.sin(th)]))


def test_rasterization_matches_the_polygon_area():
    frame = LocalFrame(47.0, 8.0)
    poly = shapely.Polygon([(0, 0), (900, 150), (1000, 800), (300, 1100), (-200, 500)])
    poly = poly.difference(shapely.Point(400, 500).buffer(120))  # a hole
    for heading in (0.0, 23.0, auto_heading_deg(poly)):
        g = grid_over(frame, poly, 5.0, heading)
        mask = rasterize(g, poly)
        assert abs(mask.sum() * 25.0 - poly.area) / poly.area < 0.01
        # every in-mask centre is inside, every out-of-mask centre outside
        cells = np.argwhere(np.ones(g.shape, bool))
        xy = g.cell_centre_local(cells)
        inside = shapely.contains_xy(poly, xy[:, 0], xy[:, 1]).reshape(g.shape)
        assert np.array_equal(inside, mask)


def test_auto_heading_aligns_a_rotated_rectangle_exactly():
    frame = LocalFrame(47.0, 8.0)
    rect = shapely.affinity.rotate(shapely.box(0, 0, 400, 200), 27.0, origin=(0, 0))
    h = auto_heading_deg(rect)
    g = grid_over(frame, rect, 20.0, h)
    assert sorted(g.shape) == [10, 20]
    assert rasterize(g, rect).sum() == 200


@pytest.mark.parametrize(
    ("cell", "alt", "hfov", "footprint", "k"),
    [
        (20, 60, 84, None, 5),  # 108 m
        (20, 60, 100, None, 7),  # 143 m
        (10, None, None, 30, 3),  # exactly 3 cells
        (10, None, None, 39.9, 3),
        (10, None, None, 40, 3),  # 4 cells -> largest odd is 3
        (10, None, None, 5, 1),  # smaller than a cell: at least 1
        (10, 40, 90, None, 7),  # 80 m -> 8 -> 7
    ],
)
def test_sensor_k_is_the_largest_odd_cell_count_that_fits(cell, alt, hfov, footprint, k):
    assert sensor_cells(cell, alt, hfov, footprint) == k
