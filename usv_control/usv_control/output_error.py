"""Output-error refinement of the hull fit on the raw sensors: RTK positions and the IMU.

Why: usv_control.identification's equation-error fit takes the odometry's body velocity as a
regressor. The EKF's velocity error (~1 cm/s RMS, correlated over seconds) then sits inside the
regressors (errors in variables) and biases the drags, most the linear ones (28 % on a plant
seed where the true velocity gives 2 %). Here nothing measured enters the model's inputs: the
model is SIMULATED from the thruster commands and compared with what the sensors measured,
positions from the GPS (white 2 cm errors for RTK fixed) and yaw and yaw rate from the IMU.

Method (multiple shooting): the log is cut into segments of ``segment`` s; each is simulated
from its own initial state (base_link x, y, yaw, u, v, r: free parameters, started from the
measurements), all segments at once (numpy over segments, explicit midpoint steps of ``step``
s). The model is identification's: the same equations at the centre of mass, the same thrust
path (saturation, ESC dead band, delay, thruster lag, gains), the same mass anchor ``M11``.
Free: M22, M33, the six drags, the four gains, the four dead bands, the centre of mass (x, y)
and the delay (continuous: the thrust is interpolated in time). ``scipy.optimize.
least_squares`` (trust region, bounds) minimises the residuals weighted by the sensors' sigmas,
started from the equation-error fit. The Jacobian is by finite differences, each segment's
initial state perturbed in all segments at once (they do not interact).

Segments: long ones see the slow drag balance but let the lake's chop (an unmodelled random
force) push the simulated track away from the measured one; short ones lose the steady states.
10 s (the manoeuvre's steps are 8-10 s long) was the best of 5, 10 and 20 s on plant seed 1
(worst drag or gain error 33, 14, 70 %, EKF run, session 8).

Status (session 8): opt-in (``identify.sh --output-error``), not the default: on tuning seeds
0-9 the gains and the delay come out well, the linear drags scatter more than the equation
error's (worst 11-87 %; README, "System identification").
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares
from scipy.signal import lfilter

from usv_common.vehicle import VehicleModel
from usv_control.identification import (
    THETA,
    FitResult,
    IdentificationData,
    _dead_band,
    effective_thrust,
    predict,
)

#: The free global parameters, in order (units: kg, kg m^2, drags as THETA, N/N, fraction of
#: the PWM swing, m, m, s).
PARAMETERS = (
    "m22", "m33", "drag_lin_surge", "drag_quad_surge", "drag_lin_sway", "drag_quad_sway",
    "drag_lin_yaw", "drag_quad_yaw", "gain_1", "gain_2", "gain_3", "gain_4",
    "dead_band_1", "dead_band_2", "dead_band_3", "dead_band_4", "com_x", "com_y", "delay",
)  # fmt: skip
_LOWER = np.array([1e-3] * 12 + [0.0] * 4 + [-0.1, -0.1, 0.0])
_UPPER = np.array([np.inf] * 12 + [0.2] * 4 + [0.1, 0.1, 0.2])
#: Typical magnitudes (least_squares' x_scale and the finite-difference steps).
_SCALE = np.array([5, 0.5, 0.5, 5, 1.5, 30, 0.15, 0.3] + [0.1] * 4 + [0.01] * 4 + [0.02] * 3)
_STATE_SCALE = np.array([0.05, 0.05, 0.02, 0.02, 0.02, 0.02])  # m, m, rad, m/s, m/s, rad/s


@dataclass(frozen=True)
class SensorSeries:
    """What the fit compares the model with.

    gps_t (K,) s, gps_xy (K, 2) m: RTK positions of base_link in a local ENU plane (any origin:
    each segment's start is free); imu_t (J,) s, yaw (J,) rad (ENU, from the IMU's
    orientation), yaw_rate (J,) rad/s (gyro z). ``sigmas``: position (m), yaw (rad), yaw rate
    (rad/s) standard deviations, the residuals' weights.
    """

    gps_t: np.ndarray
    gps_xy: np.ndarray
    imu_t: np.ndarray
    yaw: np.ndarray
    yaw_rate: np.ndarray
    sigmas: tuple[float, float, float] = (0.02, 0.01, 0.005)

    def __post_init__(self) -> None:
        if len(self.gps_t) < 10 or len(self.imu_t) < 10:
            raise ValueError("need at least 10 GPS fixes and 10 IMU samples")


class OutputErrorProblem:
    """The segments, the thrust path and the weighted residuals of one log."""

    def __init__(
        self,
        command_t: np.ndarray,
        command_forces: np.ndarray,
        sensors: SensorSeries,
        m11: float,
        nominal: VehicleModel,
        segment: float = 10.0,
        step: float = 0.02,
        imu_rate_hz: float = 10.0,
    ) -> None:
        ct = np.asarray(command_t, dtype=float)
        self.nominal, self.m11, self.h = nominal, float(m11), float(step)
        t0 = max(ct[0], sensors.gps_t[0], sensors.imu_t[0])
        t1 = min(ct[-1], sensors.gps_t[-1], sensors.imu_t[-1])
        count = int((t1 - t0) // segment)
        if count < 2:
            raise ValueError(f"the sensors and commands overlap {t1 - t0:.1f} s: too short")
        self.steps = int(round(segment / step))
        self.seg_t0 = t0 + segment * np.arange(count)
        # Thrust path on a fine grid (commands held, as the thrusters hold them).
        fine = step / 2.0
        self.tf = np.arange(t0 - 0.3, t0 + count * segment + 0.3, fine)
        idx = np.searchsorted(ct, self.tf, side="right") - 1
        cmd = np.asarray(command_forces, dtype=float)[np.clip(idx, 0, len(ct) - 1)]
        cmd[idx < 0] = 0.0
        self.cmd = np.clip(cmd, -nominal.max_reverse_thrust, nominal.max_forward_thrust)
        self.lag = math.exp(-fine / nominal.thruster_time_constant)
        self.grid = self.seg_t0[None, :] + step * np.arange(self.steps + 1)[:, None]
        self.b = np.column_stack([t.wrench_column for t in nominal.thrusters])
        self.meas = []  # (output column, segment, step index, weight, value, sigma)
        end = t0 + count * segment
        every = max(1, int(round(1.0 / (imu_rate_hz * np.median(np.diff(sensors.imu_t))))))
        g = (sensors.gps_t >= t0) & (sensors.gps_t < end)
        i = np.flatnonzero((sensors.imu_t >= t0) & (sensors.imu_t < end))[::every]
        sig_p, sig_y, sig_r = sensors.sigmas
        for column, t, value, sigma in (
            (0, sensors.gps_t[g], sensors.gps_xy[g, 0], sig_p),
            (1, sensors.gps_t[g], sensors.gps_xy[g, 1], sig_p),
            (2, sensors.imu_t[i], sensors.yaw[i], sig_y),
            (3, sensors.imu_t[i], sensors.yaw_rate[i], sig_r),
        ):
            seg = np.minimum(((t - t0) // segment).astype(int), count - 1)
            loc = (t - self.seg_t0[seg]) / step
            k = np.minimum(loc.astype(int), self.steps - 1)
            self.meas.append((column, seg, k, loc - k, value, sigma))
        self.row_segment = np.concatenate([m[1] for m in self.meas])
        self.sensors = sensors

    @property
    def segments(self) -> int:
        return len(self.seg_t0)

    def initial_states(self, odometry_t: np.ndarray, body_velocity: np.ndarray) -> np.ndarray:
        """(S, 6) segment starts: position from the GPS, yaw from the IMU, u, v, r from the
        odometry (interpolated at each segment's start)."""
        s = self.sensors
        t = self.seg_t0
        yaw = np.interp(t, s.imu_t, np.unwrap(s.yaw))
        vel = [np.interp(t, odometry_t, body_velocity[:, k]) for k in range(3)]
        xy = [np.interp(t, s.gps_t, s.gps_xy[:, k]) for k in range(2)]
        return np.column_stack([*xy, yaw, *vel])

    def _torque(self, p: np.ndarray) -> np.ndarray:
        """(Nf, 3) body wrench about the candidate centre of mass on the fine grid."""
        nom = self.nominal
        f = _dead_band(self.cmd, p[12:16], nom.max_reverse_thrust, nom.max_forward_thrust)
        f = lfilter([1.0 - self.lag], [1.0, -self.lag], f, axis=0) * p[8:12]
        b = self.b.copy()
        b[2] = b[2] - p[16] * b[1] + p[17] * b[0]
        return f @ b.T

    def simulate(self, p: np.ndarray, start: np.ndarray) -> np.ndarray:
        """(steps + 1, S, 4): base_link x, y, yaw, yaw rate of every segment under ``p``
        (PARAMETERS) from ``start`` (S, 6: base_link x, y, yaw, u, v, r)."""
        m11 = self.m11
        m22, m33, dlu, dqu, dlv, dqv, dlr, dqr = p[:8]
        cx, cy, delay = p[16], p[17], p[18]
        tau_f = self._torque(p)
        h = self.h

        def wrench(t: np.ndarray) -> np.ndarray:
            return np.stack([np.interp(t - delay, self.tf, tau_f[:, j]) for j in range(3)], -1)

        tau0, tau_mid = wrench(self.grid), wrench(self.grid[:-1] + 0.5 * h)
        x, y, psi, u0, v0, r = start.T
        xg = x + np.cos(psi) * cx - np.sin(psi) * cy  # the equations hold at the centre of mass
        yg = y + np.sin(psi) * cx + np.cos(psi) * cy
        u, v = u0 - r * cy, v0 + r * cx
        munk = m22 - m11

        def deriv(psi, u, v, r, t):
            c, s = np.cos(psi), np.sin(psi)
            du = (t[:, 0] + m22 * r * v - (dlu + dqu * np.abs(u)) * u) / m11
            dv = (t[:, 1] - m11 * r * u - (dlv + dqv * np.abs(v)) * v) / m22
            dr = (t[:, 2] - munk * u * v - (dlr + dqr * np.abs(r)) * r) / m33
            return c * u - s * v, s * u + c * v, r, du, dv, dr

        out = np.empty((self.steps + 1, len(psi), 4))
        for n in range(self.steps + 1):
            c, s = np.cos(psi), np.sin(psi)
            out[n, :, 0] = xg - (c * cx - s * cy)
            out[n, :, 1] = yg - (s * cx + c * cy)
            out[n, :, 2] = psi
            out[n, :, 3] = r
            if n == self.steps:
                break
            k1 = deriv(psi, u, v, r, tau0[n])
            q = 0.5 * h
            k2 = deriv(psi + q * k1[2], u + q * k1[3], v + q * k1[4], r + q * k1[5], tau_mid[n])
            xg, yg, psi = xg + h * k2[0], yg + h * k2[1], psi + h * k2[2]
            u, v, r = u + h * k2[3], v + h * k2[4], r + h * k2[5]
        return out

    def residuals(self, p: np.ndarray, start: np.ndarray) -> np.ndarray:
        """Weighted residuals (model - measurement) / sigma, grouped as ``row_segment``."""
        out = self.simulate(p, start)
        res = []
        for column, seg, k, w, value, sigma in self.meas:
            e = out[k, seg, column] * (1.0 - w) + out[k + 1, seg, column] * w - value
            if column == 2:
                e = np.angle(np.exp(1j * e))
            res.append(e / sigma)
        return np.concatenate(res)

    def fit(
        self, p0: np.ndarray, start: np.ndarray, max_nfev: int = 40
    ) -> tuple[np.ndarray, np.ndarray, float]:
        """Least squares from ``p0`` (PARAMETERS) and ``start`` (S, 6): (p, start, RMS of the
        weighted residuals)."""
        n, count = len(PARAMETERS), self.segments
        rows = np.arange(len(self.row_segment))

        def split(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            return z[:n], z[n:].reshape(count, 6)

        def jac(z: np.ndarray) -> np.ndarray:
            p, s = split(z)
            r0 = self.residuals(p, s)
            J = np.zeros((len(r0), len(z)))
            for j in range(n):
                dp = 1e-5 * _SCALE[j] * (10.0 if j < 12 else 1.0)
                if p[j] + dp > _UPPER[j]:
                    dp = -dp
                q = p.copy()
                q[j] += dp
                J[:, j] = (self.residuals(q, s) - r0) / dp
            for c in range(6):  # each segment's start acts on that segment only
                s2 = s.copy()
                s2[:, c] += 1e-6
                cols = n + 6 * np.arange(count) + c
                J[rows, cols[self.row_segment]] = (self.residuals(p, s2) - r0) / 1e-6
            return J

        lo = np.concatenate([_LOWER, np.full(6 * count, -np.inf)])
        hi = np.concatenate([_UPPER, np.full(6 * count, np.inf)])
        z0 = np.clip(np.concatenate([p0, start.ravel()]), lo + 1e-9, hi - 1e-9)
        sol = least_squares(
            lambda z: self.residuals(*split(z)), z0, jac=jac, bounds=(lo, hi),
            x_scale=np.concatenate([_SCALE, np.tile(_STATE_SCALE, count)]), max_nfev=max_nfev,
        )  # fmt: skip
        p, s = split(sol.x)
        return p, s, float(np.sqrt(np.mean(sol.fun**2)))


def parameters_of(theta: dict[str, float], dead_band, com_offset, delay: float) -> np.ndarray:
    """PARAMETERS from an equation-error FitResult's parts (the refinement's start)."""
    head = [theta[k] for k in PARAMETERS[:12]]
    return np.array([*head, *dead_band, *com_offset, max(delay, 0.01)], dtype=float)


def vehicle_of(p: np.ndarray, mass: float, m11: float, nominal: VehicleModel) -> VehicleModel:
    """The fitted parameters as a VehicleModel (M33 split as identification._vehicle does)."""
    iz_share = nominal.iz / (nominal.iz + nominal.added_inertia_yaw)
    drags = dict(zip(PARAMETERS[2:8], map(float, p[2:8]), strict=True))
    return dataclasses.replace(
        nominal,
        mass=mass,
        added_mass_surge=float(m11 - mass),
        added_mass_sway=float(p[0] - mass),
        iz=float(p[1] * iz_share),
        added_inertia_yaw=float(p[1] * (1.0 - iz_share)),
        **drags,
        thruster_gains=tuple(float(min(max(g, 0.2), 5.0)) for g in p[8:12]),
    )


def refine(
    data: IdentificationData,
    first: FitResult,
    sensors: SensorSeries,
    nominal: VehicleModel,
    segment: float = 10.0,
    max_nfev: int = 40,
) -> FitResult:
    """The output-error fit on ``sensors``, started from the equation-error fit ``first`` of
    the same log (``data``: commands and odometry on one grid; the odometry only starts the
    segments). Same mass anchor as ``first``."""
    veh = first.vehicle
    m11 = first.theta["m11"]
    problem = OutputErrorProblem(data.t, data.forces, sensors, m11, nominal, segment)
    p0 = parameters_of(first.theta, first.dead_band, first.com_offset, first.delay)
    start = problem.initial_states(data.t, np.column_stack([data.u, data.v, data.r]))
    p, _, residual = problem.fit(p0, start, max_nfev)
    vehicle = vehicle_of(p, veh.mass, m11, nominal)
    thrust = effective_thrust(data, nominal, float(p[18]), p[12:16])
    predicted = predict(data, vehicle, thrust)
    measured = np.column_stack([data.u, data.v, data.r])
    rms = np.sqrt(np.mean(measured**2, axis=0))
    nrmse = np.sqrt(np.mean((predicted - measured) ** 2, axis=0)) / np.maximum(rms, 1e-9)
    theta = [m11, *p[:12]]
    return FitResult(
        vehicle=vehicle,
        theta=dict(zip(THETA, map(float, theta), strict=True)),
        delay=float(p[18]),
        dead_band=tuple(float(v) for v in p[12:16]),
        com_offset=(float(p[16]), float(p[17])),
        residual=residual,
        windows=problem.segments,
        predicted=predicted,
        prediction_nrmse=tuple(float(v) for v in nrmse),  # type: ignore[arg-type]
        method="output error",
    )
