"""Boustrophedon lanes of one cell: spacing <= w, alternating, inside the cell, full sweep."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Polygon
from shapely.geometry.polygon import orient

from usv_planner.lanes import CORNERS, cell_route, lane_count, sweep_lanes


def convex_cell(seed: int) -> Polygon:
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-20, 20, (12, 2))
    return orient(Polygon(pts).convex_hull, 1.0)


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    angle=st.floats(0, math.pi - 1e-6),
    spacing=st.floats(0.8, 5.0),
)
def test_lanes_are_spaced_at_most_w_and_the_route_sweeps_the_cell(seed, angle, spacing):
    cell = convex_cell(seed)
    lanes = sweep_lanes(cell, angle, spacing)
    ys = np.array([lane[0, 1] for lane in lanes])
    assert np.all(np.diff(ys) > 0)
    inner = ys[1:-1]
    if len(ys) > 2:
        assert np.all(np.diff(inner) <= spacing + 1e-6)
    for corner in CORNERS:
        route = cell_route(cell, angle, spacing, corner)
        assert route.lane_count == len(lanes)
        # every point of the route lies in the cell (turns follow its boundary)
        assert cell.buffer(1e-6).covers(LineString(route.points))
        kinds = [k for k, _, _ in route.pieces]
        assert kinds.count("lane") == len(lanes) and kinds.count("turn") == len(lanes) - 1
        # pieces cover the points end to end
        assert route.pieces[0][1] == 0 and route.pieces[-1][2] == len(route.points) - 1
        for (_, _, e), (_, s2, _) in zip(route.pieces[:-1], route.pieces[1:], strict=True):
            assert e == s2
    # Lane ends on edges oblique to the lanes get excursions along the boundary, so the
    # crescents between them are swept too (without: 0.970 for seed 10000, 4 m lanes at
    # 2.0 rad); the whole plans of every scenario are held to 0.99 in test_planner_api.
    for corner in CORNERS:
        swept = LineString(cell_route(cell, angle, spacing, corner).points).buffer(spacing / 2)
        assert swept.intersection(cell).area / cell.area > 0.99


def test_the_narrow_oblique_cell_hypothesis_found_is_swept():
    cell = convex_cell(10_000)
    for corner in CORNERS:
        swept = LineString(cell_route(cell, 2.0, 4.0, corner).points).buffer(2.0)
        assert swept.intersection(cell).area / cell.area > 0.99


def test_rectangle_lanes_alternate_and_exit_follows_the_lane_count():
    cell = orient(Polygon([(0, 0), (30, 0), (30, 10), (0, 10)]), 1.0)
    route = cell_route(cell, 0.0, 2.0, 0)
    assert route.lane_count == lane_count(10.0, 2.0) == 6
    lanes = [route.points[s : e + 1] for k, s, e in route.pieces if k == "lane"]
    # straight middle lanes run the full width, alternating direction
    dirs = [np.sign(lane[-1, 0] - lane[0, 0]) for lane in lanes]
    assert dirs == [1, -1, 1, -1, 1, -1]
    np.testing.assert_allclose(route.entry, [0, 1.0], atol=1e-6)  # cap cut at D/2 = 1 m
    np.testing.assert_allclose(route.exit, [0, 9.0], atol=1e-6)  # 6 lanes: back on the left
    assert route.lane_length == pytest.approx(4 * 30 + 2 * (30 + 2 * 1.0))
    # the reverse corner enters where corner 0 exits
    other = [cell_route(cell, 0.0, 2.0, c) for c in CORNERS]
    assert any(np.allclose(r.entry, route.exit) for r in other)
    assert all(r.length == pytest.approx(route.length) for r in other)


def test_a_step_of_a_merged_cell_gets_a_lane_beside_it():
    # L-shaped, monotone for horizontal lanes: the step at y = 5 from x = 10 to 30
    cell = orient(Polygon([(0, 0), (10, 0), (10, 5), (30, 5), (30, 12), (0, 12)]), 1.0)
    lanes = sweep_lanes(cell, 0.0, 4.0)
    ys = [lane[0, 1] for lane in lanes]
    assert any(abs(y - 5.0) < 0.01 for y in ys)
    route = cell_route(cell, 0.0, 4.0, 0)
    swept = LineString(route.points).buffer(2.0)
    assert swept.intersection(cell).area / cell.area > 0.999


def test_a_memo_shared_by_the_corners_leaves_every_route_as_it_was():
    """``route_from_lanes``' memo (one per cell, shared by its four corners) changes no route:
    a one-lane cell (its one lane is both extremes: caps below and above differ), an
    oblique cell of several lanes."""
    from shapely.geometry import Polygon as _Polygon

    from usv_planner.lanes import CORNERS, route_from_lanes, sweep_lanes

    cases = [
        (_Polygon([(0, 0), (30, 0), (24, 1.5), (6, 1.5)]), 0.0, 2.0),
        (_Polygon([(0, 0), (40, 0), (30, 12), (4, 9)]), 0.3, 2.0),
    ]
    for cell, angle, spacing in cases:
        lanes = sweep_lanes(cell, angle, spacing, exposed=_Polygon())
        memo: dict = {}
        for corner in CORNERS:
            plain = route_from_lanes(cell, angle, lanes, corner, spacing)
            shared = route_from_lanes(cell, angle, lanes, corner, spacing, memo)
            assert np.array_equal(plain.points, shared.points)
            assert plain.pieces == shared.pieces
    # the one-lane cell: one excursion to each bottom corner (the cap below), none above
    lanes = sweep_lanes(cases[0][0], 0.0, 2.0, exposed=_Polygon())
    for corner in CORNERS:
        pts = route_from_lanes(cases[0][0], 0.0, lanes, corner, 2.0).points
        for tip in ((0.0, 0.0), (30.0, 0.0)):
            assert int(np.sum(np.all(np.isclose(pts, tip), axis=1))) == 1, (corner, tip)
