"""Pixhawk NED/FRD -> ROS ENU/FLU: orientation, rates and specific force (REP-103, REP-145)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from usv_common.frames import quaternion_to_yaw
from usv_drivers.imu_convert import (
    GRAVITY,
    frd_to_flu,
    ned_frd_to_enu_flu,
    scaled_imu_to_si,
)


def ned_quaternion(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """MAVLink (w, x, y, z) of aerospace Z-Y-X Euler angles (NED/FRD), as PX4 reports them."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def rotate(q_xyzw: np.ndarray, v) -> np.ndarray:
    """Rotate vector v by the (x, y, z, w) quaternion."""
    x, y, z, w = q_xyzw
    u = np.array([x, y, z])
    v = np.asarray(v, dtype=float)
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


FORWARD, LEFT, UP = [1, 0, 0], [0, 1, 0], [0, 0, 1]


def test_pointing_north_is_enu_yaw_half_pi():
    q = ned_frd_to_enu_flu(*ned_quaternion(0, 0, 0))
    np.testing.assert_allclose(rotate(q, FORWARD), [0, 1, 0], atol=1e-12)  # bow to north
    np.testing.assert_allclose(rotate(q, LEFT), [-1, 0, 0], atol=1e-12)  # port to west
    assert quaternion_to_yaw(*q) == pytest.approx(math.pi / 2)


def test_pointing_east_is_enu_yaw_zero():
    q = ned_frd_to_enu_flu(*ned_quaternion(0, 0, math.pi / 2))
    np.testing.assert_allclose(rotate(q, FORWARD), [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(rotate(q, UP), [0, 0, 1], atol=1e-12)
    assert quaternion_to_yaw(*q) == pytest.approx(0.0, abs=1e-12)


def test_pointing_south_west():
    q = ned_frd_to_enu_flu(*ned_quaternion(0, 0, math.radians(225)))
    np.testing.assert_allclose(
        rotate(q, FORWARD), [-math.sqrt(0.5), -math.sqrt(0.5), 0], atol=1e-12
    )


def test_pitched_nose_up_points_forward_axis_up():
    pitch = math.radians(10)
    q = ned_frd_to_enu_flu(*ned_quaternion(0, pitch, 0))  # north, bow up 10 deg
    np.testing.assert_allclose(
        rotate(q, FORWARD), [0, math.cos(pitch), math.sin(pitch)], atol=1e-12
    )


def test_rolled_starboard_down_lifts_port():
    roll = math.radians(15)
    q = ned_frd_to_enu_flu(*ned_quaternion(roll, 0, 0))  # north, starboard side down
    np.testing.assert_allclose(rotate(q, LEFT), [-math.cos(roll), 0, math.sin(roll)], atol=1e-12)
    np.testing.assert_allclose(rotate(q, FORWARD), [0, 1, 0], atol=1e-12)


@given(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-math.pi, math.pi))
def test_orientation_is_the_same_physical_attitude(roll, pitch, yaw):
    q = ned_frd_to_enu_flu(*ned_quaternion(roll, pitch, yaw))
    assert np.linalg.norm(q) == pytest.approx(1.0) and q[3] >= 0.0
    # The bow's direction: NED (cos y cos p, sin y cos p, -sin p) -> ENU (N->y, E->x, D->-z).
    bow_ned = [math.cos(yaw) * math.cos(pitch), math.sin(yaw) * math.cos(pitch), -math.sin(pitch)]
    np.testing.assert_allclose(rotate(q, FORWARD), [bow_ned[1], bow_ned[0], -bow_ned[2]], atol=1e-9)
    assert quaternion_to_yaw(*q) == pytest.approx(
        math.remainder(math.pi / 2 - yaw, 2 * math.pi), abs=1e-9
    )


def test_level_at_rest_reads_plus_g_up():
    # PX4 reports specific force: level at rest, FRD z = -g.
    np.testing.assert_allclose(frd_to_flu([0.0, 0.0, -GRAVITY]), [0.0, 0.0, GRAVITY])


def test_rates_and_accelerations_flip_y_and_z():
    # Turning to starboard (clockwise from above) is +z in FRD, -z in FLU.
    np.testing.assert_allclose(frd_to_flu([0.1, 0.2, 0.3]), [0.1, -0.2, -0.3])
    # Accelerating to starboard: +y FRD = -y FLU (to the right of a forward-left frame).
    np.testing.assert_allclose(frd_to_flu([1.0, 1.0, 0.0]), [1.0, -1.0, 0.0])


def test_scaled_imu_units():
    acc, gyro = scaled_imu_to_si((0, 0, -1000), (100, 0, -50))
    np.testing.assert_allclose(acc, [0, 0, -GRAVITY])
    np.testing.assert_allclose(gyro, [0.1, 0.0, -0.05])


@pytest.mark.parametrize("q", [(0, 0, 0, 0), (math.nan, 0, 0, 1), (1, math.inf, 0, 0)])
def test_invalid_quaternions_are_rejected(q):
    with pytest.raises(ValueError):
        ned_frd_to_enu_flu(*q)


def test_non_finite_vectors_are_rejected():
    with pytest.raises(ValueError):
        frd_to_flu([0.0, math.nan, 0.0])
