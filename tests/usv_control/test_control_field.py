"""Vector field eq. 3.1-3.6: weight limits, direction far and near, analytic rates."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from usv_control.path import ReferencePath
from usv_control.vector_field import hold_field, path_field, weights

K_F, ETA = 8.0, 0.5


def test_weights_limits_on_and_far_from_the_path():
    g, h = weights(0.0, K_F)
    assert g == 0.0 and h == 1.0
    g, h = weights(1e4, K_F)
    assert g > 0.9999 and h < 1e-2
    d = np.linspace(0, 50, 1000)
    g, h = weights(d, K_F)
    np.testing.assert_allclose(g**2 + h**2, 1.0, atol=1e-12)
    assert np.all(np.diff(g) > 0) and np.all(np.diff(h) < 0)
    # G = 2/pi atan(k_f |D|): half way (G = 0.5) at |D| = tan(pi/4)/k_f = 1/k_f.
    assert weights(1.0 / K_F, K_F)[0] == pytest.approx(0.5)


def line_path():
    return ReferencePath.from_waypoints([[0.0, 0.0], [100.0, 0.0]], 0.0)


def field_at(path, pos, vel=(0.0, 0.0), s_hint=None, eta_slope=0.0, eta_c=None):
    """The field with a traversal norm eta_t(s) = ETA + eta_slope (s - 5) and convergent eta_c."""
    pos = np.asarray(pos, dtype=float)
    proj = path.project(pos, pos[0] if s_hint is None else s_hint, back=50, ahead=50)
    eta_t = ETA + eta_slope * (proj.s - 5.0)
    return path_field(proj, pos, np.asarray(vel, dtype=float), eta_t, eta_slope, K_F, eta_c)


def test_field_points_at_the_path_far_away_and_along_it_on_it():
    path = line_path()
    far = field_at(path, [50.0, 300.0])
    assert far.velocity @ np.array([0, -1]) / ETA > 0.999
    far_below = field_at(path, [50.0, -300.0])
    assert far_below.velocity @ np.array([0, 1]) / ETA > 0.999
    on = field_at(path, [50.0, 0.0])
    np.testing.assert_allclose(on.velocity, [ETA, 0.0], atol=1e-12)
    assert on.yaw == pytest.approx(0.0) and on.convergence == 0.0
    # In between, it leans towards the path with speed eta.
    mid = field_at(path, [50.0, 0.2])
    assert mid.velocity[1] < 0 < mid.velocity[0]
    assert np.linalg.norm(mid.velocity) == pytest.approx(ETA)


def test_slow_traversal_keeps_the_cruise_pull_towards_the_path():
    path = line_path()
    proj = path.project(np.array([50.0, 5.0]), 50.0)
    slow = path_field(proj, np.array([50.0, 5.0]), np.zeros(2), 0.05, 0.0, K_F, 0.5)
    g, h = weights(5.0, K_F)
    np.testing.assert_allclose(slow.velocity, [0.05 * h, -0.5 * g])
    on = path.project(np.array([50.0, 0.0]), 50.0)
    np.testing.assert_allclose(
        path_field(on, np.array([50.0, 0.0]), np.zeros(2), 0.05, 0.0, K_F, 0.5).velocity,
        [0.05, 0.0],
    )


def test_field_beyond_the_end_points_back_at_the_end():
    path = line_path()
    s = field_at(path, [130.0, 0.0], s_hint=100.0)
    assert s.velocity[0] < 0  # pulled back towards (100, 0)


def numeric_rate(path, pos, vel, s_hint, h=1e-6, **kw):
    a = field_at(path, pos - 0.5 * h * vel, s_hint=s_hint, **kw)
    b = field_at(path, pos + 0.5 * h * vel, s_hint=s_hint, **kw)
    dyaw = math.remainder(b.yaw - a.yaw, 2 * math.pi)
    return (b.velocity - a.velocity) / h, dyaw / h


@settings(max_examples=80, deadline=None)
@given(
    st.floats(0.2, 0.9),  # position along the arc, fraction of its angle
    st.floats(-0.6, 0.6),  # offset from the path, m
    st.floats(-0.5, 0.5),
    st.floats(-0.5, 0.5),
    st.floats(-0.05, 0.05),  # slope of the scheduled speed, 1/s
    st.sampled_from([None, 0.8]),  # convergent norm: the thesis' single eta, or its own
)
def test_analytic_rate_matches_the_derivative_along_the_motion(
    frac, offset, vx, vy, eta_slope, eta_c
):
    path = ReferencePath.from_waypoints([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]], 2.0)
    k = int(np.flatnonzero(path.kind == 1)[0])
    s = path.s0[k] + frac * path.element_length[k]
    t = path.tangent_at(s)
    pos = path.point_at(s) + offset * np.array([-t[1], t[0]])
    vel = np.array([vx, vy])
    kw = {"eta_slope": eta_slope, "eta_c": eta_c}
    sample = field_at(path, pos, vel, s_hint=s, **kw)
    num, num_yaw = numeric_rate(path, pos, vel, s, **kw)
    np.testing.assert_allclose(sample.rate, num, atol=1e-5)
    assert sample.yaw_rate == pytest.approx(num_yaw, abs=1e-5)


@settings(max_examples=40, deadline=None)
@given(
    st.floats(0.3, 3.0), st.floats(-math.pi, math.pi), st.floats(-0.5, 0.5), st.floats(-0.5, 0.5)
)
def test_analytic_rate_at_a_fixed_nearest_point(dist, bearing, vx, vy):
    # Beyond the path's end the nearest point is the end point itself.
    path = line_path()
    bearing = max(-1.2, min(1.2, bearing))
    pos = np.array([100.0, 0.0]) + dist * np.array([math.cos(bearing), math.sin(bearing)])
    vel = np.array([vx, vy])
    sample = field_at(path, pos, vel, s_hint=100.0, eta_c=0.8)
    num, num_yaw = numeric_rate(path, pos, vel, 100.0, eta_c=0.8)
    np.testing.assert_allclose(sample.rate, num, atol=1e-5)
    assert sample.yaw_rate == pytest.approx(num_yaw, abs=1e-5)


def test_hold_field_converges_to_the_target_and_is_bounded():
    target = np.array([3.0, 4.0])
    for d in (0.0, 0.01, 0.3, 5.0, 500.0):
        pos = target + d * np.array([0.6, -0.8])
        s = hold_field(pos, target, np.zeros(2), ETA, K_F, 1.0)
        assert np.linalg.norm(s.velocity) <= ETA + 1e-12
        assert s.yaw == 1.0 and s.yaw_rate == 0.0
        if d > 0:
            cos = s.velocity @ (target - pos) / (np.linalg.norm(s.velocity) * d)
            assert cos == pytest.approx(1.0)
    np.testing.assert_array_equal(hold_field(target, target, np.zeros(2), ETA, K_F, 0).velocity, 0)
    # Analytic rate against a numeric one.
    pos, vel, h = target + np.array([0.2, 0.1]), np.array([0.3, -0.1]), 1e-6
    s = hold_field(pos, target, vel, ETA, K_F, 0.0)
    a = hold_field(pos - 0.5 * h * vel, target, vel, ETA, K_F, 0.0).velocity
    b = hold_field(pos + 0.5 * h * vel, target, vel, ETA, K_F, 0.0).velocity
    np.testing.assert_allclose(s.rate, (b - a) / h, atol=1e-6)
