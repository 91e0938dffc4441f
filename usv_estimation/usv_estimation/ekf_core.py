"""Planar EKF of the hull in ``map``, on filterpy's ExtendedKalmanFilter.

State (10,), map frame (ENU at the mission datum) unless said otherwise::

    0 x, 1 y          position of base_link, m
    2 yaw             heading of base_link from +x (east), counter-clockwise, rad
    3 vx, 4 vy        velocity of base_link in map, m/s
    5 yaw_rate        rad/s (the gyro's, bias-corrected: a pseudo-state refreshed each IMU step)
    6 bax, 7 bay      accelerometer bias in the levelled body frame (forward, left), m/s^2
    8 bg              gyro bias on the yaw rate, rad/s
    9 b_att           offset of the IMU's attitude yaw from the true yaw, rad (heading
                      references drift: magnetometers, an autopilot's own yaw resets)

Prediction is driven by the IMU: yaw rate from the gyro (Euler kinematics, so roll and pitch do
not leak into it), and the specific force levelled with the IMU's roll and pitch, so that gravity
(+9.81 on z when level) drops out of the horizontal axes, then rotated into map with the filter's
yaw. Updates: GPS antenna position (the lever arm rotated by roll, pitch and yaw) and the IMU's
attitude yaw (z = yaw + b_att). Residuals of angles are wrapped.

This module does the filter arithmetic only; :mod:`usv_estimation.estimator` decides what to feed
it and when (validation, timing, gating, initialisation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter

from usv_common.frames import body_to_map, wrap_angle

# State indices.
X, Y, YAW, VX, VY, YAW_RATE, BAX, BAY, BG, BATT = range(10)
DIM_X = 10
POSITION = (X, Y)
STATE_NAMES = ("x", "y", "yaw", "vx", "vy", "yaw_rate", "bax", "bay", "bg", "b_att")


def _doc(text: str, default):
    return field(default=default, metadata={"doc": text})


def _doc_list(text: str, default: list[float]):
    return field(default_factory=lambda: list(default), metadata={"doc": text})


@dataclass
class EkfConfig:
    """Filter parameters (SI units). Sensor noise comes from each message's covariance; these
    are floors, unmodelled-motion densities, priors and the outlier-gate rule."""

    gps_lever_arm: list[float] = _doc_list(
        "GPS antenna position in base_link [x fwd, y left, z up], m", [0.0, 0.0, 0.0]
    )
    imu_position: list[float] = _doc_list(
        "IMU position in base_link [x, y, z], m (x, y used for centripetal compensation)",
        [0.0, 0.0, 0.0],
    )
    tilt_smoothing_s: float = _doc(
        "time constant blending gyro-integrated roll/pitch with the IMU attitude for levelling, "
        "s (0: use the attitude as is)",
        0.5,
    )
    accel_noise_floor: float = _doc("lowest accelerometer sigma per sample used, m/s^2", 0.02)
    gyro_noise_floor: float = _doc("lowest gyro sigma per sample used, rad/s", 0.001)
    accel_process_psd: float = _doc(
        "unmodelled horizontal acceleration density (waves, vibration), (m/s^2)^2/Hz", 1e-4
    )
    gyro_process_psd: float = _doc("unmodelled yaw-rate density, (rad/s)^2/Hz", 1e-6)
    accel_bias_walk: float = _doc("accelerometer bias random walk, (m/s^2)^2/s", 1e-6)
    gyro_bias_walk: float = _doc("gyro bias random walk, (rad/s)^2/s", 1e-8)
    attitude_bias_walk: float = _doc("attitude yaw offset random walk, rad^2/s", 1e-7)
    stale_imu_accel_psd: float = _doc(
        "acceleration density assumed while predicting without IMU, (m/s^2)^2/Hz", 0.5
    )
    init_position_sigma: float = _doc(
        "added to the first fix's own sigma at (re)initialisation, m: one fix cannot confirm "
        "the accuracy it claims (a float solution or a multipath hit can be metres off while "
        "reporting RTK), so the next fixes, not the gate, decide",
        5.0,
    )
    init_velocity_sigma: float = _doc("initial velocity sigma, m/s", 0.5)
    init_accel_bias_sigma: float = _doc("initial accelerometer bias sigma, m/s^2", 0.1)
    init_gyro_bias_sigma: float = _doc("initial gyro bias sigma, rad/s", 0.01)
    init_attitude_bias_sigma: float = _doc(
        "initial attitude yaw offset sigma, rad (raise for an uncalibrated magnetometer)", 0.01
    )
    unknown_yaw_sigma: float = _doc("initial yaw sigma when the IMU gives no orientation, rad", 3.0)
    min_gps_sigma: float = _doc("floor of the GPS horizontal sigma, m", 0.005)
    min_yaw_sigma: float = _doc("floor of the IMU attitude yaw sigma, rad", 0.002)
    gps_gate_d2: float = _doc(
        "GPS gate: squared Mahalanobis distance (chi-square, 2 dof; 16 = 99.97 %)", 16.0
    )
    attitude_gate_d2: float = _doc(
        "attitude gate: squared Mahalanobis distance (chi-square, 1 dof; 16 = 4 sigma)", 16.0
    )
    gate_reset_s: float = _doc(
        "a run of gated measurements that agree with each other for this long re-anchors the "
        "filter on them, s",
        5.0,
    )
    gps_consistency_m: float = _doc(
        "gated GPS residuals within this of their run's mean count as one consistent offset, m",
        0.5,
    )
    attitude_consistency_rad: float = _doc(
        "gated attitude residuals within this of their run's mean are consistent, rad", 0.05
    )
    attitude_period_s: float = _doc(
        "minimum interval between attitude yaw updates, s (0: every IMU sample)", 0.1
    )
    max_predict_step_s: float = _doc("longest single prediction step, s", 0.05)
    predict_period_s: float = _doc(
        "IMU samples integrated into one prediction over up to this long, s (0: one per sample); "
        "a fix, an attitude update or a read of the estimate predicts at once",
        0.0,
    )
    max_gap_s: float = _doc(
        "no sample for longer than this: the filter restarts from the next fix, s", 5.0
    )
    imu_timeout_s: float = _doc(
        "IMU older than this: predict without it (constant velocity), s", 0.5
    )
    max_gps_lag_s: float = _doc(
        "fix stamped up to this before the filter time: applied with lag compensation, s "
        "(topics arrive out of step by ~50 ms wall, i.e. 0.5 s sim at a real-time factor 10)",
        1.0,
    )
    max_future_s: float = _doc("stamps further ahead of the clock than this are dropped, s", 0.5)
    max_age_s: float = _doc(
        "stamps older than this behind the clock are dropped, s (a node catching up on a "
        "backlog at a real-time factor of 10 is 0.2 s of wall time behind per 2 s)",
        5.0,
    )
    heave_sigma: float = _doc("sigma reported for z (the water plane, not estimated), m", 0.05)

    def __post_init__(self) -> None:
        for name in ("gps_lever_arm", "imu_position"):
            v = getattr(self, name)
            if len(v) != 3 or not all(math.isfinite(float(c)) for c in v):
                raise ValueError(f"{name} must be 3 finite numbers [x, y, z] m, got {v}")
            if max(abs(float(c)) for c in v) > 5.0:
                raise ValueError(f"{name} {v} is more than 5 m from base_link on a 0.8 m hull")
        positive = (
            "accel_noise_floor",
            "gyro_noise_floor",
            "init_position_sigma",
            "init_velocity_sigma",
            "init_accel_bias_sigma",
            "init_gyro_bias_sigma",
            "init_attitude_bias_sigma",
            "unknown_yaw_sigma",
            "min_gps_sigma",
            "min_yaw_sigma",
            "gps_gate_d2",
            "attitude_gate_d2",
            "gate_reset_s",
            "gps_consistency_m",
            "attitude_consistency_rad",
            "max_predict_step_s",
            "max_gap_s",
            "imu_timeout_s",
            "max_future_s",
            "max_age_s",
            "heave_sigma",
            "stale_imu_accel_psd",
        )
        for name in positive:
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        non_negative = (
            "accel_process_psd",
            "gyro_process_psd",
            "accel_bias_walk",
            "gyro_bias_walk",
            "attitude_bias_walk",
            "attitude_period_s",
            "predict_period_s",
            "max_gps_lag_s",
            "tilt_smoothing_s",
        )
        for name in non_negative:
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")


def _inverse_small(S: np.ndarray) -> np.ndarray | None:
    """S^-1 of a 1x1 or 2x2 innovation covariance in closed form (None if singular or not
    finite); larger S through numpy."""
    if S.shape == (1, 1):
        s = S[0, 0]
        return np.array([[1.0 / s]]) if s != 0.0 and math.isfinite(s) else None
    if S.shape == (2, 2):
        a, b, c, d = S[0, 0], S[0, 1], S[1, 0], S[1, 1]
        det = a * d - b * c
        if det == 0.0 or not math.isfinite(det):
            return None
        return np.array([[d, -b], [-c, a]]) / det
    try:
        return np.linalg.inv(S)
    except np.linalg.LinAlgError:
        return None


# Entries of F (flat, row-major) that depend on the step, in the order predict() writes them.
_F_INDEX = np.ravel_multi_index(
    np.array(
        [
            (X, VX), (Y, VY), (X, YAW), (Y, YAW), (VX, YAW), (VY, YAW),
            (X, BAX), (X, BAY), (Y, BAX), (Y, BAY), (VX, BAX), (VX, BAY), (VY, BAX), (VY, BAY),
            (YAW, YAW_RATE), (YAW, BG), (YAW_RATE, YAW_RATE), (YAW_RATE, BG),
        ]
    ).T,
    (DIM_X, DIM_X),
)  # fmt: skip
_NO_BIAS = (0.0,) * 8
# Entries of Q (flat) that predict() writes; the rest stay zero.
_Q_INDEX = np.ravel_multi_index(
    np.array(
        [
            (X, X), (Y, Y), (X, VX), (VX, X), (Y, VY), (VY, Y), (VX, VX), (VY, VY),
            (YAW, YAW), (YAW_RATE, YAW_RATE), (BAX, BAX), (BAY, BAY), (BG, BG), (BATT, BATT),
        ]
    ).T,
    (DIM_X, DIM_X),
)  # fmt: skip


class PlanarEkf:
    """The filter arithmetic: propagate with IMU inputs, innovations, gated updates, inflation.

    All methods keep x and P finite: a step that would produce a non-finite value is undone and
    reported (returns False), so the state never becomes NaN whatever the inputs.
    """

    def __init__(self, config: EkfConfig) -> None:
        self.config = config
        self._kf = ExtendedKalmanFilter(dim_x=DIM_X, dim_z=2)
        self._F = np.eye(DIM_X)
        self._Q = np.zeros((DIM_X, DIM_X))
        # Flat views of F and Q for predict()'s indexed writes.
        self._F_flat, self._Q_flat = self._F.reshape(-1), self._Q.reshape(-1)
        self._eye = np.eye(DIM_X)
        self.initialized = False

    # -- state access ------------------------------------------------------------------------
    @property
    def x(self) -> np.ndarray:
        """State (10,) (a view; do not modify)."""
        return self._kf.x[:, 0]

    @property
    def P(self) -> np.ndarray:
        """Covariance (10, 10)."""
        return self._kf.P

    def initialize(
        self, position: np.ndarray, position_cov: np.ndarray, yaw: float, yaw_var: float
    ) -> None:
        """Start from a position (m, map), its 2x2 covariance, a yaw (rad) and its variance."""
        c = self.config
        x = np.zeros((DIM_X, 1))
        x[X, 0], x[Y, 0], x[YAW, 0] = float(position[0]), float(position[1]), float(yaw)
        P = np.diag(
            [
                0.0,
                0.0,
                yaw_var,
                c.init_velocity_sigma**2,
                c.init_velocity_sigma**2,
                0.01,
                c.init_accel_bias_sigma**2,
                c.init_accel_bias_sigma**2,
                c.init_gyro_bias_sigma**2,
                c.init_attitude_bias_sigma**2,
            ]
        )
        P[0:2, 0:2] = position_cov
        self._kf.x = x
        self._kf.P = P
        self.initialized = True

    # -- prediction --------------------------------------------------------------------------
    def predict(
        self,
        dt: float,
        yaw_rate: float,
        specific_force_xy: tuple[float, float],
        accel_psd: float,
        gyro_psd: float,
        gyro_var: float,
        imu_ok: bool = True,
    ) -> bool:
        """Advance by ``dt`` s with the measured yaw rate (rad/s) and levelled specific force
        (m/s^2, forward/left); ``accel_psd``/``gyro_psd`` are the sensors' white-noise densities
        ((m/s^2)^2/Hz, (rad/s)^2/Hz) and ``gyro_var`` the per-sample gyro variance. With
        ``imu_ok`` False the model is constant velocity and yaw rate. False if undone.

        The equations are filterpy's ``ExtendedKalmanFilter.predict`` (x <- f(x, u),
        P <- F P F^T + Q, the same numpy expression, so the same bits), with f evaluated in
        plain floats and F and Q filled by one indexed write each: filterpy's predict also
        copies x and P into its prior history at every call, which this filter never reads,
        and element-wise numpy access cost most of a step's time here.
        """
        if not (dt > 0.0 and math.isfinite(dt)):
            return False
        c = self.config
        kf = self._kf
        xs = kf.x[:, 0].tolist()
        fx, fy = specific_force_xy
        yaw = xs[YAW]
        if imu_ok:
            r = yaw_rate - xs[BG]
            yaw_mid = yaw + 0.5 * r * dt
            cy, sy = math.cos(yaw_mid), math.sin(yaw_mid)
            abx, aby = fx - xs[BAX], fy - xs[BAY]
            amx, amy = cy * abx - sy * aby, sy * abx + cy * aby
        else:
            r = xs[YAW_RATE]
            amx = amy = 0.0
        h2 = 0.5 * dt * dt
        xs[X] += xs[VX] * dt + h2 * amx
        xs[Y] += xs[VY] * dt + h2 * amy
        xs[VX] += amx * dt
        xs[VY] += amy * dt
        xs[YAW] = wrap_angle(yaw + r * dt)
        xs[YAW_RATE] = r
        if imu_ok:
            bias = (-h2 * cy, h2 * sy, -h2 * sy, -h2 * cy, -dt * cy, dt * sy, -dt * sy, -dt * cy)
            rates = (0.0, -dt, 0.0, -1.0)
        else:
            bias, rates = _NO_BIAS, (dt, 0.0, 1.0, 0.0)
        self._F_flat[_F_INDEX] = (dt, dt, -h2 * amy, h2 * amx, -dt * amy, dt * amx, *bias, *rates)
        qa = (accel_psd + c.accel_process_psd if imu_ok else c.stale_imu_accel_psd) * dt
        qp, qv = qa * dt * dt / 3.0, qa * dt / 2.0
        if imu_ok:
            q_yaw, q_rate = (gyro_psd + c.gyro_process_psd) * dt, gyro_var
        else:
            # The yaw rate random-walks; its integral enters yaw through F.
            q_yaw, q_rate = c.gyro_process_psd * dt, c.stale_imu_accel_psd * dt
        q_ba = c.accel_bias_walk * dt
        self._Q_flat[_Q_INDEX] = (
            qp, qp, qv, qv, qv, qv, qa, qa, q_yaw, q_rate, q_ba, q_ba,
            c.gyro_bias_walk * dt, c.attitude_bias_walk * dt,
        )  # fmt: skip
        F, Q = self._F, self._Q
        P = np.dot(F, kf.P).dot(F.T) + Q
        if not (all(map(math.isfinite, xs)) and np.isfinite(P).all()):
            return False
        kf.x[:, 0] = xs
        kf.P, kf.F, kf.Q = P, F, Q
        return True

    # -- measurements ------------------------------------------------------------------------
    def antenna_innovation(
        self, z: np.ndarray, R: np.ndarray, lever_level: tuple[float, float], lag: float = 0.0
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """(residual y (2,), H (2,10), S (2,2), d^2) of an antenna position fix.

        z : measured antenna position (m, map); R : its covariance (m^2);
        lever_level : lever arm levelled by roll and pitch (forward, left), m;
        lag : how long before the filter time the fix was taken, s (first-order compensation).
        """
        x = self._kf.x[:, 0]
        lx, ly = lever_level
        ox, oy = body_to_map(x[YAW], lx, ly)  # antenna offset in map
        hx = np.array([x[X] + ox - x[VX] * lag, x[Y] + oy - x[VY] * lag])
        H = np.zeros((2, DIM_X))
        H[0, X] = H[1, Y] = 1.0
        H[0, YAW], H[1, YAW] = body_to_map(x[YAW], -ly, lx)  # d(offset)/d(yaw)
        H[0, VX] = H[1, VY] = -lag
        y = np.asarray(z, dtype=float) - hx
        S = H @ self._kf.P @ H.T + R
        d2 = float(y @ np.linalg.solve(S, y))
        return y, H, S, d2

    def attitude_innovation(self, z_yaw: float, var: float) -> tuple[np.ndarray, np.ndarray, float]:
        """(wrapped residual (1,), H (1,10), d^2) of an attitude yaw z = yaw + b_att (rad)."""
        x = self._kf.x[:, 0]
        y = np.array([wrap_angle(z_yaw - x[YAW] - x[BATT])])
        H = np.zeros((1, DIM_X))
        H[0, YAW] = H[0, BATT] = 1.0
        S = self._kf.P[YAW, YAW] + self._kf.P[BATT, BATT] + 2.0 * self._kf.P[YAW, BATT] + var
        return y, H, float(y[0] * y[0] / S)

    def update(self, y: np.ndarray, H: np.ndarray, R: np.ndarray) -> bool:
        """Apply the (already computed) residual ``y`` with Jacobian ``H`` and noise ``R``.

        The residual, wrapping included, is the one the gate judged. The equations are
        filterpy's ``ExtendedKalmanFilter.update`` (K = P H^T S^-1, Joseph-form covariance),
        with S inverted in closed form for the 1- and 2-row measurements of this filter:
        filterpy's own update inverts S with ``scipy.linalg.inv`` and deep-copies z and copies
        x and P for its history at every call, about two thirds of an update's time here, and
        this filter reads none of that history. False (and nothing changed) if the result would
        not be finite.
        """
        kf = self._kf
        dim = len(y)
        y = np.asarray(y, dtype=float).reshape(dim, 1)
        R = np.asarray(R, dtype=float).reshape(dim, dim)
        P = kf.P
        PHT = P @ H.T
        S = H @ PHT + R
        SI = _inverse_small(S)
        if SI is None:
            return False
        K = PHT @ SI
        x = kf.x + K @ y
        x[YAW, 0] = wrap_angle(x[YAW, 0])
        I_KH = self._eye - K @ H
        P = I_KH @ P @ I_KH.T + K @ R @ K.T
        if not (np.isfinite(x).all() and np.isfinite(P).all()):
            return False
        # Keep P symmetric against round-off over millions of steps.
        kf.x, kf.P = x, 0.5 * (P + P.T)
        kf.y, kf.S, kf.SI, kf.K = y, S, SI, K
        return True

    def widen(self, indices: tuple[int, ...], cov: np.ndarray) -> None:
        """Add the covariance ``cov`` (positive semi-definite, finite) to P's block at
        ``indices`` (a doubt the filter had not modelled, as a possible offset o: o o^T)."""
        cov = np.asarray(cov, dtype=float)
        if np.isfinite(cov).all():
            idx = np.asarray(indices)
            self._kf.P[np.ix_(idx, idx)] += 0.5 * (cov + cov.T)

    def inflate(self, indices: tuple[int, ...], variances: np.ndarray) -> None:
        """Add ``variances`` to the diagonal of P at ``indices`` (re-anchoring on a measurement)."""
        for i, v in zip(indices, variances, strict=True):
            if math.isfinite(float(v)) and v > 0.0:
                self._kf.P[i, i] += float(v)


class InnovationGate:
    """Mahalanobis gate with a documented way back in.

    A measurement with d^2 <= ``threshold`` is accepted. A rejected one starts (or extends) a run
    of rejections; a residual further than ``consistency`` from the run's mean starts a new run.
    While a run is open there are two explanations of the data: the filter is right and the run
    is an outlier, or the filter is wrong by the run's offset. A later measurement inside the
    gate is accepted only if it is closer (Mahalanobis, in its own innovation covariance) to the
    filter than to the run: a filter whose covariance has merely grown while it was rejecting
    the truth must not take the truth in small, velocity-corrupting steps, while a return to the
    filter after a multipath jump clears the run at once. When a run has lasted
    ``reset_after_s`` (at least 3 measurements), its measurements agree with each other and not
    with the filter: the filter is wrong (a bad first fix, a long outage it drifted through, a
    jump of the reference), so the gate says "re-anchor" and the caller inflates the covariance
    and takes the measurement. A short multipath jump, or noise, never lasts that long.
    """

    ACCEPT = "accept"
    REJECT = "reject"
    REANCHOR = "reanchor"

    def __init__(self, threshold: float, reset_after_s: float, consistency: float) -> None:
        self.threshold = threshold
        self.reset_after_s = reset_after_s
        self.consistency = consistency
        self._run_start: float | None = None
        self._run_sum: np.ndarray | None = None
        self._run_count = 0

    def judge(self, t: float, residual: np.ndarray, d2: float, S: np.ndarray | None = None) -> str:
        """The verdict for a measurement at time ``t`` (s) with ``residual`` and ``d2``.

        ``S`` is the innovation covariance behind ``d2`` (its units squared); without it the
        distance to the run is ``d2`` scaled by the squared-length ratio (exact in 1-D).
        """
        r = np.asarray(residual, dtype=float).reshape(-1)
        offset = self.offset
        if d2 <= self.threshold and (offset is None or d2 <= self._distance2(r - offset, r, d2, S)):
            self.clear()
            return self.ACCEPT
        if offset is None or np.max(np.abs(r - offset)) > self.consistency:
            self._run_start, self._run_sum, self._run_count = t, r.copy(), 1
            return self.REJECT
        self._run_sum += r
        self._run_count += 1
        if t - self._run_start >= self.reset_after_s and self._run_count >= 3:
            self.clear()
            return self.REANCHOR
        return self.REJECT

    @staticmethod
    def _distance2(v: np.ndarray, r: np.ndarray, d2: float, S: np.ndarray | None) -> float:
        if S is not None:
            S = np.asarray(S, dtype=float).reshape(len(v), len(v))
            return float(v @ np.linalg.solve(S, v))
        rr = float(r @ r)
        return d2 * float(v @ v) / rr if rr > 0.0 else math.inf

    @property
    def offset(self) -> np.ndarray | None:
        """Mean residual of the current run of rejections (the filter's possible error), or
        None when no run is open."""
        if self._run_start is None:
            return None
        return self._run_sum / self._run_count

    @property
    def rejecting_since(self) -> float | None:
        """Start time (s) of the current run of rejections, or None."""
        return self._run_start

    def clear(self) -> None:
        self._run_start, self._run_sum, self._run_count = None, None, 0
