"""Sweep geometry: altitude, Algorithm 1 (minimum altitude), monotonicity, turn counts."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from planner_geometry_strategies import lane_components, simple_polygons
from shapely import affinity
from shapely.geometry import Polygon

from usv_planner.sweep import (
    altitude,
    altitudes,
    best_monotone_direction,
    exterior_xy,
    is_monotone,
    min_altitude_direction,
    monotone_mask,
    turn_count,
)

RECT = Polygon([(0, 0), (10, 0), (10, 2), (0, 2)])
U_SHAPE = Polygon([(0, 0), (6, 0), (6, 5), (4, 5), (4, 2), (2, 2), (2, 5), (0, 5)])


def test_altitude_of_a_rectangle_is_its_extent_across_the_lanes():
    assert altitude(RECT, 0.0) == pytest.approx(2.0)
    assert altitude(RECT, math.pi / 2) == pytest.approx(10.0)
    assert altitude(RECT, math.pi / 4) == pytest.approx(12.0 / math.sqrt(2))


def test_min_altitude_of_a_rotated_rectangle_runs_the_lanes_along_its_long_side():
    rot = affinity.rotate(RECT, 30.0, origin=(0, 0))
    theta, d = min_altitude_direction(rot)
    assert d == pytest.approx(2.0)
    assert theta == pytest.approx(math.radians(30.0))


def test_min_altitude_angle_is_folded_into_zero_to_pi():
    rot = affinity.rotate(RECT, 170.0, origin=(0, 0))
    theta, d = min_altitude_direction(rot)
    assert 0.0 <= theta < math.pi
    assert theta == pytest.approx(math.radians(170.0))
    assert d == pytest.approx(2.0)


@settings(max_examples=60, deadline=None)
@given(simple_polygons(max_n=12))
def test_min_altitude_is_below_every_sampled_direction(poly):
    theta, d = min_altitude_direction(poly)
    assert 0.0 <= theta < math.pi
    assert d == pytest.approx(altitude(poly, theta))
    sampled = altitudes(exterior_xy(poly), np.linspace(0.0, math.pi, 360, endpoint=False))
    assert d <= sampled.min() + 1e-9


def test_min_altitude_rejects_a_polygon_without_area():
    with pytest.raises(ValueError):
        min_altitude_direction(Polygon([(0, 0), (1, 1), (2, 2)]))


def test_convex_polygon_is_monotone_in_every_direction_even_with_collinear_and_repeated_vertices():
    poly = Polygon([(0, 0), (5, 0), (10, 0), (10, 0), (10, 1e-13), (10, 2), (5, 2), (0, 2)])
    assert monotone_mask(exterior_xy(poly), np.linspace(0, math.pi, 90, endpoint=False)).all()


def test_u_shape_is_monotone_only_for_lanes_along_its_arms():
    assert not is_monotone(U_SHAPE, 0.0)
    assert is_monotone(U_SHAPE, math.pi / 2)
    theta, d = best_monotone_direction(exterior_xy(U_SHAPE))
    assert theta == pytest.approx(math.pi / 2)
    assert d == pytest.approx(6.0)


def test_a_polygon_with_a_hole_is_never_monotone():
    holed = Polygon(RECT.exterior.coords, [[(4, 0.5), (4, 1.5), (6, 1.5), (6, 0.5)]])
    assert not is_monotone(holed, 0.0)
    assert not is_monotone(holed, math.pi / 2)


def test_a_notch_shallower_than_the_tolerance_is_ignored_and_a_deeper_one_is_not():
    def notched(depth):
        return Polygon([(0, 0), (4, 0), (4, 2), (2.5, 2), (2, 2 - depth), (1.5, 2), (0, 2)])

    assert is_monotone(notched(1e-12), math.pi / 2)
    assert is_monotone(notched(1e-12), 0.0)
    assert not is_monotone(notched(0.5), 0.0)
    assert is_monotone(notched(0.5), math.pi / 2)
    assert not is_monotone(notched(0.5), 0.0, tol=0.4)
    assert is_monotone(notched(0.5), 0.0, tol=0.6)


@settings(max_examples=60, deadline=None)
@given(simple_polygons(max_n=12), st.floats(0.0, math.pi, exclude_max=True))
def test_monotone_agrees_with_an_exact_line_cutting_oracle(poly, theta):
    assert is_monotone(poly, theta) == (lane_components(poly, theta) <= 1)


@settings(max_examples=40, deadline=None)
@given(simple_polygons(max_n=12))
def test_best_monotone_direction_is_monotone_and_no_worse_than_sampled_monotone_ones(poly):
    xy = exterior_xy(poly)
    found = best_monotone_direction(xy)
    grid = np.linspace(0.0, math.pi, 180, endpoint=False)
    ok = monotone_mask(xy, grid)
    if found is None:
        assert not ok.any()
        return
    theta, d = found
    assert lane_components(poly, theta) <= 1
    if ok.any():
        assert d <= altitudes(xy, grid[ok]).min() + 1e-9


def test_turn_count_matches_the_lane_rule():
    assert turn_count(0.0, 2.0) == 0
    assert turn_count(2.0, 2.0) == 1
    assert turn_count(2.0 + 1e-12, 2.0) == 1
    assert turn_count(2.1, 2.0) == 2
    assert turn_count(10.0, 2.5) == 4
    with pytest.raises(ValueError):
        turn_count(1.0, 0.0)
