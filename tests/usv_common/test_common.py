"""usv_common: geodesy, frames, GNSS fix semantics and the vehicle's thruster matrix."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from usv_common import frames, gnss
from usv_common.geodesy import LocalFrame
from usv_common.vehicle import DEFAULT_VEHICLE, VehicleModel


@given(st.floats(-1500, 1500), st.floats(-1500, 1500))
def test_map_geodetic_round_trip_is_millimetre_exact(x, y):
    frame = LocalFrame(37.459, 126.952)
    lat, lon = frame.to_geodetic(x, y)
    x2, y2 = frame.to_map(lat, lon)
    assert abs(float(x2) - x) < 1e-4 and abs(float(y2) - y) < 1e-4


@given(st.floats(-89.9, 89.9), st.floats(-180, 180), st.floats(-5000, 5000), st.floats(-5000, 5000))
def test_one_point_to_geodetic_equals_pymap3d(lat0, lon0, x, y):
    """The scalar path (plain floats) gives pymap3d's answer for the array path."""
    frame = LocalFrame(lat0, lon0)
    lat, lon = frame.to_geodetic(x, y)
    lats, lons = frame.to_geodetic(np.array([x]), np.array([y]))  # pymap3d
    assert isinstance(lat, float) and isinstance(lon, float)
    assert abs(lat - lats[0]) < 1e-10
    assert abs((lon - lons[0] + 180.0) % 360.0 - 180.0) < 1e-10


@given(st.floats(-89.9, 89.9), st.floats(-180, 180), st.floats(-0.05, 0.05), st.floats(-0.05, 0.05))
def test_one_point_to_map_equals_pymap3d(lat0, lon0, dlat, dlon):
    """The scalar path (plain floats) gives pymap3d's answer for the array path (~5 km)."""
    frame = LocalFrame(lat0, lon0)
    lat, lon = lat0 + dlat, (lon0 + dlon + 180.0) % 360.0 - 180.0
    x, y = frame.to_map(lat, lon)
    xs, ys = frame.to_map(np.array([lat]), np.array([lon]))  # pymap3d
    assert isinstance(x, float) and isinstance(y, float)
    assert abs(x - xs[0]) < 1e-6 and abs(y - ys[0]) < 1e-6


def test_map_axes_are_east_and_north():
    frame = LocalFrame(37.459, 126.952)
    x, y = frame.to_map(37.459 + 1e-4, 126.952)  # north of the datum
    assert abs(float(x)) < 1e-6 and 11.0 < float(y) < 11.2
    x, y = frame.to_map(37.459, 126.952 + 1e-4)  # east of the datum
    assert 8.7 < float(x) < 8.9 and abs(float(y)) < 1e-3


def test_bad_datum_is_rejected():
    with pytest.raises(ValueError, match="datum"):
        LocalFrame(float("nan"), 0.0)
    with pytest.raises(ValueError, match="range"):
        LocalFrame(91.0, 0.0)


@given(st.floats(-20, 20))
def test_yaw_quaternion_round_trip_and_wrap(yaw):
    assert -math.pi <= frames.wrap_angle(yaw) < math.pi
    back = frames.quaternion_to_yaw(*frames.yaw_to_quaternion(yaw))
    assert abs(frames.wrap_angle(back - yaw)) < 1e-9


@given(st.floats(-10.0, 10.0), st.floats(-5.0, 5.0), st.floats(-5.0, 5.0))
def test_rotation_takes_body_forward_to_heading_and_back(yaw, forward, left):
    east, north = frames.body_to_map(yaw, forward, left)
    assert math.hypot(east, north) == pytest.approx(math.hypot(forward, left), abs=1e-9)
    # the forward component lies along the heading, the left one 90 deg counter-clockwise of it
    along = math.cos(yaw) * east + math.sin(yaw) * north
    assert along == pytest.approx(forward, abs=1e-9)
    assert frames.body_to_map(yaw, 0.0, 1.0) == pytest.approx(
        (math.cos(yaw + math.pi / 2), math.sin(yaw + math.pi / 2)), abs=1e-12
    )
    assert np.allclose(frames.map_to_body(yaw, east, north), [forward, left], atol=1e-9)


def test_thruster_matrix_from_geometry_has_the_thesis_form():
    v = DEFAULT_VEHICLE
    a, tz = v.thruster_tilt, v.yaw_lever
    expected = np.array(
        [
            [math.cos(a)] * 4,
            [math.sin(a), -math.sin(a), math.sin(a), -math.sin(a)],
            [-tz, -tz, tz, tz],
        ]
    )
    assert np.allclose(v.thruster_matrix, expected, atol=1e-12)
    assert np.linalg.matrix_rank(v.thruster_matrix) == 3  # fully actuated in surge, sway, yaw


def test_vehicle_rejects_nonpositive_mass():
    with pytest.raises(ValueError, match="mass"):
        VehicleModel(mass=0.0)


def test_rtk_fixed_and_float_share_status_but_not_sigma():
    fixed = gnss.FIX_MODELS[gnss.FixQuality.RTK_FIXED]
    float_ = gnss.FIX_MODELS[gnss.FixQuality.RTK_FLOAT]
    assert fixed.status == float_.status == gnss.NavSatStatusCode.GBAS_FIX
    assert gnss.horizontal_sigma(gnss.FixQuality.RTK_FIXED, 1.0) <= gnss.RTK_FIXED_MAX_SIGMA
    assert gnss.horizontal_sigma(gnss.FixQuality.RTK_FLOAT, 1.0) > gnss.RTK_FIXED_MAX_SIGMA
    assert gnss.horizontal_sigma(gnss.FixQuality.SINGLE, 2.0) == pytest.approx(5.0)
    assert gnss.horizontal_sigma(gnss.FixQuality.INVALID, 1.0) is None
