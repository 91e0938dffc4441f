"""IMU and RTK GPS models: conventions, noise statistics against their parameters, modes,
outages, lever arm."""

from __future__ import annotations

import math

import numpy as np
import pytest

from usv_common.frames import quaternion_to_rpy, quaternion_to_yaw
from usv_common.geodesy import LocalFrame
from usv_common.gnss import FixQuality, NavSatStatusCode
from usv_sim.dynamics import HullSimulator, HullState
from usv_sim.sensors import (
    COVARIANCE_TYPE_DIAGONAL_KNOWN,
    COVARIANCE_TYPE_UNKNOWN,
    GRAVITY,
    GpsConfig,
    GpsModel,
    ImuConfig,
    ImuModel,
)

FRAME = LocalFrame(37.459, 126.952)
AT_REST = HullState(4.0, -3.0, 0.8, 0.0, 0.0, 0.25, np.zeros(4))


def test_imu_noise_statistics_match_the_parameters():
    cfg = ImuConfig(
        gyro_noise_std=0.003, gyro_bias_std=0.002, gyro_bias_walk=0.0,
        accel_noise_std=0.04, accel_bias_std=0.03, accel_bias_walk=0.0,
        roll_pitch_noise_std=0.004, yaw_noise_std=0.012,
    )  # fmt: skip
    imu = ImuModel(cfg, seed=5)
    samples = [imu.measure(k * 0.01, AT_REST, (0.0, 0.0, 0.0)) for k in range(20000)]
    gyro = np.array([s.angular_velocity for s in samples])
    accel = np.array([s.linear_acceleration for s in samples])
    truth_gyro = np.array([0.0, 0.0, AT_REST.r]) + imu.gyro_bias
    truth_accel = np.array([0.0, 0.0, GRAVITY]) + imu.accel_bias
    np.testing.assert_allclose(gyro.std(axis=0), cfg.gyro_noise_std, rtol=0.03)
    np.testing.assert_allclose(accel.std(axis=0), cfg.accel_noise_std, rtol=0.03)
    np.testing.assert_allclose(gyro.mean(axis=0), truth_gyro, atol=4 * 0.003 / math.sqrt(20000))
    np.testing.assert_allclose(accel.mean(axis=0), truth_accel, atol=4 * 0.04 / math.sqrt(20000))
    assert np.all(np.abs(imu.gyro_bias) > 0.0)  # a bias was drawn
    yaw_err = [quaternion_to_yaw(*s.orientation) - AT_REST.yaw for s in samples]
    assert np.std(yaw_err) == pytest.approx(cfg.yaw_noise_std, rel=0.03)
    rolls = [quaternion_to_rpy(*s.orientation)[0] for s in samples]
    assert np.std(rolls) == pytest.approx(cfg.roll_pitch_noise_std, rel=0.05)
    s = samples[0]
    assert s.angular_velocity_covariance.reshape(3, 3)[2, 2] == pytest.approx(0.003**2 + 0.002**2)
    assert s.orientation_covariance.reshape(3, 3)[2, 2] == pytest.approx(0.012**2)
    assert s.linear_acceleration_covariance.reshape(3, 3)[0, 1] == 0.0


def test_an_oversampling_imu_outputs_the_means_of_its_internal_samples():
    """oversample n: every n-th internal sample completes an output; its gyro and accel are the
    means (white-noise std / sqrt(n), as the reported covariance says), attitude the newest."""
    cfg = ImuConfig(
        rate_hz=25.0, oversample=4, gyro_noise_std=0.004, gyro_bias_std=0.0, gyro_bias_walk=0.0,
        accel_noise_std=0.06, accel_bias_std=0.0, accel_bias_walk=0.0,
    )  # fmt: skip
    assert cfg.internal_rate_hz == 100.0
    averaged, single = ImuModel(cfg, seed=3), ImuModel(cfg, seed=3)
    outputs = []
    for k in range(1, 40001):
        out = averaged.sample(k * 0.01, AT_REST, (0.0, 0.0, 0.0))
        inner = single.measure(k * 0.01, AT_REST, (0.0, 0.0, 0.0))  # the same draws
        if k % 4:
            assert out is None
            continue
        assert out is not None and out.stamp == k * 0.01
        assert out.orientation == inner.orientation
        outputs.append(out)
    gyro = np.array([s.angular_velocity for s in outputs])
    accel = np.array([s.linear_acceleration for s in outputs])
    np.testing.assert_allclose(gyro.std(axis=0), 0.004 / 2, rtol=0.04)
    np.testing.assert_allclose(accel.std(axis=0), 0.06 / 2, rtol=0.04)
    assert gyro[:, 2].mean() == pytest.approx(AT_REST.r, abs=1e-4)
    assert outputs[0].angular_velocity_covariance[8] == pytest.approx(0.004**2 / 4)
    assert outputs[0].linear_acceleration_covariance[0] == pytest.approx(0.06**2 / 4)
    with pytest.raises(ValueError, match="oversample"):
        ImuConfig(oversample=0)
    with pytest.raises(ValueError, match="oversample"):
        ImuConfig(oversample=2.5)


def test_imu_bias_random_walk_grows_as_sqrt_time():
    cfg = ImuConfig(gyro_bias_std=0.0, gyro_bias_walk=0.01, gyro_noise_std=0.0)
    finals = []
    for seed in range(200):
        imu = ImuModel(cfg, seed=seed)
        for k in range(400):  # 4 s
            imu.measure(k * 0.01, AT_REST, (0.0, 0.0, 0.0))
        finals.append(imu.gyro_bias[2])
    assert np.std(finals) == pytest.approx(0.01 * math.sqrt(4.0), rel=0.15)


def test_imu_feels_the_hulls_acceleration_and_gravity():
    sim = HullSimulator()
    cfg = ImuConfig(
        gyro_noise_std=0.0, gyro_bias_std=0.0, gyro_bias_walk=0.0, accel_noise_std=0.0,
        accel_bias_std=0.0, accel_bias_walk=0.0, roll_pitch_noise_std=0.0, yaw_noise_std=0.0,
    )  # fmt: skip
    imu = ImuModel(cfg)
    prev = sim.state
    for _ in range(50):
        state = sim.step([8.0, 8.0, 8.0, 8.0])
    sample = imu.measure(sim.time, state, sim.body_acceleration())
    prev = state
    nxt = sim.step([8.0, 8.0, 8.0, 8.0])
    # Straight-line surge: a_x = du/dt; the finite difference over one step brackets it.
    assert sample.linear_acceleration[0] == pytest.approx((nxt.u - prev.u) / sim.dt, rel=0.02)
    assert sample.linear_acceleration[0] > 0.5
    assert sample.linear_acceleration[2] == GRAVITY
    assert quaternion_to_yaw(*sample.orientation) == pytest.approx(state.yaw, abs=1e-12)


def test_gps_fixed_noise_is_2_cm_with_honest_covariance():
    gps = GpsModel(GpsConfig(), FRAME, seed=1)
    samples = [gps.measure(k * 0.1, AT_REST) for k in range(5000)]
    assert {s.status for s in samples} == {NavSatStatusCode.GBAS_FIX}
    assert {s.quality for s in samples} == {FixQuality.RTK_FIXED}
    xy = _map_xy(samples)
    np.testing.assert_allclose(xy.std(axis=0), 0.02, rtol=0.05)
    np.testing.assert_allclose(xy.mean(axis=0), [AT_REST.x, AT_REST.y], atol=0.002)
    cov = samples[0].covariance.reshape(3, 3)
    assert cov[0, 0] == pytest.approx(0.02**2) and cov[1, 1] == pytest.approx(0.02**2)
    assert cov[2, 2] == pytest.approx(0.04**2)
    assert samples[0].covariance_type == COVARIANCE_TYPE_DIAGONAL_KNOWN
    alt = np.array([s.altitude for s in samples])
    assert alt.mean() == pytest.approx(0.3, abs=0.005) and alt.std() == pytest.approx(
        0.04, rel=0.05
    )


def test_gps_float_wanders_with_its_sigma_and_correlation_time():
    cfg = GpsConfig(mode="float", float_correlation_time=0.5)
    gps = GpsModel(cfg, FRAME, seed=2)
    samples = [gps.measure(k * 0.1, AT_REST) for k in range(10000)]
    assert {s.quality for s in samples} == {FixQuality.RTK_FLOAT}
    assert {s.status for s in samples} == {NavSatStatusCode.GBAS_FIX}  # told apart by covariance
    sigma = gps.sigmas(FixQuality.RTK_FLOAT)[0]
    assert sigma == pytest.approx(0.25)
    assert samples[0].covariance[0] == pytest.approx(sigma**2)
    ex = _map_xy(samples)[:, 0] - AT_REST.x
    assert ex.std() == pytest.approx(sigma, rel=0.08)
    lag1 = np.corrcoef(ex[:-1], ex[1:])[0, 1]
    assert lag1 == pytest.approx(math.exp(-0.1 / 0.5), abs=0.02)


def test_gps_outages_and_float_intervals_follow_the_schedule():
    cfg = GpsConfig(outages=[2.0, 3.0, 5.0, 5.5], float_intervals=[1.0, 4.0])
    gps = GpsModel(cfg, FRAME)
    by_time = {round(k * 0.1, 1): gps.measure(k * 0.1, AT_REST) for k in range(70)}
    for t, s in by_time.items():
        if 2.0 <= t < 3.0 or 5.0 <= t < 5.5:
            assert s.status == NavSatStatusCode.NO_FIX and not s.has_fix
            assert math.isnan(s.latitude) and math.isnan(s.longitude)
            assert s.covariance_type == COVARIANCE_TYPE_UNKNOWN
        elif 1.0 <= t < 4.0:
            assert s.quality == FixQuality.RTK_FLOAT and s.has_fix
        else:
            assert s.quality == FixQuality.RTK_FIXED and s.has_fix
    none = GpsModel(GpsConfig(mode="none"), FRAME).measure(0.0, AT_REST)
    assert none.status == NavSatStatusCode.NO_FIX


def test_gps_reports_the_antenna_through_the_lever_arm():
    cfg = GpsConfig(antenna_x=0.3, antenna_y=0.1)
    gps = GpsModel(cfg, FRAME)
    state = HullState(5.0, 5.0, math.pi / 2, 0.0, 0.0, 0.0, np.zeros(4))
    assert gps.antenna_position(state) == pytest.approx((4.9, 5.3))
    xy = _map_xy([gps.measure(k * 0.1, state) for k in range(400)])
    np.testing.assert_allclose(xy.mean(axis=0), [4.9, 5.3], atol=0.005)


def _map_xy(samples) -> np.ndarray:
    lat = np.array([s.latitude for s in samples])
    lon = np.array([s.longitude for s in samples])
    return np.column_stack(FRAME.to_map(lat, lon))


def test_sensor_configs_reject_bad_values():
    with pytest.raises(ValueError, match="pairs"):
        GpsConfig(outages=[1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="start < end"):
        GpsConfig(outages=[3.0, 2.0])
    with pytest.raises(ValueError, match="mode"):
        GpsConfig(mode="rtk")
    with pytest.raises(ValueError, match="gyro_noise_std"):
        ImuConfig(gyro_noise_std=-1.0)
    with pytest.raises(ValueError, match="rate_hz"):
        ImuConfig(rate_hz=0.0)
