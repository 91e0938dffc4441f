"""System identification of the hull from one log: masses, drag and thruster gains.

Pure numpy/scipy. Input: commanded thruster forces (N, usv_common.vehicle order) and the body
velocity over ground ``(u, v, r)`` in base_link (m/s, m/s, rad/s) from odometry, on their own
time stamps (``IdentificationData.from_series`` resamples both onto one grid). Ground truth is
never needed. The water and the air are taken as still (identify on a calm day).

Model (the controller's, usv_control.controller / usv_sim.dynamics)::

    M11 du/dt - M22 r v + d_lu u + d_qu |u| u             = sum_i B_0i k_i F_i
    M22 dv/dt + M11 r u + d_lv v + d_qv |v| v             = sum_i B_1i k_i F_i
    M33 dr/dt + (M22 - M11) u v + d_lr r + d_qr |r| r     = sum_i B_2i k_i F_i

``F_i`` is thruster i's thrust before its gain ``k_i``: the command, saturated, through an ESC
dead band ``d_i`` (fraction of the PWM swing, the propeller law of usv_sim.plant), delayed by
``delay`` and lagged by the thruster time constant of the model. B is the model's geometric
thruster matrix (the gains are what is fitted).

Method: equation error in INTEGRAL form. Over each window [t, t + W] the equations integrate
to ``M (nu(t + W) - nu(t)) + int(C + D) = B K int F``, which is linear in
theta = (M11, M22, M33, d_lu, d_qu, d_lv, d_qv, d_lr, d_qr, k_1..k_4) and needs no derivative
of noisy velocities. The three axes' rows (each scaled by its thrust term's RMS) are solved by
bounded linear least squares (every parameter >= 0). The delay (grid), the dead bands and the
centre of mass (x, y in base_link: the equations hold there, the odometry measures base_link's
origin, and it moves the thrusters' moment arms) are the outer, nonlinear parameters (bounded
Powell minimisation): for each candidate the inner problem is solved and the smallest
residual wins.

Scale: every term scales with theta, so motion alone fixes theta only up to a factor (a boat
twice as heavy with thrusters twice as strong moves the same). One absolute is needed: the
rigid-body mass (weigh the boat) sets ``M11 = mass + a_u`` with the model's surge added mass,
which for a slender catamaran is ~5 % of M (its uncertainty moves every fitted value by about
2 %).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import lsq_linear, minimize
from scipy.signal import lfilter

from usv_common.vehicle import DEFAULT_VEHICLE, VehicleModel

#: Names of theta, in order (units: kg, kg, kg m^2, N/(m/s), N/(m/s)^2, N/(m/s), N/(m/s)^2,
#: N m/(rad/s), N m/(rad/s)^2, N/N x 4).
THETA = (
    "m11", "m22", "m33", "drag_lin_surge", "drag_quad_surge", "drag_lin_sway",
    "drag_quad_sway", "drag_lin_yaw", "drag_quad_yaw", "gain_1", "gain_2", "gain_3", "gain_4",
)  # fmt: skip
DRAG_NAMES = THETA[3:9]


class IdentificationError(ValueError):
    """The data cannot identify the model (too short, no excitation, not finite)."""


@dataclass(frozen=True)
class IdentificationData:
    """Uniformly sampled series: t (N,) s; u, v, r (N,) body velocity; forces (N, 4) N."""

    t: np.ndarray
    u: np.ndarray
    v: np.ndarray
    r: np.ndarray
    forces: np.ndarray

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0])

    @classmethod
    def from_series(
        cls,
        command_t: np.ndarray,
        command_forces: np.ndarray,
        velocity_t: np.ndarray,
        velocity: np.ndarray,
        dt: float = 0.01,
    ) -> IdentificationData:
        """Resample onto a grid of ``dt`` s over the span both series cover: commands held
        (zero-order, as the thrusters hold them), velocities (N, 3) interpolated linearly."""
        ct = np.asarray(command_t, dtype=float)
        cf = np.asarray(command_forces, dtype=float).reshape(len(ct), -1)
        vt = np.asarray(velocity_t, dtype=float)
        vel = np.asarray(velocity, dtype=float).reshape(len(vt), 3)
        if len(ct) < 2 or len(vt) < 2:
            raise IdentificationError("need at least two thruster commands and two velocities")
        if cf.shape[1] != 4:
            raise IdentificationError(f"need 4 thruster forces per command, got {cf.shape[1]}")
        for name, arr in (("command times", ct), ("velocity times", vt)):
            if not np.all(np.isfinite(arr)) or np.any(np.diff(arr) < 0):
                raise IdentificationError(f"{name} must be finite and sorted")
        good = np.all(np.isfinite(vel), axis=1)
        vt, vel = vt[good], vel[good]
        cf = np.where(np.isfinite(cf), cf, 0.0)
        t0, t1 = max(ct[0], vt[0]), min(ct[-1], vt[-1])
        if not t1 - t0 > 10.0:
            raise IdentificationError(
                f"commands and velocities overlap for {max(t1 - t0, 0.0):.1f} s; need > 10 s"
            )
        t = np.arange(t0, t1, dt)
        idx = np.clip(np.searchsorted(ct, t, side="right") - 1, 0, len(ct) - 1)
        u, v, r = (np.interp(t, vt, vel[:, k]) for k in range(3))
        return cls(t, u, v, r, cf[idx])


@dataclass(frozen=True)
class FitResult:
    """What identify() found: the fitted vehicle, the outer parameters and fit quality."""

    vehicle: VehicleModel
    theta: dict[str, float]
    delay: float  # s
    dead_band: tuple[float, ...]  # fraction of the PWM swing per thruster
    com_offset: tuple[float, float]  # m, centre of mass in base_link
    residual: float  # weighted RMS of the equation error (dimensionless, per row)
    windows: int
    predicted: np.ndarray  # (N, 3) u, v, r of the fitted model, restarted every segment
    prediction_nrmse: tuple[float, float, float]  # per axis, RMS error / RMS of the signal
    #: "equation error" (this module, on the odometry) or "output error" (usv_control.
    #: output_error, on the GPS and IMU; residual and windows are then its own: the RMS of the
    #: sigma-weighted residuals and the count of segments)
    method: str = "equation error"

    def to_dict(self) -> dict:
        veh = self.vehicle
        names = (
            "mass", "iz", "added_mass_surge", "added_mass_sway", "added_inertia_yaw",
            *DRAG_NAMES,
        )  # fmt: skip
        return {
            "vehicle": {n: float(getattr(veh, n)) for n in names},
            "thruster_gains": [float(g) for g in veh.thruster_gains],
            "delay_s": self.delay,
            "dead_band_fraction_of_full_pwm": list(self.dead_band),
            "com_offset_m": list(self.com_offset),
            "theta": self.theta,
            "residual": self.residual,
            "windows": self.windows,
            "prediction_nrmse_u_v_r": list(self.prediction_nrmse),
            "method": self.method,
        }


def _dead_band(forces: np.ndarray, d: np.ndarray, lower: float, upper: float) -> np.ndarray:
    """Vectorised usv_sim.plant.apply_dead_band (same law; packages stay independent)."""
    limit = np.where(forces > 0.0, upper, lower)
    s = np.sqrt(np.minimum(np.abs(forces) / limit, 1.0))
    d = np.broadcast_to(d, forces.shape)
    out = limit * (np.maximum(s - d, 0.0) / (1.0 - d)) ** 2
    return np.sign(forces) * out


def effective_thrust(
    data: IdentificationData, vehicle: VehicleModel, delay: float, dead_band: np.ndarray
) -> np.ndarray:
    """F (N, 4): thrust before the gains, for a candidate delay (s) and dead bands."""
    f = np.clip(data.forces, -vehicle.max_reverse_thrust, vehicle.max_forward_thrust)
    if np.any(dead_band > 0.0):
        f = _dead_band(f, dead_band, vehicle.max_reverse_thrust, vehicle.max_forward_thrust)
    n = int(round(delay / data.dt))
    if n > 0:
        f = np.vstack([np.zeros((n, 4)), f[:-n]])
    a = math.exp(-data.dt / vehicle.thruster_time_constant)
    # The lag's exact discretisation for a command held over each step (zero-order hold): the
    # thrust at t_n is a y_(n-1) + (1 - a) f_(n-1). With f_n in place of f_(n-1) the thrust
    # led the hull by one step and the fitted delay came out one step (10 ms) late.
    return lfilter([0.0, 1.0 - a], [1.0, -a], f, axis=0)


def _cumtrapz(x: np.ndarray, dt: float) -> np.ndarray:
    out = np.zeros_like(x)
    out[1:] = np.cumsum(0.5 * (x[1:] + x[:-1]) * dt, axis=0)
    return out


class _Regression:
    """The window integrals for one candidate centre of mass ``com`` (x, y m in base_link):
    the equations hold at the centre of mass, the odometry measures base_link's origin."""

    def __init__(
        self,
        data: IdentificationData,
        vehicle: VehicleModel,
        window: float,
        stride: float,
        com: tuple[float, float] = (0.0, 0.0),
    ):
        dt = data.dt
        w = int(round(window / dt))
        step = max(1, int(round(stride / dt)))
        if w < 2 or w >= len(data.t):
            raise IdentificationError(f"window {window} s does not fit {len(data.t) * dt:.1f} s")
        self.start = np.arange(0, len(data.t) - w, step)
        self.end = self.start + w
        cx, cy = com
        r = data.r
        u, v = data.u - r * cy, data.v + r * cx  # velocity of the centre of mass
        signals = np.column_stack(
            [r * v, r * u, u * v, u, np.abs(u) * u, v, np.abs(v) * v, r, np.abs(r) * r]
        )
        cum = _cumtrapz(signals, dt)
        self.integrals = cum[self.end] - cum[self.start]
        self.delta = np.column_stack([x[self.end] - x[self.start] for x in (u, v, r)])
        self.dt = dt
        b = np.column_stack([t.wrench_column for t in vehicle.thrusters])  # geometry only
        b[2] = b[2] - cx * b[1] + cy * b[0]  # moment arms about the centre of mass
        self.b = b

    def design(self, thrust: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
        """Rows (3 K, 13) of the homogeneous system A theta = 0, and each axis' thrust term."""
        cum = _cumtrapz(thrust, self.dt)
        tf = cum[self.end] - cum[self.start]  # (K, 4)
        i = self.integrals
        k = len(self.start)
        z = np.zeros(k)
        rv, ru, uv, iu, iuu, iv, ivv, ir, irr = i.T
        du, dv, dr = self.delta.T
        surge = np.column_stack(
            [du, -rv, z, iu, iuu, z, z, z, z, *(-self.b[0, j] * tf[:, j] for j in range(4))]
        )
        sway = np.column_stack(
            [ru, dv, z, z, z, iv, ivv, z, z, *(-self.b[1, j] * tf[:, j] for j in range(4))]
        )
        yaw = np.column_stack(
            [-uv, uv, dr, z, z, z, z, ir, irr, *(-self.b[2, j] * tf[:, j] for j in range(4))]
        )
        return np.vstack([surge, sway, yaw]), [tf @ self.b[a] for a in range(3)]


def _solve(reg: _Regression, thrust: np.ndarray, m11: float) -> tuple[np.ndarray, float]:
    a, thrust_terms = reg.design(thrust)
    k = len(reg.start)
    scale = np.concatenate(
        [np.full(k, 1.0 / max(float(np.sqrt(np.mean(tt**2))), 1e-9)) for tt in thrust_terms]
    )
    a = a * scale[:, None]
    rhs = -a[:, 0] * m11
    sol = lsq_linear(a[:, 1:], rhs, bounds=(0.0, np.inf), method="bvls")
    theta = np.concatenate([[m11], sol.x])
    resid = a @ theta
    return theta, float(np.sqrt(np.mean(resid**2)))


def identify(
    data: IdentificationData,
    mass: float | None = None,
    nominal: VehicleModel = DEFAULT_VEHICLE,
    window: float = 1.0,
    stride: float = 0.1,
    max_delay: float = 0.15,
    fit_dead_band: bool = True,
    max_com_offset: float = 0.1,
) -> FitResult:
    """Fit theta (module docstring) to ``data``. ``mass`` (kg): the weighed rigid-body mass
    (default the model's), which fixes the scale."""
    m = nominal.mass if mass is None else float(mass)
    if not (math.isfinite(m) and m > 0.0):
        raise IdentificationError(f"mass must be > 0 kg, got {mass}")
    excitation = [float(np.std(x)) for x in (data.u, data.v, data.r)]
    if min(excitation[0], excitation[1]) < 0.01 or excitation[2] < 0.02:
        raise IdentificationError(
            "the log does not excite every axis (std of u, v, r = "
            + ", ".join(f"{e:.3f}" for e in excitation)
            + "): run the identification manoeuvre (scripts/mission.sh --identify)"
        )
    m11 = m + nominal.added_mass_surge
    delays = np.arange(0.0, max_delay + 1e-9, max(data.dt, 0.01))
    cache: dict[tuple[float, float], _Regression] = {}

    def regression(com: tuple[float, float]) -> _Regression:
        key = (round(com[0], 4), round(com[1], 4))
        if key not in cache:
            if len(cache) > 64:
                cache.clear()
            cache[key] = _Regression(data, nominal, window, stride, key)
        return cache[key]

    def cost(delay: float, x: np.ndarray) -> float:
        thrust = effective_thrust(data, nominal, delay, x[2:])
        return _solve(regression((x[0], x[1])), thrust, m11)[1]

    # Outer parameters x = (com x, com y, dead band x 4): delay on a grid, the rest by Powell.
    x = np.zeros(6)
    delay = min(delays, key=lambda d: cost(d, x))
    bounds = [(-max_com_offset, max_com_offset)] * 2 + [(0.0, 0.15 if fit_dead_band else 0.0)] * 4
    res = minimize(
        lambda y: cost(delay, y), np.array([0.0, 0.0, 0.02, 0.02, 0.02, 0.02]) * fit_dead_band,
        method="Powell", bounds=bounds, options={"xtol": 1e-3, "ftol": 1e-7, "maxfev": 600},
    )  # fmt: skip
    x = np.array([min(max(v, lo), hi) for v, (lo, hi) in zip(res.x, bounds, strict=True)])
    delay = min(delays, key=lambda d: cost(d, x))
    d = x[2:]
    reg = regression((x[0], x[1]))
    thrust = effective_thrust(data, nominal, delay, d)
    theta, residual = _solve(reg, thrust, m11)
    vehicle = _vehicle(theta, m, nominal)
    predicted = predict(data, vehicle, thrust)
    measured = np.column_stack([data.u, data.v, data.r])
    nrmse = tuple(
        float(
            np.sqrt(np.mean((predicted[:, k] - measured[:, k]) ** 2))
            / max(np.sqrt(np.mean(measured[:, k] ** 2)), 1e-9)
        )
        for k in range(3)
    )
    return FitResult(
        vehicle=vehicle,
        theta=dict(zip(THETA, map(float, theta), strict=True)),
        delay=float(delay),
        dead_band=tuple(float(v) for v in d),
        com_offset=(float(x[0]), float(x[1])),
        residual=residual,
        windows=len(reg.start),
        predicted=predicted,
        prediction_nrmse=nrmse,  # type: ignore[arg-type]
    )


def _vehicle(theta: np.ndarray, mass: float, nominal: VehicleModel) -> VehicleModel:
    """theta as a VehicleModel: M11 = mass + a_u (anchor); M22 - mass is the sway added mass;
    M33 is split between Iz and the added yaw inertia in the model's proportion (only the sum
    acts)."""
    m11, m22, m33 = theta[:3]
    iz_share = nominal.iz / (nominal.iz + nominal.added_inertia_yaw)
    return dataclasses.replace(
        nominal,
        mass=mass,
        added_mass_surge=float(m11 - mass),
        added_mass_sway=float(m22 - mass),
        iz=float(m33 * iz_share),
        added_inertia_yaw=float(m33 * (1.0 - iz_share)),
        **{n: float(x) for n, x in zip(DRAG_NAMES, theta[3:9], strict=True)},
        thruster_gains=tuple(float(max(g, 0.2)) for g in theta[9:13]),
    )


def predict(
    data: IdentificationData, vehicle: VehicleModel, thrust: np.ndarray, segment: float = 10.0
) -> np.ndarray:
    """(N, 3) body velocity of ``vehicle`` driven by ``thrust`` (N, 4: before the gains),
    integrated (semi-implicit Euler on the data's grid) from the MEASURED state at the start of
    every ``segment`` s: what the fit predicts, for the measured-vs-predicted plot."""
    m11 = vehicle.mass + vehicle.added_mass_surge
    m22 = vehicle.mass + vehicle.added_mass_sway
    m33 = vehicle.iz + vehicle.added_inertia_yaw
    tau = thrust @ vehicle.thruster_matrix.T  # gains included
    dt = data.dt
    every = max(1, int(round(segment / dt)))
    out = np.empty((len(data.t), 3))
    u = v = r = 0.0
    veh = vehicle
    for n in range(len(data.t)):
        if n % every == 0:
            u, v, r = float(data.u[n]), float(data.v[n]), float(data.r[n])
        out[n] = (u, v, r)
        fx, fy, mz = tau[n]
        du = (fx + m22 * r * v - (veh.drag_lin_surge + veh.drag_quad_surge * abs(u)) * u) / m11
        dv = (fy - m11 * r * u - (veh.drag_lin_sway + veh.drag_quad_sway * abs(v)) * v) / m22
        dr = (mz - (m22 - m11) * u * v - (veh.drag_lin_yaw + veh.drag_quad_yaw * abs(r)) * r) / m33
        u, v, r = u + dt * du, v + dt * dv, r + dt * dr
    return out
