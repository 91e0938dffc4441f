"""Single-grid candidate decompositions and lane-end excursions on oblique sides."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from planner_geometry_strategies import simple_polygons, union_matches
from planner_helpers import rect
from shapely.geometry import LineString, Point, Polygon
from shapely.geometry.polygon import orient

from usv_planner.lanes import CORNERS, cell_route, route_from_lanes, sweep_lanes
from usv_planner.sweep import is_monotone
from usv_planner.sweep_cells import (
    MONOTONE_TOL,
    _candidate_angles,
    _rotate,
    best_single_angle,
    exposed_edges,
    forced_heights,
    forced_scan,
    grid_decompositions,
    grid_scan,
    survey_lines,
)

# a square with a square hole: lanes of one grid are split at the hole and nowhere else
REGION = Polygon(rect(0, 0, 60, 60), [rect(20, 20, 40, 40)[::-1]])


def _holed(poly: Polygon, scale: float) -> Polygon:
    """``poly`` with a small hole near its representative point (if one fits)."""
    c = poly.representative_point()
    hole = Point(c.x, c.y).buffer(scale, quad_segs=2)
    if not poly.buffer(-1e-3).contains(hole):
        return poly
    return orient(Polygon(poly.exterior.coords, [hole.exterior.coords[::-1]]), 1.0)


def _segments(poly: Polygon, angle: float, ys: np.ndarray) -> int:
    local = _rotate(poly, -angle)
    minx, _, maxx, _ = local.bounds
    count = 0
    for y in ys:
        cut = LineString([(minx - 1, y), (maxx + 1, y)]).intersection(local)
        count += sum(1 for g in getattr(cut, "geoms", [cut]) if g.length > 1e-9)
    return count


@settings(max_examples=25, deadline=None)
@given(simple_polygons(max_n=12), st.floats(0.6, 3.0), st.booleans())
def test_grid_scan_counts_the_segments_a_line_grid_cuts(poly, spacing, hole):
    if hole:
        poly = _holed(poly, 0.3 * math.sqrt(poly.area))
    scans = grid_scan(poly, spacing, phases=3)
    assert [s[0] for s in scans] == sorted(s[0] for s in scans)
    for count, angle, y0 in scans[:3]:
        _, ymin, _, ymax = _rotate(poly, -angle).bounds
        n = max(1, math.ceil((ymax - ymin) / spacing - 1e-9))
        ys = y0 + spacing * np.arange(n)
        # both outer lines within w/2 of the extremes: the width reaches them
        assert ys[0] - ymin <= 0.5 * spacing + 1e-9 and ymax - ys[-1] <= 0.5 * spacing + 1e-9
        assert count == _segments(poly, angle, ys)


@settings(max_examples=20, deadline=None)
@given(simple_polygons(max_n=12), st.floats(0.8, 3.0), st.booleans(), st.booleans())
def test_grid_candidates_tile_the_region_with_monotone_cells_on_one_grid(
    poly, spacing, hole, shore
):
    if hole:
        poly = _holed(poly, 0.3 * math.sqrt(poly.area))
    # ``shore``: land all round, so the exposed-band grids are built too
    exposed = poly.buffer(0.5 * spacing).difference(poly) if shore else None
    candidates = grid_decompositions(poly, spacing, exposed=exposed)
    assert len(candidates) >= 1 + bool(shore)
    for cells in candidates:
        assert union_matches([c.polygon for c in cells], poly, rtol=1e-6)
        angles = {round(c.sweep_angle, 12) for c in cells}
        grids = {c.lane_heights for c in cells}
        assert len(angles) == 1 and len(grids) == 1  # one sweep, one line grid
        for c in cells:
            assert not c.polygon.interiors
            assert is_monotone(c.polygon, c.sweep_angle, tol=MONOTONE_TOL)
            # every grid lane crosses its cell in one segment (raises otherwise)
            sweep_lanes(c.polygon, c.sweep_angle, spacing, None, c.lane_heights)


def test_square_hole_grid_splits_only_the_lanes_the_hole_interrupts():
    spacing = 4.0
    best = grid_decompositions(REGION, spacing)[0]
    lanes = [sweep_lanes(c.polygon, c.sweep_angle, spacing, None, c.lane_heights) for c in best]
    angle = best[0].sweep_angle
    # axis-parallel: 15 lines, the 5 through the hole in two pieces each
    assert min(abs(angle), abs(angle - math.pi / 2)) < 1e-9
    assert sum(len(x) for x in lanes) == 15 + 5
    assert union_matches([c.polygon for c in best], REGION)


def _slanted_cell() -> Polygon:
    # a parallelogram whose long sides run 6 degrees off the lanes (horizontal)
    dx = 40.0 * math.cos(math.radians(6.0))
    dy = 40.0 * math.sin(math.radians(6.0))
    return orient(Polygon([(0, 0), (dx, dy), (dx, dy + 12.0), (0, 12.0)]), 1.0)


def test_excursions_sweep_the_crescents_of_a_side_oblique_to_the_lanes():
    cell, spacing = _slanted_cell(), 3.0
    lanes = sweep_lanes(cell, 0.0, spacing)  # horizontal: 6 degrees off the long sides
    plain_swept = []
    for corner in CORNERS:
        plain = route_from_lanes(cell, 0.0, lanes, corner)
        route = route_from_lanes(cell, 0.0, lanes, corner, spacing)
        assert route.lane_count == plain.lane_count == len(lanes)
        assert cell.buffer(1e-6).covers(LineString(route.points))  # along the boundary only
        kinds = [k for k, _, _ in route.pieces]
        assert kinds.count("turn") == len(lanes) - 1
        before = LineString(plain.points).buffer(0.5 * spacing).intersection(cell).area
        after = LineString(route.points).buffer(0.5 * spacing).intersection(cell).area
        plain_swept.append(before / cell.area)
        assert after / cell.area > 0.999
    assert min(plain_swept) < 0.98  # without excursions a crescent stays unswept


def test_a_rectangle_needs_no_excursion():
    cell = orient(Polygon(rect(0, 0, 30, 10)), 1.0)
    for corner in CORNERS:
        route = cell_route(cell, 0.0, 2.0, corner)
        plain = route_from_lanes(cell, 0.0, sweep_lanes(cell, 0.0, 2.0), corner)
        np.testing.assert_allclose(route.points, plain.points)


@pytest.mark.parametrize("angle", [0.0, 0.4, 1.1, 2.0])
def test_excursions_keep_the_route_inside_a_non_convex_monotone_cell(angle):
    # a trapezoid with a notch on top: monotone for horizontal lanes only near angle 0
    cell = orient(Polygon([(0, 0), (30, 0), (24, 10), (16, 10), (15, 6), (14, 10), (6, 10)]), 1.0)
    try:
        lanes = sweep_lanes(cell, angle, 1.5)
    except ValueError:
        return  # not monotone at this angle: the planner splits such a cell first
    for corner in CORNERS:
        route = route_from_lanes(cell, angle, lanes, corner, 1.5)
        assert cell.buffer(1e-6).covers(LineString(route.points))
        assert shapely.get_num_coordinates(LineString(route.points)) >= 2 * len(lanes)


def test_forced_grid_runs_a_lane_beside_an_exposed_edge_parallel_to_the_lanes():
    # a 30 m x 10 m region with a net notch from the top (x 10..20 down to y = 6); the band
    # inside the notch must be swept from the region, so a lane runs just below y = 6
    region = orient(
        Polygon([(0, 0), (30, 0), (30, 10), (20, 10), (20, 6), (10, 6), (10, 10), (0, 10)]), 1.0
    )
    band = shapely.box(10, 6, 20, 10).difference(shapely.box(11, 7, 19, 10))
    spacing = 2.0
    heights = np.array(forced_heights(region, 0.0, spacing, band))
    assert np.any(np.abs(heights - 6.0) < 0.01) and np.all(np.abs(heights - 6.0) > 1e-4)
    assert np.all(np.diff(heights) > 0) and np.all(np.diff(heights) <= spacing + 1e-9)
    assert heights[0] - 0.0 <= 0.5 * spacing + 1e-9 and 10.0 - heights[-1] <= 0.5 * spacing + 1e-9
    edges = exposed_edges(region, spacing, band)
    assert edges and abs(math.sin(edges[0].direction)) < 1e-9
    assert edges[0].length == pytest.approx(10.0)
    # the scan counts the segments that grid cuts
    scan = dict((a, c) for c, a in forced_scan(region, spacing, band, edges))
    assert scan[0.0] == _segments(region, 0.0, heights)
    # nothing exposed: ceil(d / w) lines, the outer ones w/2 inside the extremes
    free = np.array(forced_heights(region, 0.0, spacing, None))
    np.testing.assert_allclose(free, [1, 3, 5, 7, 9])
    # the candidate built on that grid tiles the region with monotone cells and its lanes
    # sweep the notch band
    cands = grid_decompositions(region, spacing, exposed=band)
    forced = [c for c in cands if 6.0 - 2e-3 in [round(h, 9) for h in c[0].lane_heights]]
    assert forced
    for cells in forced:
        assert union_matches([c.polygon for c in cells], region)
        assert all(is_monotone(c.polygon, c.sweep_angle, tol=MONOTONE_TOL) for c in cells)
        lines = [
            LineString(
                route_from_lanes(
                    c.polygon,
                    c.sweep_angle,
                    sweep_lanes(c.polygon, c.sweep_angle, spacing, None, c.lane_heights),
                    0,
                    spacing,
                ).points
            )
            for c in cells
        ]
        swept = shapely.union_all([ln.buffer(0.5 * spacing) for ln in lines])
        strip = shapely.box(10, 6, 20, 7)
        assert swept.intersection(strip).area / strip.area > 0.99


@settings(max_examples=8, deadline=None)
@given(simple_polygons(max_n=10), st.floats(0.8, 3.0))
def test_best_single_angle_has_the_fewest_survey_segments(poly, spacing):
    def segments(angle: float) -> int:
        return sum(len(line) for line in survey_lines(poly, angle, spacing))

    best = segments(best_single_angle(poly, spacing))
    assert best == min(segments(float(a)) for a in _candidate_angles(poly))
