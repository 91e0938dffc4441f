"""Reference path: validation, bounded corner rounding, tangents, progress-aware nearest point."""

from __future__ import annotations

import math

import numpy as np
import pytest
from control_plant import lawnmower
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point

from usv_control.path import (
    PathError,
    ReferencePath,
    clean_waypoints,
    leg_cross_track,
    polyline_cross_track,
)
from usv_control.profile import SpeedProfile


@pytest.mark.parametrize(
    "points,message",
    [
        ([], "empty"),
        (np.zeros((0, 2)), "empty"),
        ([[1.0, 2.0]], "1 point"),
        ([[1.0, 2.0], [1.0, 2.0], [1.0, 2.0]], "fewer than 2 distinct"),
        ([[0.0, 0.0], [math.nan, 1.0]], "point 1 is not finite"),
        ([[0.0, 0.0, 0.0]], "shape"),
        ("abc", "not numbers"),
    ],
)
def test_unusable_paths_are_rejected_with_a_clear_message(points, message):
    with pytest.raises(PathError, match=message):
        clean_waypoints(points)


def test_repeated_points_are_dropped():
    pts = clean_waypoints([[0, 0], [0, 0], [5, 0], [5, 0], [5, 0], [5, 2]])
    np.testing.assert_array_equal(pts, [[0, 0], [5, 0], [5, 2]])


def test_polyline_arc_length_and_points():
    path = ReferencePath.from_waypoints([[0, 0], [3, 0], [3, 4]], 0.0)
    assert path.length == pytest.approx(7.0)
    np.testing.assert_allclose(path.point_at(5.0), [3, 2])
    np.testing.assert_allclose(path.tangent_at(1.0), [1, 0])
    np.testing.assert_allclose(path.tangent_at(5.0), [0, 1])


@settings(max_examples=40, deadline=None)
@given(
    st.floats(0.1, 3.0),  # corner deflection, rad
    st.floats(0.05, 1.0),  # corner radius, m
    st.floats(0.5, 5.0),  # leg lengths, m
)
def test_rounding_is_bounded_by_the_documented_deviation(phi, radius, leg):
    pts = np.array([[0.0, 0.0], [leg, 0.0], [leg + leg * math.cos(phi), leg * math.sin(phi)]])
    path = ReferencePath.from_waypoints(pts, radius)
    t = min(radius * math.tan(0.5 * phi), radius, 0.5 * leg)  # documented tangent length
    assert path.corner_deviation == pytest.approx(t * math.tan(0.25 * phi))
    assert path.corner_deviation <= radius
    line, vertex = LineString(pts), Point(pts[1])
    samples = path.sample(0.02)
    # Within corner_deviation of the vertex (and so of the polyline) ...
    k = int(np.flatnonzero(path.kind == 1)[0])
    mid = path.point_at(path.s0[k] + 0.5 * path.element_length[k])
    assert vertex.distance(Point(mid)) == pytest.approx(path.corner_deviation, abs=1e-9)
    assert min(vertex.distance(Point(p)) for p in samples) >= path.corner_deviation - 1e-9
    assert max(line.distance(Point(p)) for p in samples) <= path.corner_deviation + 1e-9
    # ... and on the legs again t from the vertex.
    for p in samples:
        if vertex.distance(Point(p)) > t + 1e-6:
            assert line.distance(Point(p)) < 1e-9
    # The ends stay where they are.
    np.testing.assert_allclose(samples[0], pts[0], atol=1e-12)
    np.testing.assert_allclose(samples[-1], pts[-1], atol=1e-12)


def test_tangent_follows_the_path_through_lane_to_lane_turns():
    pts = lawnmower(3, 10.0, 2.0)
    path = ReferencePath.from_waypoints(pts, 0.25)
    s = np.linspace(0.0, path.length, 4000)
    pos = np.array([path.point_at(v) for v in s])
    tan = np.array([path.tangent_at(v) for v in s])
    np.testing.assert_allclose(np.hypot(tan[:, 0], tan[:, 1]), 1.0, atol=1e-12)
    # The tangent is the direction of travel (finite difference of the points) ...
    fd = np.diff(pos, axis=0)
    fd /= np.hypot(fd[:, 0], fd[:, 1])[:, None]
    mid = 0.5 * (tan[1:] + tan[:-1])
    mid /= np.hypot(mid[:, 0], mid[:, 1])[:, None]
    assert np.min(np.sum(fd * mid, axis=1)) > 0.999
    # ... it turns continuously (no jump larger than the arc's curvature allows) ...
    turn = np.arccos(np.clip(np.sum(tan[1:] * tan[:-1], axis=1), -1, 1))
    ds = s[1] - s[0]
    assert turn.max() <= ds / 0.25 + 1e-9
    # ... and it is +x on lane 1, +y on the turn, -x on lane 2.
    np.testing.assert_allclose(path.tangent_at(5.0), [1, 0], atol=1e-12)
    np.testing.assert_allclose(path.tangent_at(11.0 - 0.0), [0, 1], atol=1e-9)
    np.testing.assert_allclose(path.tangent_at(17.0), [-1, 0], atol=1e-12)
    # Curvature: +1/r on the left turns of a lawnmower that starts eastwards then north.
    assert path.curvature_at(10.0) == pytest.approx(1 / 0.25)


def test_fillets_never_overlap_on_short_turn_legs():
    pts = lawnmower(2, 10.0, 2.0)  # the 2 m turn leg holds two corners
    path = ReferencePath.from_waypoints(pts, 5.0)  # asks for far more than fits
    assert np.all(path.element_length > 0)
    assert np.all(np.diff(path.s0) > 0)
    # Tangent length at each corner capped at half the 2 m leg: radius 1 m for 90 deg.
    assert path.radius.max() == pytest.approx(1.0)


def test_reversal_stays_sharp():
    path = ReferencePath.from_waypoints([[0, 0], [5, 0], [2, 0]], 0.5)
    assert path.length == pytest.approx(8.0)
    assert not np.any(path.kind == 1)


def test_projection_gives_signed_offset_on_lines_and_arcs():
    path = ReferencePath.from_waypoints([[0, 0], [10, 0], [10, 10]], 1.0)
    p = path.project(np.array([4.0, 0.3]), 4.0)
    assert p.offset == pytest.approx(0.3) and p.s == pytest.approx(4.0) and p.interior
    p = path.project(np.array([4.0, -0.2]), 4.0)
    assert p.offset == pytest.approx(-0.2)
    # Arc of radius 1 centred at (9, 1): a point 0.2 inside it (left of a left turn).
    ang = -math.pi / 4
    q = np.array([9 + 0.8 * math.cos(ang), 1 + 0.8 * math.sin(ang)])
    p = path.project(q, 9.5)
    assert p.interior and p.offset == pytest.approx(0.2) and p.curvature == pytest.approx(1.0)
    assert p.s == pytest.approx(9.0 + math.pi / 4)


def test_progress_aware_search_never_jumps_to_the_adjacent_lane():
    pts = lawnmower(3, 20.0, 2.0)
    path = ReferencePath.from_waypoints(pts, 0.25)
    # A boat pushed 1.3 m off lane 1 towards lane 2 (closer to lane 2), drifting along.
    s = 0.0
    for x in np.linspace(0.5, 15.0, 300):
        p = path.project(np.array([x, 1.3]), s)
        s = p.s
        assert p.waypoint == 0, f"jumped to leg {p.waypoint} at x={x}"
        assert p.offset == pytest.approx(1.3)
    # A global search (window over the whole path) would have picked lane 2.
    g = path.project(np.array([10.0, 1.3]), 0.0, back=0.0, ahead=path.length)
    assert g.waypoint == 2


def test_progress_follows_a_boat_through_the_turns():
    pts = lawnmower(3, 20.0, 2.0)
    path = ReferencePath.from_waypoints(pts, 0.25)
    truth = np.linspace(0.0, path.length, 3000)
    s = 0.0
    for v in truth:
        q = path.point_at(v) + 0.05 * np.array([math.sin(v), math.cos(v)])
        s = path.project(q, s).s
        assert abs(s - v) < 0.2
    assert s == pytest.approx(path.length, abs=0.1)


def test_cross_track_of_a_track_against_the_polyline():
    pts = np.array([[0.0, 0.0], [10.0, 0.0]])
    x = np.linspace(0.0, 10.0, 200)  # densely sampled, as a driven track is
    track = np.column_stack([x, 0.2 * np.sin(x)])
    np.testing.assert_allclose(polyline_cross_track(pts, track), np.abs(track[:, 1]), atol=1e-12)


def test_speed_profile_respects_its_bounds():
    pts = lawnmower(3, 10.0, 2.0)
    path = ReferencePath.from_waypoints(pts, 0.25)
    prof = SpeedProfile(
        path, 0.5, lateral_accel=0.3, longitudinal_accel=0.3, end_speed=0.1, max_velocity_jump=0.05
    )
    v = prof.speed
    assert v.max() <= 0.5 + 1e-12
    assert prof(path.length)[0] == pytest.approx(0.1)
    assert prof(5.0)[0] == pytest.approx(0.5)
    arcs = np.flatnonzero(path.kind == 1)
    for k in arcs:
        for s in np.linspace(path.s0[k], path.s0[k] + path.element_length[k], 7):
            assert prof(s)[0] <= math.sqrt(0.3 * 0.25) + 1e-9
    dv2 = np.abs(np.diff(v**2)) / np.diff(prof.s)
    assert dv2.max() <= 2 * 0.3 + 1e-6


def test_speed_profile_slows_to_a_crawl_at_a_sharp_reversal():
    path = ReferencePath.from_waypoints([[0, 0], [5, 0], [2, 0]], 0.5)
    prof = SpeedProfile(path, 0.5, 0.3, 0.3, 0.1, 0.05)
    assert prof(5.0)[0] == pytest.approx(0.025)


def test_dead_end_spur_is_driven_to_its_tip_and_back():
    # A lane that doubles back on itself (the planner makes these for spurs): 0 -> 6 -> 2.
    path = ReferencePath.from_waypoints([[0.0, 0.0], [6.0, 0.0], [2.0, 0.0]], 0.25)
    assert len(path._gates) == 1  # the reversal stays sharp
    s = 4.0
    # Approaching the tip: the search must not jump onto the way back early.
    for x in np.linspace(4.0, 6.0 - 0.06, 50):
        s = path.project(np.array([x, 0.01]), s).s
        assert s == pytest.approx(x, abs=1e-9)
    # At the tip (within SHARP_CORNER_REACH) and back: progress moves onto the way back.
    for x in np.linspace(5.97, 3.0, 60):
        p = path.project(np.array([x, 0.01]), s)
        s = p.s
    assert s == pytest.approx(6.0 + 3.0, abs=1e-6)
    np.testing.assert_allclose(p.tangent, [-1.0, 0.0])


def test_leg_cross_track_measures_against_the_pass_being_driven():
    # Up a lane and back down one 1 mm beside it, then east: the way back is measured against
    # the return legs, not the outbound lane (which a window search could cling to).
    pts = np.array([[0.0, 0.0], [0.0, 10.0], [0.001, 10.0], [0.001, 5.0], [5.0, 5.0]])
    track = np.array([[0.05, 2.0], [0.03, 9.0], [0.2, 6.0], [3.0, 5.1]])
    legs = np.array([0, 0, 2, 3])
    np.testing.assert_allclose(leg_cross_track(pts, track, legs), [0.05, 0.03, 0.199, 0.1])
