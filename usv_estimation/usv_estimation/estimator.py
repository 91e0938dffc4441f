"""Sample intake of the EKF: validation, ordering, initialisation, timing, gating, output.

:class:`Estimator` is what the node (and the benchmark, and the tests) feed: every IMU and GPS
sample goes through :meth:`Estimator.add_imu` / :meth:`Estimator.add_gps`, which return an
:class:`Outcome` saying what happened to it. No rclpy here.

Rules (all times are the samples' stamps, s):

* Drop (status ``invalid``): malformed samples (see :mod:`usv_estimation.validation`), stamps
  repeated, out of order, beyond ``max_future_s`` ahead of or ``max_age_s`` behind the clock,
  fixes older than the filter time by more than ``max_gps_lag_s``.
* Initialise on the first fix with an IMU sample at most ``imu_timeout_s`` old: yaw from the
  IMU attitude (or unknown, sigma ``unknown_yaw_sigma``, if it gives none), position = fix minus
  the rotated lever arm, its covariance the fix's plus ``init_position_sigma``^2 (a single fix
  cannot show that it is as good as it claims; the next fixes decide). Until then samples are
  ``waiting``.
* Predict to every IMU stamp (inputs averaged over the interval: trapezoidal), and to a fix's
  stamp with the last IMU input held; without IMU for ``imu_timeout_s``, predict at constant
  velocity with ``stale_imu_accel_psd``. With ``predict_period_s`` > 0 the IMU samples of up
  to that long are one prediction with their time-averaged yaw rate and force (the simulated
  stack: one per 25 Hz odometry period, not four); a fix, an attitude update or a read of the
  estimate predicts over the samples taken so far first (``sample_time``: where that takes it).
* Attitude yaw update at most every ``attitude_period_s``. GPS update on every fix with a fix.
  Both pass an :class:`~usv_estimation.ekf_core.InnovationGate` (``gated``; ``reanchored``
  after a consistent run of ``gate_reset_s``). NO_FIX fixes are ``no_fix``: prediction only.
  While a run of gated fixes is open, the reported covariance covers it: the filter is either
  right or off by the run's offset, and the odometry says so.
* The measurement noise of a fix is its covariance, floored by what its status can deliver
  (usv_common.gnss): a plain fix cannot claim RTK accuracy.
* A clock that jumps back by more than 1 s (a restarted simulation or log) resets the filter;
  a gap of more than ``max_gap_s`` without any sample restarts it from the next fix.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from usv_common.frames import body_to_map, quaternion_to_rpy, wrap_angle
from usv_common.geodesy import LocalFrame
from usv_common.gnss import FIX_MODELS, FixQuality, NavSatStatusCode
from usv_estimation.ekf_core import (
    BATT,
    BG,
    DIM_X,
    POSITION,
    VX,
    VY,
    YAW,
    YAW_RATE,
    EkfConfig,
    InnovationGate,
    PlanarEkf,
    X,
    Y,
)
from usv_estimation.validation import (
    GpsSample,
    ImuSample,
    StampGuard,
    check_gps,
    check_imu,
    horizontal_covariance,
)

GRAVITY = 9.80665  # m/s^2, standard gravity (only used to weigh levelling errors)
#: Clock moving back by more than this (s) means a new run: reset.
CLOCK_JUMP_BACK_S = 1.0
# Odometry covariances (36,), row-major over (x, y, z, roll, pitch, yaw): the entries the filter
# estimates (x, y, yaw rows and columns, from P or the twist's 3x3) and the diagonal it does not.
_POSE_TO = np.array([6 * a + b for a in (0, 1, 5) for b in (0, 1, 5)])
_POSE_FROM = np.array([DIM_X * i + j for i in (X, Y, YAW) for j in (X, Y, YAW)])
_UNESTIMATED = np.array([14, 21, 28])  # the pose's z, roll, pitch; the twist's vz, wx, wy
# Non-zero entries of d(v_b, yaw rate)/d(state) (3, DIM_X), flat, in the order odometry() writes.
_TWIST_JACOBIAN = np.array(
    [
        DIM_X * a + j
        for a, j in ((0, YAW), (0, VX), (0, VY), (1, YAW), (1, VX), (1, VY), (2, YAW_RATE))
    ]
)

#: Smallest horizontal sigma (m) each NavSatStatus can honestly claim (usv_common.gnss models).
STATUS_SIGMA_FLOOR: dict[int, float] = {
    NavSatStatusCode.FIX: FIX_MODELS[FixQuality.SINGLE].min_sigma,
    NavSatStatusCode.SBAS_FIX: FIX_MODELS[FixQuality.DGPS].min_sigma,
    NavSatStatusCode.GBAS_FIX: FIX_MODELS[FixQuality.RTK_FIXED].min_sigma,
}


@dataclass(frozen=True, slots=True)
class Outcome:
    """What the estimator did with one sample.

    status : "used" | "invalid" | "gated" | "reanchored" | "no_fix" | "waiting"
    reason : one line for logs ("" when used)
    """

    status: str
    reason: str = ""

    @property
    def dropped(self) -> bool:
        """The sample was bad and ignored (the node warns, throttled)."""
        return self.status == "invalid"


USED = Outcome("used")


@dataclass(frozen=True, slots=True)
class ImuInput:
    """An IMU sample reduced to what the planar filter needs.

    yaw_rate : rad/s (Euler kinematics from the body rates); force_xy : levelled specific force
    at base_link (forward, left), m/s^2; accel_var, gyro_var : per-sample variances;
    roll, pitch, yaw : rad from the IMU orientation (yaw None if not provided); yaw_var : rad^2.
    """

    stamp: float
    yaw_rate: float
    force_xy: tuple[float, float]
    accel_var: float
    gyro_var: float
    roll: float
    pitch: float
    yaw: float | None
    yaw_var: float
    roll_var: float
    pitch_var: float
    body_rates: tuple[float, float, float]


class TiltSmoother:
    """Complementary filter of roll and pitch: gyro-integrated, pulled towards the IMU's attitude
    with time constant ``tau`` (s).

    Levelling multiplies every roll/pitch error by g: an autopilot attitude with 0.3 deg of
    sample noise puts 0.05 m/s^2 of noise into the horizontal force, as much as the
    accelerometer's own. Integrating the gyro between attitude samples keeps real rolling (waves)
    without lag and averages that noise over ``tau``; the remaining error variance is about
    ``var * dt / (2 tau)``. ``tau`` 0 passes the attitude through.
    """

    def __init__(self, tau: float) -> None:
        self.tau = tau
        self._state: tuple[float, float, float] | None = None  # stamp, roll, pitch

    def update(
        self, stamp: float, roll: float, pitch: float, rates: tuple[float, float, float]
    ) -> tuple[float, float, float]:
        """(roll, pitch, variance factor) after the sample at ``stamp`` (s) with body rates."""
        prev = self._state
        dt = stamp - prev[0] if prev is not None else 0.0
        if self.tau <= 0.0 or prev is None or not 0.0 < dt < self.tau:
            self._state = (stamp, roll, pitch)
            return roll, pitch, 1.0
        r0, p0 = prev[1], prev[2]
        wx, wy, wz = rates
        sr, cr = math.sin(r0), math.cos(r0)
        tp = math.tan(max(-1.4, min(1.4, p0)))
        r_pred = r0 + (wx + (sr * wy + cr * wz) * tp) * dt  # Euler kinematics
        p_pred = p0 + (cr * wy - sr * wz) * dt
        a = dt / (self.tau + dt)
        r = r_pred + a * wrap_angle(roll - r_pred)
        p = p_pred + a * wrap_angle(pitch - p_pred)
        self._state = (stamp, r, p)
        return r, p, a / (2.0 - a)  # steady-state variance ratio of the first-order blend


def imu_input(
    sample: ImuSample, config: EkfConfig, smoother: TiltSmoother | None = None
) -> ImuInput:
    """Reduce a checked IMU sample: roll/pitch/yaw, yaw rate, levelled and CG-referred force.

    With a ``smoother``, roll and pitch are its complementary-filtered values (and their
    variance shrinks accordingly); yaw is always the IMU's own.
    """
    # map(float, ...): a generator expression per vector cost more than the levelling below.
    wx, wy, wz = map(float, sample.angular_velocity)
    fx, fy, fz = map(float, sample.linear_acceleration)
    acov = sample.linear_acceleration_covariance
    gcov = sample.angular_velocity_covariance
    if sample.orientation is not None:
        roll, pitch, yaw = quaternion_to_rpy(*map(float, sample.orientation))
        ocov = sample.orientation_covariance
        roll_var, pitch_var = float(ocov[0]), float(ocov[4])
        if smoother is not None:
            roll, pitch, factor = smoother.update(sample.stamp, roll, pitch, (wx, wy, wz))
            roll_var, pitch_var = roll_var * factor, pitch_var * factor
        yaw_var = max(float(ocov[8]), config.min_yaw_sigma**2)
    else:
        roll = pitch = 0.0
        yaw = None
        roll_var = pitch_var = 0.0
        yaw_var = math.inf
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    yaw_rate = (sr * wy + cr * wz) / max(cp, 1e-3)
    # Level: rotate body specific force by pitch then roll into the yaw-aligned horizontal frame.
    f_fwd = cp * fx + sp * sr * fy + sp * cr * fz
    f_left = cr * fy - sr * fz
    # An IMU off the centre of mass feels the centripetal acceleration -w^2 r: remove it.
    rx, ry = float(config.imu_position[0]), float(config.imu_position[1])
    f_fwd += yaw_rate * yaw_rate * rx
    f_left += yaw_rate * yaw_rate * ry
    accel_var = max(float(acov[0]), float(acov[4]), config.accel_noise_floor**2)
    # A levelling error of e rad puts g*e of gravity into the horizontal axes.
    accel_var += GRAVITY * GRAVITY * max(roll_var, pitch_var)
    gyro_var = max(float(gcov[8]), config.gyro_noise_floor**2)
    return ImuInput(
        sample.stamp,
        yaw_rate,
        (f_fwd, f_left),
        accel_var,
        gyro_var,
        roll,
        pitch,
        yaw,
        yaw_var,
        roll_var,
        pitch_var,
        (wx, wy, wz),
    )


def level_lever_arm(lever: list[float], roll: float, pitch: float) -> tuple[float, float]:
    """Horizontal (forward, left) components, m, of a base_link lever arm tilted by roll, pitch."""
    lx, ly, lz = (float(v) for v in lever)
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    return cp * lx + sp * sr * ly + sp * cr * lz, cr * ly - sr * lz


def floored_covariance(cov: np.ndarray, sigma_floor: float) -> np.ndarray:
    """``cov`` (2x2, m^2) with its smallest eigenvalue raised to ``sigma_floor``^2 if below."""
    a, b, d = cov[0, 0], cov[0, 1], cov[1, 1]
    lam_min = 0.5 * (a + d) - math.sqrt(0.25 * (a - d) ** 2 + b * b)
    floor = sigma_floor * sigma_floor
    if lam_min < floor:
        return cov + (floor - lam_min) * np.eye(2)
    return cov


@dataclass(frozen=True, slots=True)
class OdometryEstimate:
    """The estimate as nav_msgs/Odometry carries it (no ROS types).

    stamp : s. Pose of base_link in map: x, y (m), z = 0 (the water plane), roll, pitch (rad,
    from the IMU), yaw (rad). Twist in base_link: linear (vx, vy, 0) m/s, angular (wx, wy,
    yaw_rate) rad/s. Covariances (36,) row-major over (x, y, z, roll, pitch, yaw) and
    (vx, vy, vz, wx, wy, wz). velocity_map : (2,) m/s.
    """

    stamp: float
    x: float
    y: float
    roll: float
    pitch: float
    yaw: float
    body_velocity: tuple[float, float]
    body_rates: tuple[float, float, float]
    pose_covariance: np.ndarray
    twist_covariance: np.ndarray
    velocity_map: tuple[float, float]


class _Deferred:
    """IMU samples not yet predicted over (``predict_period_s``): the time integrals of their
    trapezoid-averaged yaw rate and force since the filter time, and the newest sample."""

    def __init__(self) -> None:
        self.clear()

    def clear(self) -> None:
        self.until: float | None = None
        self.newest: ImuInput | None = None
        self._dt = self._rate = self._fx = self._fy = 0.0

    def add(self, since: float, prev: ImuInput, new: ImuInput) -> None:
        """Integrate [since, new.stamp] with the mean of ``prev`` and ``new`` (as one predict)."""
        dt = new.stamp - since
        self._dt += dt
        self._rate += dt * 0.5 * (prev.yaw_rate + new.yaw_rate)
        self._fx += dt * 0.5 * (prev.force_xy[0] + new.force_xy[0])
        self._fy += dt * 0.5 * (prev.force_xy[1] + new.force_xy[1])
        self.until, self.newest = new.stamp, new

    def mean_rate(self) -> float:
        return self._rate / self._dt

    def mean_force(self) -> tuple[float, float]:
        return self._fx / self._dt, self._fy / self._dt


class Estimator:
    """The EKF with its intake rules (module docstring). Feed samples; read ``odometry()``."""

    def __init__(self, config: EkfConfig, frame: LocalFrame) -> None:
        self.config = config
        self.frame = frame
        self.counts: dict[str, int] = {}
        self.resets = 0
        self._last_now: float | None = None
        self.reset()

    def reset(self) -> None:
        """Forget everything but the configuration (a new run)."""
        c = self.config
        self._imu_guard = StampGuard("imu", c.max_future_s, c.max_age_s)
        self._gps_guard = StampGuard("gps", c.max_future_s, c.max_age_s)
        self._restart()

    def _restart(self) -> None:
        """Drop the estimate (not the stamp order): re-initialise from the next fix."""
        c = self.config
        self.ekf = PlanarEkf(c)
        self.time: float | None = None  # filter time, s
        self._gps_gate = InnovationGate(c.gps_gate_d2, c.gate_reset_s, c.gps_consistency_m)
        self._att_gate = InnovationGate(
            c.attitude_gate_d2, c.gate_reset_s, c.attitude_consistency_rad
        )
        self._imu: ImuInput | None = None
        self._deferred = _Deferred()
        self._tilt = TiltSmoother(c.tilt_smoothing_s)
        self._imu_period = 0.01  # s, running estimate of the IMU sample interval
        self._last_attitude_update = -math.inf
        self._gated_R = np.zeros((2, 2))  # m^2, noise of the last gated fix
        self._gated_yaw_var = 0.0  # rad^2, of the last gated attitude yaw
        self.last_gps_time: float | None = None  # stamp of the last fix used, s

    @property
    def initialized(self) -> bool:
        return self.ekf.initialized

    @property
    def sample_time(self) -> float | None:
        """Stamp the filter has taken samples up to, s: its time once the IMU samples still
        waiting for a prediction (``predict_period_s``) are integrated; ``odometry()``, a fix
        and an attitude update integrate them first."""
        pending = self._deferred.until
        return pending if pending is not None else self.time

    def _count(self, outcome: Outcome) -> Outcome:
        self.counts[outcome.status] = self.counts.get(outcome.status, 0) + 1
        return outcome

    def _check_gap(self, stamp: float) -> None:
        if self.initialized and stamp - self.sample_time > self.config.max_gap_s:
            self._restart()
            self.resets += 1

    def _observe_clock(self, now: float | None) -> None:
        if now is None or not now > 0.0:
            return
        if self._last_now is not None and now < self._last_now - CLOCK_JUMP_BACK_S:
            self.reset()
            self.resets += 1
        self._last_now = now

    # -- IMU -----------------------------------------------------------------------------------
    def add_imu(self, sample: ImuSample, now: float | None = None) -> Outcome:
        """Take one IMU sample; ``now`` is the receiver's clock (s) or None."""
        self._observe_clock(now)
        fault = check_imu(sample) or self._imu_guard.check(sample.stamp, now)
        if fault:
            return self._count(Outcome("invalid", f"imu: {fault}"))
        self._check_gap(sample.stamp)
        new = imu_input(sample, self.config, self._tilt)
        prev, self._imu = self._imu, new
        if prev is not None:
            gap = new.stamp - prev.stamp
            if 0.0 < gap < 0.1:
                self._imu_period += 0.05 * (gap - self._imu_period)
        if not self.initialized:
            return self._count(Outcome("waiting", "imu: waiting for the first GPS fix"))
        head = self.sample_time
        if new.stamp > head:
            if new.stamp - head > self.config.imu_timeout_s or prev is None:
                self._integrate_deferred()
                self._predict(new.stamp, new, imu_ok=False)
            elif self.config.predict_period_s > 0.0:
                self._deferred.add(head, prev, new)
                if new.stamp - self.time >= self.config.predict_period_s - 1e-9:
                    self._integrate_deferred()
            else:
                self._predict(new.stamp, new, prev=prev)
        if new.yaw is not None and new.stamp - self._last_attitude_update >= (
            self.config.attitude_period_s
        ):
            self._last_attitude_update = new.stamp
            self._integrate_deferred()
            return self._count(self._attitude_update(new))
        return self._count(USED)

    def _integrate_deferred(self) -> None:
        """Predict over the deferred IMU samples at once, with their mean yaw rate and force."""
        d = self._deferred
        if d.until is None:
            return
        until, inp, rate, force = d.until, d.newest, d.mean_rate(), d.mean_force()
        d.clear()
        self._advance(until, rate, force, inp, True)

    def _predict(
        self, until: float, inp: ImuInput, prev: ImuInput | None = None, imu_ok: bool = True
    ) -> None:
        """Advance the filter to time ``until`` (s) with ``inp`` (averaged with ``prev``)."""
        if prev is not None:
            rate = 0.5 * (inp.yaw_rate + prev.yaw_rate)
            force = (
                0.5 * (inp.force_xy[0] + prev.force_xy[0]),
                0.5 * (inp.force_xy[1] + prev.force_xy[1]),
            )
        else:
            rate, force = inp.yaw_rate, inp.force_xy
        self._advance(until, rate, force, inp, imu_ok)

    def _advance(
        self, until: float, rate: float, force: tuple[float, float], inp: ImuInput, imu_ok: bool
    ) -> None:
        """Predict to ``until`` (s) with yaw rate ``rate`` and force ``force``; noise of ``inp``."""
        dt = until - self.time
        steps = max(1, math.ceil(dt / self.config.max_predict_step_s - 1e-9))
        h = dt / steps
        accel_psd = inp.accel_var * self._imu_period
        gyro_psd = inp.gyro_var * self._imu_period
        for _ in range(steps):
            self.ekf.predict(h, rate, force, accel_psd, gyro_psd, inp.gyro_var, imu_ok)
        self.time = until

    def _attitude_update(self, inp: ImuInput) -> Outcome:
        y, H, d2 = self.ekf.attitude_innovation(inp.yaw, inp.yaw_var)
        verdict = self._att_gate.judge(inp.stamp, y, d2)
        if verdict == InnovationGate.REJECT:
            self._gated_yaw_var = inp.yaw_var
            return Outcome("gated", f"imu: attitude yaw residual {y[0]:.3f} rad, d2 {d2:.1f}")
        if verdict == InnovationGate.REANCHOR:
            self.ekf.inflate((YAW, BATT), np.array([y[0] ** 2, y[0] ** 2]))
        if not self.ekf.update(y, H, np.array([[inp.yaw_var]])):
            return Outcome("invalid", "imu: attitude update not finite, undone")
        if verdict == InnovationGate.REANCHOR:
            return Outcome("reanchored", f"imu: attitude yaw re-anchored ({y[0]:.3f} rad)")
        return USED

    # -- GPS -----------------------------------------------------------------------------------
    def add_gps(self, sample: GpsSample, now: float | None = None) -> Outcome:
        """Take one NavSatFix sample; ``now`` is the receiver's clock (s) or None."""
        self._observe_clock(now)
        fault = check_gps(sample) or self._gps_guard.check(sample.stamp, now)
        if fault:
            return self._count(Outcome("invalid", f"gps: {fault}"))
        self._check_gap(sample.stamp)
        if sample.status == NavSatStatusCode.NO_FIX:
            return self._count(Outcome("no_fix", "gps: receiver reports no fix"))
        ex, ny = self.frame.to_map(sample.latitude, sample.longitude)
        z = np.array([float(ex), float(ny)])
        R = floored_covariance(
            horizontal_covariance(sample),
            max(self.config.min_gps_sigma, STATUS_SIGMA_FLOOR[sample.status]),
        )
        imu = self._imu
        imu_fresh = imu is not None and abs(sample.stamp - imu.stamp) <= self.config.imu_timeout_s
        if not self.initialized:
            if not imu_fresh:
                return self._count(Outcome("waiting", "gps: waiting for IMU samples"))
            self._initialize(sample.stamp, z, R, imu)
            self.last_gps_time = sample.stamp
            return self._count(USED)
        self._integrate_deferred()
        lag = 0.0
        if sample.stamp > self.time:
            if imu_fresh:
                self._predict(sample.stamp, imu)
            else:
                self._predict(sample.stamp, imu, imu_ok=False)
        else:
            lag = self.time - sample.stamp
            if lag > self.config.max_gps_lag_s:
                return self._count(
                    Outcome(
                        "invalid",
                        f"gps: fix too old: {lag:.3f} s older than the filter time "
                        f"(max_gps_lag_s {self.config.max_gps_lag_s:g})",
                    )
                )
        roll, pitch = (imu.roll, imu.pitch) if imu_fresh else (0.0, 0.0)
        lever = level_lever_arm(self.config.gps_lever_arm, roll, pitch)
        y, H, S, d2 = self.ekf.antenna_innovation(z, R, lever, lag)
        conflict = self._gps_gate.offset
        verdict = self._gps_gate.judge(sample.stamp, y, d2, S)
        if verdict == InnovationGate.ACCEPT and conflict is not None:
            # The fix ends a run of gated ones. Either they were outliers or the filter has
            # drifted to meet them; it cannot tell which, so it takes this fix with the doubt
            # it reports (the run's offset): the residual moves the position, and is not read
            # as a velocity or bias error that the filter's own covariance never allowed for.
            self.ekf.widen(POSITION, np.outer(conflict, conflict))
        if verdict == InnovationGate.REJECT:
            self._gated_R = R
            return self._count(
                Outcome("gated", f"gps: fix {float(np.hypot(*y)):.2f} m off, d2 {d2:.1f}")
            )
        if verdict == InnovationGate.REANCHOR:
            self.ekf.inflate(POSITION, 2.0 * y * y)
        if not self.ekf.update(y, H, R):
            return self._count(Outcome("invalid", "gps: update not finite, undone"))
        self.last_gps_time = sample.stamp
        if verdict == InnovationGate.REANCHOR:
            return self._count(
                Outcome("reanchored", f"gps: consistent {float(np.hypot(*y)):.2f} m offset taken")
            )
        return self._count(USED)

    def _initialize(self, stamp: float, z: np.ndarray, R: np.ndarray, imu: ImuInput) -> None:
        c = self.config
        if imu.yaw is not None:
            yaw, yaw_var = imu.yaw, imu.yaw_var + c.init_attitude_bias_sigma**2
        else:
            yaw, yaw_var = 0.0, c.unknown_yaw_sigma**2
        lx, ly = level_lever_arm(c.gps_lever_arm, imu.roll, imu.pitch)
        position = z - np.array(body_to_map(yaw, lx, ly))
        j = np.array(body_to_map(yaw, -ly, lx))  # d(antenna offset)/d(yaw)
        cov = R + yaw_var * np.outer(j, j) + c.init_position_sigma**2 * np.eye(2)
        self.ekf.initialize(position, cov, yaw, yaw_var)
        if imu.yaw is not None:
            # yaw = z_att - b_att: the two are anti-correlated at the start.
            P = self.ekf.P
            P[YAW, BATT] = P[BATT, YAW] = -(c.init_attitude_bias_sigma**2)
            P[X : Y + 1, YAW] = P[YAW, X : Y + 1] = -yaw_var * j
        self.time = stamp
        self._last_attitude_update = stamp

    # -- output --------------------------------------------------------------------------------
    def odometry(self) -> OdometryEstimate | None:
        """The current estimate at the filter time, or None before initialisation."""
        if not self.initialized:
            return None
        self._integrate_deferred()
        x, P = self.ekf.x.tolist(), self.ekf.P
        yaw = x[YAW]
        c, s = math.cos(yaw), math.sin(yaw)  # rotation inline: R(yaw) and its Jacobian below
        vx, vy = x[VX], x[VY]
        vb = (c * vx + s * vy, -s * vx + c * vy)
        imu = self._imu
        roll, pitch = (imu.roll, imu.pitch) if imu is not None else (0.0, 0.0)
        rates = imu.body_rates if imu is not None else (0.0, 0.0, 0.0)
        gyro_var = imu.gyro_var if imu is not None else 1.0
        roll_var = imu.roll_var if imu is not None and imu.roll_var > 0.0 else 1.0
        pitch_var = imu.pitch_var if imu is not None and imu.pitch_var > 0.0 else 1.0
        heave = self.config.heave_sigma**2

        pose = np.zeros(36)
        pose[_POSE_TO] = P.take(_POSE_FROM)
        pose[_UNESTIMATED] = heave, roll_var, pitch_var
        self._add_conflict(pose.reshape(6, 6))

        # Twist in base_link: v_b = R(yaw)^T v, so it depends on yaw as well as on v.
        J = np.zeros((3, DIM_X))
        J.flat[_TWIST_JACOBIAN] = vb[1], c, s, -vb[0], -s, c, 1.0
        twist = np.zeros(36)
        twist[_POSE_TO] = (J @ P @ J.T).reshape(-1)
        twist[_UNESTIMATED] = heave, gyro_var, gyro_var
        return OdometryEstimate(
            stamp=float(self.time),
            x=x[X],
            y=x[Y],
            roll=roll,
            pitch=pitch,
            yaw=yaw,
            body_velocity=vb,
            body_rates=(rates[0], rates[1], x[YAW_RATE]),
            pose_covariance=pose,
            twist_covariance=twist,
            velocity_map=(vx, vy),
        )

    def _add_conflict(self, pose: np.ndarray) -> None:
        """Widen the pose covariance (6x6, in place) by the open runs of gated measurements.

        Until a run ends (the filter was right) or re-anchors (it was wrong), both are possible:
        the second moment about the estimate of "here" or "off by the run's offset, within that
        measurement's noise" is at most P + o o^T + R, which covers either outcome.
        """
        offset = self._gps_gate.offset
        if offset is not None:
            pose[0:2, 0:2] += np.outer(offset, offset) + self._gated_R
        offset = self._att_gate.offset
        if offset is not None:
            pose[5, 5] += float(offset[0]) ** 2 + self._gated_yaw_var

    @property
    def biases(self) -> dict[str, float]:
        """Estimated sensor biases: accel (m/s^2, levelled body), gyro (rad/s), attitude (rad)."""
        x = self.ekf.x
        return {
            "accel_x": float(x[6]),
            "accel_y": float(x[7]),
            "gyro": float(x[BG]),
            "attitude_yaw": float(x[BATT]),
        }
