"""3-DOF hull dynamics (Fossen style) and its fixed-step RK4 integrator.

State (10 numbers): pose ``eta = (x, y, psi)`` in ``map`` (m, m, rad), body velocity
``nu = (u, v, r)`` over ground in ``base_link`` (surge m/s, sway m/s, yaw rate rad/s), and the
four actual thruster forces ``f`` (N), which follow the saturated command with a first-order lag.

Equations, with water-relative velocity ``nu_r = nu - R(psi)^T V_c`` (current ``V_c`` in map)::

    eta_dot  = R(psi) nu
    M nu_r_dot + C(nu_r) nu_r + D(nu_r) nu_r = tau_thrusters + tau_wind + delta
    nu_dot   = nu_r_dot + (r v_c, -r u_c)                    (the current's body-frame rotation)
    f_dot    = (sat(f_cmd) - f) / T_thruster

* ``M = diag(m + a_u, m + a_v, I_z + a_r)``: rigid body plus added mass (usv_common.vehicle).
* ``C`` = rigid-body and added-mass Coriolis-centripetal terms, so that a turning hull keeps its
  kinetic energy bookkeeping right and shows the Munk moment ``(a_v - a_u) u_r v_r``. Writing
  the rigid-body terms in ``nu_r`` is exact for an irrotational current constant in map
  (Fossen 2011, Property 10.1); the slow current variation's own acceleration is neglected (for
  a 0.1 m/s swing over 300 s it is below 0.02 N).
* ``D(nu_r) nu_r``: linear + quadratic drag per body axis, thesis eq. 5.1-5.2
  (``k |v| v``). It acts in base_link on the velocity relative to the WATER because hull
  resistance depends on how water meets the hull: a catamaran slides forward far more easily
  than sideways (``drag_quad_sway`` is six times ``drag_quad_surge``). The thesis writes eq. 5.1
  with map-frame velocities; the two agree when sailing along x and differ in a turn, where the
  body-frame law is the physical one.
* ``tau_thrusters = B f`` with B = ``VehicleModel.thruster_matrix`` (the allocator's matrix).
* ``tau_wind``: ``0.5 rho_air C_d A |w| w`` per body axis, ``w`` = air velocity relative to the
  hull (front area for surge, side area for sway); no wind yaw moment (the above-water profile
  is symmetric about the centre of mass).
* ``delta``: bounded Gaussian disturbance in base_link (environment.py, thesis eq. 5.1-5.2),
  plus the short waves' periodic force and yaw moment (environment.ShortWaves).
* Gusts: the wind ``w`` comes from environment.GustProcess (Gauss-Markov speed and direction),
  resampled every ``gust_sample_period``.

A plant other than the model (usv_sim.plant.Plant, e.g. ``draw_plant(seed)``): its vehicle's
mass, inertia, added mass and drag replace the model's; ``f_cmd`` passes the ESC dead band
(plant.apply_dead_band) and a delay of ``round(delay / dt)`` steps before the lag; B takes each
thruster's gain and its moment arm about the TRUE centre of mass ``r_g`` (base_link), about
which the equations above are written (drag and added mass are taken to act there too). Every
output is base_link's origin: ``p_o = p_g - R(psi) r_g``, ``nu_o = nu_g + r x (-r_g)``.

Integration: classical RK4 at a fixed step (default ``DEFAULT_DT`` = 0.01 s, one IMU sample)
with inputs held over the step. The fastest mode is the thruster lag (1/T = 10 s^-1, RK4 stable
to 0.28 s); tests show the position error against a 10x finer step is below 1e-5 m after 20 s
of manoeuvring. The derivative works on plain floats: for 10 states a scalar expression is ~10x
faster than numpy's per-call overhead, which is what gives the core its real-time factor.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from usv_common.frames import body_to_map
from usv_common.vehicle import DEFAULT_VEHICLE, VehicleModel
from usv_sim.environment import (
    AIR_DENSITY,
    BoundedGaussian,
    EnvironmentConfig,
    GustProcess,
    ShortWaves,
)
from usv_sim.plant import NOMINAL_PLANT, Plant, apply_dead_band

#: Integration step (s): 100 Hz, one IMU sample per step.
DEFAULT_DT = 0.01

#: Still water, no wind, no disturbance.
CALM = EnvironmentConfig()

#: Index of each quantity in the state vector.
X, Y, YAW, U, V, R = range(6)
THRUST = slice(6, 10)
STATE_SIZE = 10


@dataclass(frozen=True)
class HullState:
    """Hull state after a step.

    x, y, yaw: pose in map (m, m, rad in [-pi, pi)); u, v, r: body velocity over ground in
    base_link (m/s, m/s, rad/s); thrust: actual thruster forces after lag and saturation (N).
    """

    x: float
    y: float
    yaw: float
    u: float
    v: float
    r: float
    thrust: np.ndarray

    @property
    def velocity_map(self) -> np.ndarray:
        """Velocity over ground in map (east, north; m/s)."""
        return np.array(body_to_map(self.yaw, self.u, self.v))


@dataclass(frozen=True)
class Forcing:
    """External inputs held over one step: current and wind in map (m/s), disturbance in
    base_link ([N, N, N m])."""

    current: tuple[float, float] = (0.0, 0.0)
    wind: tuple[float, float] = (0.0, 0.0)
    disturbance: tuple[float, float, float] = (0.0, 0.0, 0.0)


class HullParameters:
    """The vehicle's numbers as plain floats, precomputed once for the derivative."""

    __slots__ = (
        "m11", "m22", "m33", "m_u", "m_v", "munk",
        "dlu", "dlv", "dlr", "dqu", "dqv", "dqr",
        "wind_u", "wind_v", "b", "inv_tau", "lower", "upper",
    )  # fmt: skip

    def __init__(
        self, vehicle: VehicleModel = DEFAULT_VEHICLE, com_offset: tuple[float, float] = (0.0, 0.0)
    ) -> None:
        self.m11 = vehicle.mass + vehicle.added_mass_surge
        self.m22 = vehicle.mass + vehicle.added_mass_sway
        self.m33 = vehicle.iz + vehicle.added_inertia_yaw
        # C(nu_r) nu_r = (-m22 r v_r, m11 r u_r, (a_v - a_u) u_r v_r), rigid body + added mass.
        self.munk = vehicle.added_mass_sway - vehicle.added_mass_surge
        self.dlu, self.dlv, self.dlr = (
            vehicle.drag_lin_surge, vehicle.drag_lin_sway, vehicle.drag_lin_yaw,
        )  # fmt: skip
        self.dqu, self.dqv, self.dqr = (
            vehicle.drag_quad_surge, vehicle.drag_quad_sway, vehicle.drag_quad_yaw,
        )  # fmt: skip
        q = 0.5 * AIR_DENSITY * vehicle.wind_drag_coefficient
        self.wind_u = q * vehicle.windage_area_front
        self.wind_v = q * vehicle.windage_area_side
        b = vehicle.thruster_matrix
        # Moment arms about the true centre of mass: (x - cx) Fy - (y - cy) Fx per column.
        b = np.vstack([b[0], b[1], b[2] - com_offset[0] * b[1] + com_offset[1] * b[0]])
        self.b = tuple(tuple(float(c) for c in row) for row in b)
        if vehicle.thruster_count != 4:
            raise ValueError(f"the hull has 4 thrusters, the vehicle {vehicle.thruster_count}")
        if not vehicle.thruster_time_constant > 0.0:
            raise ValueError("thruster_time_constant must be > 0 s")
        self.inv_tau = 1.0 / vehicle.thruster_time_constant
        self.lower = tuple(float(v) for v in vehicle.thrust_lower)
        self.upper = tuple(float(v) for v in vehicle.thrust_upper)

    def saturate(self, command: Sequence[float]) -> tuple[float, float, float, float]:
        """Clip each thruster command (N) to the thruster's limits."""
        lo, hi = self.lower, self.upper
        return tuple(min(max(command[i], lo[i]), hi[i]) for i in range(4))  # type: ignore[return-value]


def _derivative(
    s: Sequence[float], cmd: Sequence[float], p: HullParameters, f: Forcing
) -> list[float]:
    """State derivative on plain floats (see module docstring); ``cmd`` already saturated."""
    psi, u, v, r = s[2], s[3], s[4], s[5]
    f1, f2, f3, f4 = s[6], s[7], s[8], s[9]
    # rotation inline: R(psi) once for three vectors in the RK4 hot loop (frames.body_to_map)
    c, sn = math.cos(psi), math.sin(psi)
    # Current and wind in base_link.
    uc = c * f.current[0] + sn * f.current[1]
    vc = -sn * f.current[0] + c * f.current[1]
    ur, vr = u - uc, v - vc
    uw = c * f.wind[0] + sn * f.wind[1] - u
    vw = -sn * f.wind[0] + c * f.wind[1] - v
    b0, b1, b2 = p.b
    fx = b0[0] * f1 + b0[1] * f2 + b0[2] * f3 + b0[3] * f4
    fy = b1[0] * f1 + b1[1] * f2 + b1[2] * f3 + b1[3] * f4
    mz = b2[0] * f1 + b2[1] * f2 + b2[2] * f3 + b2[3] * f4
    fx += p.wind_u * abs(uw) * uw + f.disturbance[0]
    fy += p.wind_v * abs(vw) * vw + f.disturbance[1]
    mz += f.disturbance[2]
    dur = (fx + p.m22 * r * vr - (p.dlu + p.dqu * abs(ur)) * ur) / p.m11
    dvr = (fy - p.m11 * r * ur - (p.dlv + p.dqv * abs(vr)) * vr) / p.m22
    dr = (mz - p.munk * ur * vr - (p.dlr + p.dqr * abs(r)) * r) / p.m33
    k = p.inv_tau
    return [
        c * u - sn * v,
        sn * u + c * v,
        r,
        dur + r * vc,
        dvr - r * uc,
        dr,
        (cmd[0] - f1) * k,
        (cmd[1] - f2) * k,
        (cmd[2] - f3) * k,
        (cmd[3] - f4) * k,
    ]


def state_derivative(
    state: Sequence[float] | np.ndarray,
    thruster_command: Sequence[float] | np.ndarray,
    params: HullParameters,
    forcing: Forcing = Forcing(),
) -> np.ndarray:
    """d(state)/dt (10,) for ``state`` (10,) and thruster command (4,) N (saturated here)."""
    s = np.asarray(state, dtype=float).tolist()
    cmd = params.saturate(np.asarray(thruster_command, dtype=float).tolist())
    return np.array(_derivative(s, cmd, params, forcing))


def rk4_step(
    s: list[float], cmd: Sequence[float], p: HullParameters, f: Forcing, dt: float
) -> list[float]:
    """One classical Runge-Kutta step of ``dt`` (s) with inputs held; plain floats."""
    k1 = _derivative(s, cmd, p, f)
    h = 0.5 * dt
    k2 = _derivative([a + h * b for a, b in zip(s, k1, strict=False)], cmd, p, f)
    k3 = _derivative([a + h * b for a, b in zip(s, k2, strict=False)], cmd, p, f)
    k4 = _derivative([a + dt * b for a, b in zip(s, k3, strict=False)], cmd, p, f)
    w = dt / 6.0
    return [
        a + w * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
        for a, b1, b2, b3, b4 in zip(s, k1, k2, k3, k4, strict=False)
    ]


class HullSimulator:
    """The hull in its environment, advanced by fixed steps of ``dt`` seconds.

    ``seed`` seeds the disturbance, gusts and wave phases (numpy Generators, one stream each);
    the same seed and commands give the same run, bit for bit. Thruster commands are clipped to
    the vehicle's limits (saturation) and reach the water through the first-order thruster lag.
    ``plant`` (default: the model itself) is the true hull; when given, its vehicle replaces
    ``vehicle``. Pose, velocity and acceleration are base_link's origin's.
    """

    def __init__(
        self,
        vehicle: VehicleModel = DEFAULT_VEHICLE,
        environment: EnvironmentConfig = CALM,
        dt: float = DEFAULT_DT,
        seed: int = 0,
        x: float = 0.0,
        y: float = 0.0,
        yaw: float = 0.0,
        plant: Plant | None = None,
    ) -> None:
        if not (math.isfinite(dt) and 0.0 < dt <= 0.05):
            raise ValueError(f"dt must be in (0, 0.05] s, got {dt}")
        for name, value in (("x", x), ("y", y), ("yaw", yaw)):
            if not math.isfinite(value):
                raise ValueError(f"start {name} must be finite, got {value}")
        hold = environment.disturbance_period / dt
        if abs(hold - round(hold)) > 1e-6 or round(hold) < 1:
            raise ValueError(
                f"disturbance_period {environment.disturbance_period} s must be a multiple of "
                f"dt {dt} s"
            )
        gust_hold = environment.gust_sample_period / dt
        if environment.has_gusts and (abs(gust_hold - round(gust_hold)) > 1e-6 or gust_hold < 1):
            raise ValueError(
                f"gust_sample_period {environment.gust_sample_period} s must be a multiple of "
                f"dt {dt} s"
            )
        if plant is None:
            plant = NOMINAL_PLANT if vehicle is DEFAULT_VEHICLE else Plant(vehicle)
        self.plant = plant
        self.vehicle = vehicle = plant.vehicle
        self.environment = environment
        self.dt = float(dt)
        self.params = HullParameters(vehicle, plant.com_offset)
        self._hold_steps = int(round(hold))
        self._disturbance_source = BoundedGaussian(
            environment.disturbance_std,
            environment.disturbance_bound,
            np.random.default_rng(np.random.SeedSequence(seed)),
        )
        # Own streams for gusts and waves: switching them on leaves the disturbance alone.
        self._gusts = (
            GustProcess(environment, np.random.default_rng(np.random.SeedSequence([seed, 1])))
            if environment.has_gusts
            else None
        )
        self._gust_steps = max(1, int(round(gust_hold)))
        self._waves = (
            ShortWaves(environment, np.random.default_rng(np.random.SeedSequence([seed, 2])))
            if environment.has_waves
            else None
        )
        self._dead_band = plant.dead_band if any(plant.dead_band) else None
        self._limits = (
            tuple(-float(v) for v in vehicle.thrust_lower),
            tuple(float(v) for v in vehicle.thrust_upper),
        )
        self._delay_steps = int(round(plant.delay / dt))
        self._pipeline: deque[tuple[float, ...]] = deque([(0.0, 0.0, 0.0, 0.0)] * self._delay_steps)
        self._com = (float(plant.com_offset[0]), float(plant.com_offset[1]))
        cx, cy = self._com
        ox, oy = body_to_map(yaw, cx, cy)
        gx, gy = x + ox, y + oy  # centre of mass in map
        self._s = [float(gx), float(gy), float(yaw), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        self._steps = 0
        self._disturbance = (0.0, 0.0, 0.0)
        self._wind = self._gusts.wind() if self._gusts else environment.wind_velocity
        self._waves_now = (0.0, 0.0, 0.0)
        self._last_cmd: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)
        self._has_disturbance = any(v > 0.0 for v in environment.disturbance_std)
        self._steady_current = not any(environment.current_variation) and not (
            self._gusts or self._waves
        )
        self._current = environment.current_at(0.0)
        self._forcing: Forcing | None = None

    @property
    def time(self) -> float:
        """Sim time (s) since the start."""
        return self._steps * self.dt

    @property
    def steps(self) -> int:
        """Number of steps taken."""
        return self._steps

    @property
    def disturbance(self) -> np.ndarray:
        """Disturbance (surge N, sway N, yaw N m, base_link) applied during the last step."""
        return np.array(self._disturbance)

    @property
    def wind(self) -> tuple[float, float]:
        """Wind (east, north) m/s in map during the last step (gusts included)."""
        return self._wind

    @property
    def state(self) -> HullState:
        """base_link's state (its origin: the model's centre of mass)."""
        s = self._s
        yaw = (s[2] + math.pi) % (2.0 * math.pi) - math.pi
        cx, cy = self._com
        if cx == 0.0 and cy == 0.0:
            return HullState(s[0], s[1], yaw, s[3], s[4], s[5], np.array(s[6:10]))
        ox, oy = body_to_map(s[2], cx, cy)  # base_link -> centre of mass, in map
        r = s[5]
        return HullState(
            s[0] - ox,
            s[1] - oy,
            yaw,
            s[3] + r * cy,
            s[4] - r * cx,
            r,
            np.array(s[6:10]),
        )

    @property
    def state_vector(self) -> np.ndarray:
        """The full state (10,) at the true centre of mass (yaw not wrapped)."""
        return np.array(self._s)

    def forcing(self) -> Forcing:
        """The external inputs of the step about to be taken."""
        if self._steady_current:  # reused: one object per disturbance draw, not per step
            f = self._forcing
            if f is None or f.disturbance is not self._disturbance:
                f = self._forcing = Forcing(self._current, self._wind, self._disturbance)
            return f
        d, w = self._disturbance, self._waves_now
        return Forcing(
            self.environment.current_at(self.time),
            self._wind,
            (d[0] + w[0], d[1] + w[1], d[2] + w[2]),
        )

    def step(self, thruster_command: Sequence[float] | np.ndarray) -> HullState:
        """Advance one step with ``thruster_command`` (4,) N; return the new state.

        Raises ValueError on a command that is not 4 finite numbers (the node filters bad
        commands before they get here).
        """
        cmd = (
            thruster_command.tolist()
            if isinstance(thruster_command, np.ndarray)
            else list(thruster_command)
        )
        if len(cmd) != 4 or not all(math.isfinite(c) for c in cmd):
            raise ValueError(f"thruster_command must be 4 finite forces (N), got {cmd!r}")
        if self._has_disturbance and self._steps % self._hold_steps == 0:
            self._disturbance = tuple(self._disturbance_source.sample().tolist())
        if self._gusts is not None and self._steps % self._gust_steps == 0:
            self._wind = self._gusts.sample(self._gust_steps * self.dt)
        if self._waves is not None:
            self._waves_now = self._waves.body_force(self.time, self._s[2])
        applied = self.params.saturate(cmd)
        if self._dead_band is not None:
            lower, upper = self._limits
            applied = tuple(
                apply_dead_band(f, d, upper[i] if f > 0.0 else lower[i])
                for i, (f, d) in enumerate(zip(applied, self._dead_band, strict=True))
            )
        if self._delay_steps:
            self._pipeline.append(applied)
            applied = self._pipeline.popleft()
        self._last_cmd = applied
        self._s = rk4_step(self._s, self._last_cmd, self.params, self.forcing(), self.dt)
        self._steps += 1
        return self.state

    def body_acceleration(self) -> tuple[float, float, float]:
        """Acceleration of base_link's origin now, in base_link: (a_x, a_y) m/s^2 and r_dot
        rad/s^2, with the last step's command and forcing (what an IMU at the origin feels).

        a = nu_dot + omega x nu: (u_dot - r v, v_dot + r u).
        """
        d = _derivative(self._s, self._last_cmd, self.params, self.forcing())
        u, v, r = self._s[3], self._s[4], self._s[5]
        ax, ay, dr = d[3] - r * v, d[4] + r * u, d[5]
        cx, cy = self._com
        # Rigid-body lever arm from the centre of mass to the origin (-r_g).
        return ax + dr * cy + r * r * cx, ay - dr * cx + r * r * cy, dr


def steady_surge_speed(force: float, vehicle: VehicleModel = DEFAULT_VEHICLE) -> float:
    """Speed (m/s) at which surge drag ``d_l u + d_q |u| u`` balances ``force`` (N) in still
    water and still air (``d_q`` includes the air drag on the front windage area)."""
    dl = vehicle.drag_lin_surge
    dq = vehicle.drag_quad_surge + HullParameters(vehicle).wind_u
    sign = 1.0 if force >= 0.0 else -1.0
    return sign * (-dl + math.sqrt(dl * dl + 4.0 * dq * abs(force))) / (2.0 * dq)
