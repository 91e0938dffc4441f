"""Thrust allocation: B from geometry, exact feasible wrenches, limits, direction kept."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from usv_common.vehicle import DEFAULT_VEHICLE, VehicleModel
from usv_control.allocation import ThrustAllocator

VEH = DEFAULT_VEHICLE
ALLOC = ThrustAllocator(VEH)


def thesis_matrix(x_t: float, y_t: float, alpha: float) -> np.ndarray:
    """Thesis eq. 4.2-4.3, written out."""
    c, s = math.cos(alpha), math.sin(alpha)
    tz = x_t * s + y_t * c
    return np.array([[c, c, c, c], [s, -s, s, -s], [-tz, -tz, tz, tz]])


@pytest.mark.parametrize(
    "x_t,y_t,alpha",
    [(0.30, 0.25, math.radians(30)), (0.35, 0.2, math.radians(45)), (0.2, 0.3, 0.1)],
)
def test_matrix_from_geometry_has_the_thesis_form(x_t, y_t, alpha):
    veh = VehicleModel(thruster_x=x_t, thruster_y=y_t, thruster_tilt=alpha)
    alloc = ThrustAllocator(veh)
    np.testing.assert_allclose(alloc.matrix, thesis_matrix(x_t, y_t, alpha), atol=1e-12)
    assert veh.yaw_lever == pytest.approx(x_t * math.sin(alpha) + y_t * math.cos(alpha))
    # The null space of that form is (1, -1, -1, 1): opposing diagonal pairs cancel.
    n = alloc.null / np.abs(alloc.null).max()
    np.testing.assert_allclose(np.abs(n), 1.0, atol=1e-12)
    np.testing.assert_allclose(alloc.matrix @ alloc.null, 0.0, atol=1e-12)
    assert n[0] * n[1] < 0 and n[0] * n[2] < 0 and n[0] * n[3] > 0


forces_in_box = st.lists(
    st.floats(-VEH.max_reverse_thrust, VEH.max_forward_thrust, allow_nan=False),
    min_size=4,
    max_size=4,
)


@settings(max_examples=200, deadline=None)
@given(forces_in_box)
def test_any_feasible_wrench_is_reproduced_exactly(f):
    wrench = VEH.thruster_matrix @ np.array(f)
    res = ALLOC.allocate(wrench)
    np.testing.assert_allclose(res.delivered, wrench, atol=1e-9, rtol=0)
    assert not res.saturated and res.scale == 1.0 and res.valid
    assert np.all(res.forces >= VEH.thrust_lower) and np.all(res.forces <= VEH.thrust_upper)


def test_corner_of_the_feasible_set_is_reproduced():
    for f in ([10, -7.5, -7.5, 10], [10, 10, 10, 10], [-7.5] * 4, [10, -7.5, 10, -7.5]):
        wrench = VEH.thruster_matrix @ np.array(f, dtype=float)
        res = ALLOC.allocate(wrench)
        np.testing.assert_allclose(res.delivered, wrench, atol=1e-9, rtol=0)
        assert not res.saturated


wrenches = st.tuples(
    st.floats(-200, 200, allow_nan=False),
    st.floats(-200, 200, allow_nan=False),
    st.floats(-60, 60, allow_nan=False),
)


@settings(max_examples=200, deadline=None)
@given(wrenches)
def test_forces_never_exceed_a_limit_and_direction_is_kept(w):
    wrench = np.array(w)
    res = ALLOC.allocate(wrench)
    assert np.all(res.forces >= VEH.thrust_lower - 1e-12)
    assert np.all(res.forces <= VEH.thrust_upper + 1e-12)
    np.testing.assert_allclose(res.delivered, res.scale * wrench, atol=1e-9)
    assert 0.0 <= res.scale <= 1.0
    if np.linalg.norm(wrench) > 1e-6 and res.scale > 0:
        cos = res.delivered @ wrench / (np.linalg.norm(res.delivered) * np.linalg.norm(wrench))
        assert cos == pytest.approx(1.0, abs=1e-9)


def max_scale_lp(wrench: np.ndarray) -> float:
    """Independent oracle: max sigma s.t. B f = sigma tau, lower <= f <= upper (scipy LP)."""
    b = VEH.thruster_matrix
    c = np.zeros(5)
    c[4] = -1.0
    a_eq = np.hstack([b, -wrench[:, None]])
    bounds = [(lo, hi) for lo, hi in zip(VEH.thrust_lower, VEH.thrust_upper, strict=True)]
    res = linprog(c, A_eq=a_eq, b_eq=np.zeros(3), bounds=bounds + [(0.0, 1.0)], method="highs")
    assert res.success
    return float(res.x[4])


@settings(max_examples=100, deadline=None)
@given(wrenches)
def test_saturated_scale_is_the_largest_feasible(w):
    wrench = np.array(w)
    res = ALLOC.allocate(wrench)
    assert res.scale == pytest.approx(max_scale_lp(wrench), abs=1e-7)
    assert res.saturated == (res.scale < 1.0 - 1e-9) or res.scale == pytest.approx(1.0)


def test_null_space_rescues_a_wrench_the_pseudo_inverse_would_clip():
    # Made from forces inside the box, but B^+'s minimum-norm answer puts one thruster above
    # its forward limit; only moving along the null space delivers it in full.
    wrench = VEH.thruster_matrix @ np.array([1.45687843, 9.13311469, -4.97720678, 9.10136532])
    f0 = ALLOC.pinv @ wrench
    assert f0.max() > VEH.max_forward_thrust or f0.min() < -VEH.max_reverse_thrust
    res = ALLOC.allocate(wrench)
    assert not res.saturated
    np.testing.assert_allclose(res.delivered, wrench, atol=1e-9)


def test_non_finite_or_malformed_wrench_gives_zero_thrust():
    for bad in ([math.nan, 0, 0], [0, math.inf, 0], [1.0, 2.0], "xyz"):
        try:
            res = ALLOC.allocate(bad)
        except ValueError:
            pytest.fail("allocate must not raise on bad input")
        assert not res.valid
        np.testing.assert_array_equal(res.forces, 0.0)


def test_zero_wrench_gives_zero_forces():
    res = ALLOC.allocate(np.zeros(3))
    np.testing.assert_array_equal(res.forces, 0.0)
    assert not res.saturated
