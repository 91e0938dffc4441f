"""Sample checks of the EKF, and a long random stream of bad and good samples into the core."""

from __future__ import annotations

import dataclasses
import math

import ekf_synthetic as syn
import numpy as np
import pytest

from usv_estimation.ekf_core import EkfConfig
from usv_estimation.estimator import Estimator
from usv_estimation.validation import (
    COVARIANCE_TYPE_DIAGONAL_KNOWN,
    COVARIANCE_TYPE_UNKNOWN,
    StampGuard,
    check_gps,
    check_imu,
    covariance_fault,
    horizontal_covariance,
    stream_covariance_fault,
)

NAN, INF = math.nan, math.inf


@pytest.fixture(scope="module")
def good():
    sc = syn.Scenario(duration=0.2)
    rng = np.random.default_rng(0)
    return syn.imu_samples(sc, rng)[0], syn.gps_samples(sc, rng)[0]


def test_good_samples_pass(good):
    imu, gps = good
    assert check_imu(imu) is None
    assert check_gps(gps) is None
    assert check_imu(dataclasses.replace(imu, orientation=None)) is None


IMU_FAULTS = {
    "nan rate": ("angular_velocity", [0.0, NAN, 0.0], "angular_velocity"),
    "inf force": ("linear_acceleration", [0.0, 0.0, INF], "linear_acceleration"),
    "short vector": ("angular_velocity", [0.0, 0.0], "angular_velocity"),
    "absurd rate": ("angular_velocity", [0.0, 0.0, 100.0], "beyond"),
    "absurd force": ("linear_acceleration", [500.0, 0.0, 9.8], "beyond"),
    "nan quaternion": ("orientation", [NAN, 0.0, 0.0, 1.0], "orientation"),
    "zero quaternion": ("orientation", [0.0, 0.0, 0.0, 0.0], "norm"),
    "zero gyro covariance": ("angular_velocity_covariance", [0.0] * 9, "positive definite"),
    "gyro not provided": (
        "angular_velocity_covariance", [-1.0] + [0.0] * 8, "positive definite",
    ),
    "negative accel covariance": (
        "linear_acceleration_covariance", list(np.diag([-1.0, -1.0, -1.0]).ravel()),
        "positive definite",
    ),
    "indefinite orientation covariance": (
        "orientation_covariance", [1.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        "positive definite",
    ),
    "asymmetric covariance": (
        "linear_acceleration_covariance", [1.0, 0.5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        "symmetric",
    ),
    "nan covariance": ("orientation_covariance", [NAN] * 9, "not finite"),
    "unset stamp": ("stamp", 0.0, "unset"),
    "nan stamp": ("stamp", NAN, "not finite"),
}  # fmt: skip


@pytest.mark.parametrize("name", sorted(IMU_FAULTS))
def test_imu_faults_are_named(good, name):
    field, value, words = IMU_FAULTS[name]
    value = value if field == "stamp" else np.asarray(value, dtype=float)
    reason = check_imu(dataclasses.replace(good[0], **{field: value}))
    assert reason is not None and words in reason


GPS_FAULTS = {
    "unknown status": ("status", 5, "unknown NavSatStatus"),
    "negative unknown status": ("status", -2, "unknown NavSatStatus"),
    "nan latitude": ("latitude", NAN, "not finite"),
    "inf longitude": ("longitude", INF, "not finite"),
    "latitude out of range": ("latitude", 91.0, "out of range"),
    "inf altitude": ("altitude", INF, "altitude"),
    "covariance unknown": ("covariance_type", COVARIANCE_TYPE_UNKNOWN, "UNKNOWN"),
    "covariance type invalid": ("covariance_type", 7, "position_covariance_type"),
    "zero covariance": ("position_covariance", [0.0] * 9, "positive definite"),
    "negative covariance": (
        "position_covariance", [-1.0, 0, 0, 0, -1.0, 0, 0, 0, 1.0], "positive definite",
    ),
    "nan covariance": ("position_covariance", [NAN] * 9, "not finite"),
    "unset stamp": ("stamp", 0.0, "unset"),
}  # fmt: skip


@pytest.mark.parametrize("name", sorted(GPS_FAULTS))
def test_gps_faults_are_named(good, name):
    field, value, words = GPS_FAULTS[name]
    if field == "position_covariance":
        value = np.asarray(value, dtype=float)
    reason = check_gps(dataclasses.replace(good[1], **{field: value}))
    assert reason is not None and words in reason


def test_no_fix_and_nan_altitude_are_well_formed(good):
    gps = good[1]
    # The simulator's and nmea drivers' no-fix message: NaN position, covariance unknown.
    no_fix = dataclasses.replace(
        gps, status=-1, latitude=NAN, longitude=NAN, altitude=NAN,
        position_covariance=np.zeros(9), covariance_type=COVARIANCE_TYPE_UNKNOWN,
    )  # fmt: skip
    assert check_gps(no_fix) is None
    assert check_gps(dataclasses.replace(gps, altitude=NAN)) is None  # "no altitude" is allowed


def test_diagonal_covariance_drops_off_diagonals(good):
    cov = np.array([4e-4, 9.0, 0.0, 9.0, 4e-4, 0.0, 0.0, 0.0, 1e-3])  # off-diagonals are noise
    gps = dataclasses.replace(
        good[1], position_covariance=cov, covariance_type=COVARIANCE_TYPE_DIAGONAL_KNOWN
    )
    assert check_gps(gps) is None
    assert np.array_equal(horizontal_covariance(gps), np.diag([4e-4, 4e-4]))


def test_covariance_fault_accepts_positive_definite_only():
    assert covariance_fault(np.eye(3).ravel(), "c") is None
    a = np.array([[2.0, 0.5, 0.1], [0.5, 1.0, 0.2], [0.1, 0.2, 0.5]])
    assert covariance_fault(a.ravel(), "c") is None
    singular = np.ones((3, 3))
    assert "positive definite" in covariance_fault(singular.ravel(), "c")


def test_a_stream_check_judges_each_changed_covariance_anew(good):
    imu = good[0]
    assert check_imu(imu) is None and check_imu(imu) is None  # the same covariances, remembered
    broken = np.array(imu.linear_acceleration_covariance, dtype=float)
    broken[4] = -1.0  # the same stream, one covariance changed: checked again, rejected
    bad = dataclasses.replace(imu, linear_acceleration_covariance=broken)
    assert "positive definite" in check_imu(bad)
    assert check_imu(imu) is None
    for cov in (np.eye(3).ravel(), np.ones(9), [1.0, 0, 0, 0, 1.0, 0, 0, 0, NAN], np.eye(3)):
        assert stream_covariance_fault(cov, "c") == covariance_fault(cov, "c")


def test_stamp_guard():
    g = StampGuard("imu", max_future_s=0.5, max_age_s=2.0)
    assert g.check(10.0, now=10.0) is None
    assert "repeated" in g.check(10.0, now=10.0)
    assert "out of order" in g.check(9.99, now=10.0)
    assert "future" in g.check(11.0, now=10.0)
    assert "too old" in g.check(10.5, now=13.0)
    # Stale and behind the last stamp: the age is what is wrong (a lagging source), say so.
    late = g.check(5.0, now=13.0)
    assert "too old" in late and "out of order" not in late
    assert g.check(10.5, now=None) is None  # no clock yet (sim time 0): order only
    assert g.last_stamp == 10.5
    assert "use_sim_time" in g.check(11.0, now=1.8e9)  # sim-stamped data, wall-clock node


def _corrupt_imu(s, kind: str, rng):
    if kind == "nan":
        field = rng.choice(["angular_velocity", "linear_acceleration", "orientation"])
        v = np.array(getattr(s, field), dtype=float)
        v[rng.integers(len(v))] = rng.choice([NAN, INF, -INF])
        return dataclasses.replace(s, **{field: v})
    if kind == "cov":
        field = rng.choice(
            ["angular_velocity_covariance", "linear_acceleration_covariance",
             "orientation_covariance"]
        )  # fmt: skip
        bad = rng.choice(["zero", "negative", "nan"])
        v = {"zero": np.zeros(9), "negative": -np.eye(3).ravel(), "nan": np.full(9, NAN)}[bad]
        return dataclasses.replace(s, **{field: v})
    if kind == "absurd":
        return dataclasses.replace(s, linear_acceleration=np.array([1e6, -1e6, 9.8]))
    raise AssertionError(kind)


def _corrupt_gps(s, kind: str, rng):
    if kind == "nan":
        field = rng.choice(["latitude", "longitude"])
        return dataclasses.replace(s, **{field: float(rng.choice([NAN, INF]))})
    if kind == "cov":
        v = rng.choice([np.zeros(9), -np.eye(3).ravel(), np.full(9, NAN)])
        return dataclasses.replace(s, position_covariance=v)
    if kind == "absurd":
        return dataclasses.replace(s, status=int(rng.choice([3, -2, 42])))
    raise AssertionError(kind)


def test_long_random_stream_of_bad_and_good_samples():
    """A third of the samples come with a faulty twin (bad values or bad stamps): every twin is
    dropped, the state never goes non-finite, and the estimate still tracks the truth."""
    sc = syn.Scenario(duration=40.0, seed=3)
    est = Estimator(EkfConfig(gps_lever_arm=list(sc.lever)), syn.DATUM)
    rng = np.random.default_rng(42)
    kinds = ["nan", "cov", "absurd", "past", "repeat", "future", "stale"]
    n_bad = 0
    for kind, s in syn.stream(sc):
        add = est.add_imu if kind == "imu" else est.add_gps
        now = s.stamp
        fault = rng.choice(kinds) if rng.random() < 0.33 else None
        twin_after = False
        if fault in ("nan", "cov", "absurd"):
            twin = (_corrupt_imu if kind == "imu" else _corrupt_gps)(s, fault, rng)
        elif fault == "past":
            twin = dataclasses.replace(s, stamp=s.stamp - float(rng.uniform(0.02, 1.0)))
            twin_after = True
        elif fault == "repeat":
            twin, twin_after = s, True
        elif fault == "future":
            twin = dataclasses.replace(s, stamp=s.stamp + float(rng.uniform(1.0, 1e6)))
        elif fault == "stale":
            twin = dataclasses.replace(s, stamp=s.stamp - float(rng.uniform(3.0, 1e6)))
        if fault is not None and not twin_after:
            out = add(twin, now)
            assert out.dropped, (fault, kind, out)
            n_bad += 1
        add(s, now)
        if fault is not None and twin_after:
            assert add(twin, now).dropped, (fault, kind)
            n_bad += 1
        x, P = est.ekf.x, est.ekf.P
        assert np.all(np.isfinite(x)) and np.all(np.isfinite(P))
    assert n_bad > 1000
    assert est.counts["invalid"] == n_bad
    od = est.odometry()
    p, yaw, _v = syn.truth_at(sc, od.stamp)
    assert math.hypot(od.x - p[0], od.y - p[1]) < 0.05
    assert abs(math.remainder(od.yaw - yaw, 2 * math.pi)) < math.radians(1.0)


def test_filter_survives_arbitrary_well_formed_extremes():
    """Wild but well-formed samples (huge covariances, tiny covariances, jumps, spins) keep the
    state finite: the filter undoes any step that would not be."""
    sc = syn.Scenario(duration=10.0, seed=5)
    est = Estimator(EkfConfig(), syn.DATUM)
    rng = np.random.default_rng(7)
    for kind, s in syn.stream(sc):
        if kind == "imu" and rng.random() < 0.2:
            s = dataclasses.replace(
                s,
                angular_velocity=rng.uniform(-39.0, 39.0, 3),
                linear_acceleration=rng.uniform(-199.0, 199.0, 3),
                orientation_covariance=np.eye(3).ravel() * 10.0 ** rng.uniform(-30, 30),
            )
        elif kind == "gps" and rng.random() < 0.3:
            s = dataclasses.replace(
                s,
                latitude=float(rng.uniform(-89.0, 89.0)),
                position_covariance=np.eye(3).ravel() * 10.0 ** rng.uniform(-30, 30),
            )
        (est.add_imu if kind == "imu" else est.add_gps)(s, s.stamp)
        assert np.all(np.isfinite(est.ekf.x)) and np.all(np.isfinite(est.ekf.P))
    assert est.odometry() is not None
