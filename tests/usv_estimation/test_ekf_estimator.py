"""The EKF core against analytic trajectories: accuracy, outages, outliers, faults, robustness."""

from __future__ import annotations

import dataclasses
import math

import ekf_synthetic as syn
import numpy as np
import pytest

from usv_common.frames import rpy_to_quaternion
from usv_estimation.ekf_core import BG, EkfConfig, InnovationGate
from usv_estimation.estimator import (
    STATUS_SIGMA_FLOOR,
    Estimator,
    floored_covariance,
    imu_input,
    level_lever_arm,
)
from usv_estimation.validation import ImuSample

G = syn.G


def make(sc: syn.Scenario, **overrides) -> Estimator:
    cfg = EkfConfig(gps_lever_arm=list(sc.lever), **overrides)
    return Estimator(cfg, syn.DATUM)


def errors(rows: np.ndarray):
    t = rows[:, 0]
    pos = np.hypot(rows[:, 1] - rows[:, 3], rows[:, 2] - rows[:, 4])
    yaw = np.abs((rows[:, 5] - rows[:, 6] + math.pi) % (2 * math.pi) - math.pi)
    return t, pos, yaw, rows[:, 7]


def gps_outcomes(outcomes, t0: float, t1: float) -> list[str]:
    return [o.status for kind, t, o in outcomes if kind == "gps" and t0 <= t < t1]


@pytest.fixture(scope="module")
def nominal():
    sc = syn.Scenario(duration=60.0, outages=[(30.0, 40.0)], jumps=[(50.0, 52.0, (5.0, 0.0))])
    est = make(sc)
    rows, outcomes = syn.run(sc, est)
    return sc, est, rows, outcomes


def test_rtk_accuracy_beats_the_fix_noise(nominal):
    _sc, _est, rows, _ = nominal
    t, pos, yaw, _ = errors(rows)
    steady = (t > 10.0) & ~((t >= 30.0) & (t < 42.0)) & ~((t >= 50.0) & (t < 55.0))
    pos_rmse = float(np.sqrt(np.mean(pos[steady] ** 2)))
    yaw_rmse = math.degrees(float(np.sqrt(np.mean(yaw[steady] ** 2))))
    assert pos_rmse < 0.02  # target 3 cm; RTK sigma is 2 cm and the IMU smooths it
    assert yaw_rmse < 0.5  # target 1 deg; attitude noise is 0.5 deg per sample


def test_biases_are_estimated(nominal):
    sc, est, _rows, _ = nominal
    b = est.biases
    assert b["gyro"] == pytest.approx(sc.gyro_bias, abs=5e-4)
    assert b["accel_x"] == pytest.approx(sc.accel_bias[0], abs=0.015)
    assert b["accel_y"] == pytest.approx(sc.accel_bias[1], abs=0.015)


def test_outage_error_small_and_covered_by_the_covariance(nominal):
    _sc, _est, rows, outcomes = nominal
    t, pos, _yaw, sigma = errors(rows)
    during = (t >= 30.0) & (t < 40.0)
    assert set(gps_outcomes(outcomes, 30.0, 40.0)) == {"no_fix"}
    assert pos[during].max() < 0.5
    assert np.all(pos[during] <= 3.0 * sigma[during] + 1e-3)
    before = sigma[(t > 29.0) & (t < 30.0)].mean()
    assert sigma[during][-1] > 3.0 * before  # covariance grows without GPS


def test_reconverges_within_two_seconds(nominal):
    _sc, _est, rows, outcomes = nominal
    t, pos, _yaw, _ = errors(rows)
    assert set(gps_outcomes(outcomes, 40.0, 42.0)) == {"used"}
    assert pos[(t >= 42.0) & (t < 50.0)].max() < 0.05


def test_five_metre_jump_is_rejected(nominal):
    _sc, _est, rows, outcomes = nominal
    t, pos, _yaw, _ = errors(rows)
    assert set(gps_outcomes(outcomes, 50.0, 52.0)) == {"gated"}
    assert pos[(t >= 50.0) & (t < 53.0)].max() < 0.2
    assert set(gps_outcomes(outcomes, 52.0, 60.0)) == {"used"}


def test_sustained_consistent_offset_is_taken_after_gate_reset():
    sc = syn.Scenario(duration=45.0, jumps=[(20.0, 45.0, (2.0, 0.0))])
    est = make(sc)
    rows, outcomes = syn.run(sc, est)
    statuses = gps_outcomes(outcomes, 20.0, 45.0)
    first = statuses.index("reanchored")
    # 10 Hz fixes: rejected for gate_reset_s, then taken, then used as the new truth.
    assert set(statuses[:first]) == {"gated"}
    assert 4.9 <= first / sc.gps_rate <= 5.5
    assert set(statuses[first + 1 :]) == {"used"}
    t = rows[:, 0]
    shifted = np.hypot(rows[:, 1] - rows[:, 3] - 2.0, rows[:, 2] - rows[:, 4])
    assert shifted[t > 20.0 + first / sc.gps_rate + 2.0].max() < 0.1


def test_long_outage_recovers_within_two_seconds():
    sc = syn.Scenario(duration=60.0, outages=[(15.0, 45.0)])
    est = make(sc)
    rows, outcomes = syn.run(sc, est)
    t, pos, _yaw, sigma = errors(rows)
    during = (t >= 15.0) & (t < 45.0)
    assert np.all(pos[during] <= 3.0 * sigma[during] + 1e-3)
    assert "gated" not in gps_outcomes(outcomes, 45.0, 60.0)
    assert pos[(t >= 47.0)].max() < 0.05


def test_lever_arm_is_modelled():
    sc = syn.Scenario(duration=30.0, lever=(0.4, 0.2, 0.0))
    right = errors(syn.run(sc, make(sc))[0])
    wrong = errors(syn.run(sc, Estimator(EkfConfig(), syn.DATUM))[0])
    late = right[0] > 10.0
    assert np.sqrt(np.mean(right[1][late] ** 2)) < 0.02
    assert np.sqrt(np.mean(wrong[1][late] ** 2)) > 0.2  # the antenna is 0.45 m from base_link


def test_late_fixes_are_lag_compensated():
    sc = syn.Scenario(duration=30.0)
    est = make(sc)
    events = syn.stream(sc)
    # The fix arrives 60 ms after its stamp: the filter is already past it.
    events.sort(key=lambda e: e[1].stamp + (0.06 if e[0] == "gps" else 0.0))
    errs = []
    for kind, s in events:
        out = est.add_imu(s, s.stamp) if kind == "imu" else est.add_gps(s, s.stamp + 0.06)
        assert out.status in ("used", "waiting"), out
        if kind == "imu" and s.stamp > 10.0:
            od = est.odometry()
            p, _yaw, _v = syn.truth_at(sc, od.stamp)
            errs.append(math.hypot(od.x - p[0], od.y - p[1]))
    assert np.sqrt(np.mean(np.square(errs))) < 0.02


def test_fix_older_than_max_lag_is_dropped():
    sc = syn.Scenario(duration=3.0)
    est = make(sc)
    fixes = []
    for kind, s in syn.stream(sc):
        if kind == "gps":
            fixes.append(s)
            if s.stamp > 1.0:
                continue  # fixes stop at 1 s, the IMU goes on to 3 s
        (est.add_imu if kind == "imu" else est.add_gps)(s, s.stamp)
    late = dataclasses.replace(fixes[-1], stamp=est.time - 1.5)  # in order, but 1.5 s old
    out = est.add_gps(late, est.time)
    assert out.dropped and "older than the filter time" in out.reason


def test_starts_without_imu_orientation_and_learns_yaw():
    sc = syn.Scenario(duration=60.0, amp=(20.0, 10.0))
    est = make(sc)
    rows = []
    for kind, s in syn.stream(sc):
        if kind == "imu":
            s = dataclasses.replace(s, orientation=None)
            est.add_imu(s, s.stamp)
            od = est.odometry()
            if od is not None:
                _p, yaw, _v = syn.truth_at(sc, od.stamp)
                rows.append((od.stamp, abs(math.remainder(od.yaw - yaw, 2 * math.pi))))
        else:
            est.add_gps(s, s.stamp)
    r = np.array(rows)
    assert math.degrees(r[0, 1]) > 20.0  # starts at yaw 0, the hull heads about 45 deg
    # Learnt from the lever arm and the accelerations alone (no attitude): within a few degrees.
    assert math.degrees(r[r[:, 0] > 40.0, 1].max()) < 6.0


def test_clock_jump_back_resets_and_reinitialises():
    sc = syn.Scenario(duration=5.0)
    est = make(sc)
    for _ in range(2):  # the same 5 s twice: a restarted simulation
        for kind, s in syn.stream(sc):
            (est.add_imu if kind == "imu" else est.add_gps)(s, s.stamp)
    assert est.resets == 1
    assert est.initialized and est.time == pytest.approx(5.0, abs=0.01)


def test_gap_without_samples_restarts_from_next_fix():
    sc = syn.Scenario(duration=20.0)
    est = make(sc)
    for kind, s in syn.stream(sc):
        if 5.0 <= s.stamp < 12.0:
            continue  # both sensors silent for 7 s > max_gap_s
        out = (est.add_imu if kind == "imu" else est.add_gps)(s, s.stamp)
    assert est.resets == 1 and out.status == "used"
    od = est.odometry()
    p, _yaw, _v = syn.truth_at(sc, od.stamp)
    assert math.hypot(od.x - p[0], od.y - p[1]) < 0.05


def test_status_limits_the_claimed_accuracy():
    assert STATUS_SIGMA_FLOOR[0] >= 1.0  # a plain fix: metres, whatever its covariance says
    assert STATUS_SIGMA_FLOOR[2] == pytest.approx(0.02)  # RTK fixed: 2 cm
    R = floored_covariance(np.diag([4e-4, 4e-4]), STATUS_SIGMA_FLOOR[0])
    assert np.linalg.eigvalsh(R).min() == pytest.approx(STATUS_SIGMA_FLOOR[0] ** 2)
    R = np.array([[0.01, 0.004], [0.004, 0.02]])
    assert np.array_equal(floored_covariance(R, 0.02), R)


def _imu(w, f, q):
    eye = np.diag([1e-4, 1e-4, 1e-4]).ravel()
    return ImuSample(
        1.0, np.asarray(w, float), np.asarray(f, float), np.asarray(q, float), eye, eye, eye
    )


def test_levelling_removes_gravity_and_uses_euler_rates():
    roll, pitch = math.radians(10.0), math.radians(-5.0)
    q = rpy_to_quaternion(roll, pitch, 0.3)
    # At rest, the specific force is gravity seen in the tilted body frame.
    R = np.array(  # body -> level (Ry(pitch) Rx(roll)), so level -> body is its transpose
        [
            [math.cos(pitch), math.sin(pitch) * math.sin(roll), math.sin(pitch) * math.cos(roll)],
            [0.0, math.cos(roll), -math.sin(roll)],
            [-math.sin(pitch), math.cos(pitch) * math.sin(roll), math.cos(pitch) * math.cos(roll)],
        ]
    )
    f_body = R.T @ np.array([0.0, 0.0, G])
    yaw_rate = 0.2
    # Body rates of a pure yaw rate under roll and pitch (inverse Euler kinematics).
    w_body = (
        np.array(
            [-math.sin(pitch), math.sin(roll) * math.cos(pitch), math.cos(roll) * math.cos(pitch)]
        )
        * yaw_rate
    )
    inp = imu_input(_imu(w_body, f_body, q), EkfConfig())
    assert inp.force_xy == pytest.approx((0.0, 0.0), abs=1e-9)
    assert inp.yaw_rate == pytest.approx(yaw_rate, abs=1e-12)
    assert (inp.roll, inp.pitch, inp.yaw) == pytest.approx((roll, pitch, 0.3), abs=1e-12)
    # A levelling error of the reported variance is charged to the accelerometer noise.
    assert inp.accel_var >= G * G * 1e-4


def test_offset_imu_centripetal_term_is_removed():
    cfg = EkfConfig(imu_position=[0.3, -0.1, 0.0])
    r = 0.5
    # A hull turning steadily about base_link: the IMU at (0.3, -0.1) feels -r^2 * (0.3, -0.1).
    inp = imu_input(_imu([0, 0, r], [-r * r * 0.3, r * r * 0.1, G], (0, 0, 0, 1)), cfg)
    assert inp.force_xy == pytest.approx((0.0, 0.0), abs=1e-12)


def test_tilted_lever_arm():
    assert level_lever_arm([0.2, 0.1, 0.0], 0.0, 0.0) == pytest.approx((0.2, 0.1))
    # Rolled 90 deg to port... the mast top (z 1 m) moves to starboard (-y): 1 m.
    assert level_lever_arm([0.0, 0.0, 1.0], math.pi / 2, 0.0) == pytest.approx((0.0, -1.0))
    assert level_lever_arm([0.0, 0.0, 1.0], 0.0, math.pi / 2) == pytest.approx((1.0, 0.0))


def test_gate_rule():
    gate = InnovationGate(threshold=16.0, reset_after_s=5.0, consistency=0.5)
    assert gate.judge(0.0, np.array([0.01, 0.0]), 1.0) == gate.ACCEPT
    # Inconsistent outliers never re-anchor, however long they last.
    for k in range(100):
        off = 5.0 if k % 2 else -5.0
        assert gate.judge(0.1 * k, np.array([off, 0.0]), 1e4) == gate.REJECT
    gate.clear()
    verdicts = [gate.judge(0.1 * k, np.array([5.0, 0.01 * (k % 3)]), 1e4) for k in range(60)]
    assert verdicts.index(gate.REANCHOR) == 50  # 5 s of agreeing outliers


def test_state_stays_finite_and_p_symmetric_positive(nominal):
    _sc, est, _rows, _ = nominal
    P = est.ekf.P
    assert np.all(np.isfinite(est.ekf.x)) and np.all(np.isfinite(P))
    assert np.allclose(P, P.T)
    assert np.linalg.eigvalsh(P).min() > 0.0
    assert P[BG, BG] > 0.0


def test_odometry_twist_is_in_base_link_and_covariances_consistent():
    sc = syn.Scenario(duration=20.0)
    est = make(sc)
    syn.run(sc, est)
    od = est.odometry()
    _p, yaw, v = syn.truth_at(sc, od.stamp)
    c, s = math.cos(yaw), math.sin(yaw)
    body = (c * v[0] + s * v[1], -s * v[0] + c * v[1])
    assert np.hypot(*np.subtract(od.body_velocity, body)) < 0.05
    assert np.hypot(*np.subtract(od.velocity_map, v)) < 0.05
    for cov in (od.pose_covariance.reshape(6, 6), od.twist_covariance.reshape(6, 6)):
        assert np.allclose(cov, cov.T) and np.linalg.eigvalsh(cov).min() > 0.0


def test_tilt_smoother_follows_rolling_without_lag_and_averages_noise():
    from usv_estimation.estimator import TiltSmoother

    rng = np.random.default_rng(1)
    smoother = TiltSmoother(tau=0.5)
    amp, w, sigma = math.radians(5.0), 2 * math.pi / 1.5, 0.005  # waves: 5 deg at 1.5 s
    errs, raw = [], []
    for k in range(1, 1001):
        t = 0.01 * k
        roll, roll_rate = amp * math.sin(w * t), amp * w * math.cos(w * t)
        meas = roll + rng.normal(0.0, sigma)
        r, p, factor = smoother.update(t, meas, 0.0, (roll_rate, 0.0, 0.0))
        if t > 2.0:
            errs.append(r - roll)
            raw.append(meas - roll)
    # Noise averaged, and no lag: a lag of only 10 ms would alone cost 0.0026 rad RMS here.
    assert np.std(raw) == pytest.approx(sigma, rel=0.1)
    assert np.sqrt(np.mean(np.square(errs))) < 0.3 * sigma
    assert factor == pytest.approx(0.01 / 1.01, rel=0.05)  # the variance it reports shrinks
