"""Velocity and yaw tracking of the vector field (thesis eq. 3.9-3.10) for the fully actuated hull.

    [u_x, u_y] = R_psi^-1 (M dPsi/dt + k_p e_v + k_i int e_v + k_d de_v/dt)          (3.9)
    tau_z      = I d2psi_d/dt2 + k_ppsi e_psi + k_ipsi int e_psi + k_dpsi de_psi/dt     (3.10)

with e_v = Psi - v (map) and e_psi = wrap(psi_d - psi). Choices made here:

* M and I are the rigid-body mass and yaw inertia plus added mass (usv_common.vehicle), M per
  body axis (surge, sway): the feedforward is M_b (R_psi^-1 dPsi/dt).
* dPsi/dt and dpsi_d/dt come analytically from the field (vector_field). d2psi_d/dt2 is the
  derivative of the analytic dpsi_d/dt through a first-order filter (time constant
  ``feedforward_filter``) and bounded, so a step in the desired yaw rate (a corner) gives a
  bounded torque pulse, never a raw numeric second derivative.
* de_psi/dt = dpsi_d/dt - r (both known, no differencing); de_v/dt = dPsi/dt - dv/dt with dv/dt
  a filtered derivative of the measured velocity (only used when k_d > 0).
* Optional hull-drag feedforward (``drag_feedforward`` fraction of the model's drag at the
  desired velocity, still water assumed); 0 reproduces the thesis' controller.
* Anti-windup: each integral is clamped so that its term never exceeds a force (torque) bound,
  and integration pauses while the demanded wrench saturates the thrusters.
"""

from __future__ import annotations

import math

import numpy as np

from usv_common.frames import map_to_body, wrap_angle
from usv_common.vehicle import DEFAULT_VEHICLE, VehicleModel
from usv_control.gains import FollowerGains
from usv_control.vector_field import FieldSample


class VelocityTracker:
    """Stateful eq. 3.9-3.10: field sample + measured state -> body wrench [Fx N, Fy N, Mz N m]."""

    def __init__(self, gains: FollowerGains, vehicle: VehicleModel = DEFAULT_VEHICLE) -> None:
        self.gains = gains
        self.mass_surge = vehicle.mass + vehicle.added_mass_surge
        self.mass_sway = vehicle.mass + vehicle.added_mass_sway
        self.inertia = vehicle.iz + vehicle.added_inertia_yaw
        self.vehicle = vehicle
        # Largest yaw acceleration the thrusters could give: bounds the filtered feedforward.
        self.max_yaw_accel = (
            vehicle.yaw_lever * (2 * vehicle.max_forward_thrust + 2 * vehicle.max_reverse_thrust)
        ) / self.inertia
        self.reset()

    def reset(self) -> None:
        """Forget integrals and filter states (new path, stop, clock jump)."""
        self.integral_v = np.zeros(2)
        self.integral_psi = 0.0
        self.restart_filters()

    def restart_filters(self) -> None:
        self._prev_yaw_rate_d: float | None = None
        self._yaw_accel_d = 0.0
        self._prev_velocity: np.ndarray | None = None
        self._accel = np.zeros(2)

    def _hull_drag(self, u: float, v: float, r: float) -> tuple[float, float, float]:
        veh = self.vehicle
        return (
            veh.drag_quad_surge * abs(u) * u + veh.drag_lin_surge * u,
            veh.drag_quad_sway * abs(v) * v + veh.drag_lin_sway * v,
            veh.drag_quad_yaw * abs(r) * r + veh.drag_lin_yaw * r,
        )

    def step(
        self,
        dt: float,
        field: FieldSample,
        yaw: float,
        velocity: np.ndarray,
        yaw_rate: float,
        integrate: bool = True,
    ) -> tuple[np.ndarray, float]:
        """One control step.

        Parameters
        ----------
        dt : s since the previous step (0 = no integration or differentiation this step).
        field : desired velocity, its rate, desired yaw and yaw rate (map).
        yaw : measured yaw psi (rad, map); velocity (2,) m/s map; yaw_rate r rad/s.
        integrate : False while the thrusters saturate (anti-windup).

        Returns
        -------
        (wrench (3,) in base_link [Fx N, Fy N, Mz N m], yaw error wrap(psi_d - psi) rad)
        """
        g = self.gains
        e_v = field.velocity - velocity
        e_psi = float(wrap_angle(field.yaw - yaw))
        # Filtered derivatives (first-order "dirty" derivative, time constant tau).
        tau = g.feedforward_filter
        if dt > 0.0 and self._prev_yaw_rate_d is not None:
            raw = (field.yaw_rate - self._prev_yaw_rate_d) / dt
            self._yaw_accel_d += (raw - self._yaw_accel_d) * dt / (tau + dt)
            self._yaw_accel_d = min(max(self._yaw_accel_d, -self.max_yaw_accel), self.max_yaw_accel)
        self._prev_yaw_rate_d = field.yaw_rate
        if g.k_d > 0.0:
            if dt > 0.0 and self._prev_velocity is not None:
                raw_a = (velocity - self._prev_velocity) / dt
                self._accel += (raw_a - self._accel) * dt / (tau + dt)
            self._prev_velocity = velocity.copy()
        if integrate and dt > 0.0:
            if g.k_i > 0.0:
                self.integral_v += e_v * dt
                bound = g.integral_force_limit / g.k_i
                n = math.hypot(self.integral_v[0], self.integral_v[1])
                if n > bound:
                    self.integral_v *= bound / n
            if g.k_i_psi > 0.0:
                bound = g.integral_torque_limit / g.k_i_psi
                self.integral_psi = min(max(self.integral_psi + e_psi * dt, -bound), bound)
        feedback = g.k_p * e_v + g.k_i * self.integral_v
        if g.k_d > 0.0:
            feedback = feedback + g.k_d * (field.rate - self._accel)
        fb_x, fb_y = map_to_body(yaw, feedback[0], feedback[1])
        a_x, a_y = map_to_body(yaw, field.rate[0], field.rate[1])
        fx = self.mass_surge * a_x + fb_x
        fy = self.mass_sway * a_y + fb_y
        tz = (
            self.inertia * self._yaw_accel_d
            + g.k_p_psi * e_psi
            + g.k_i_psi * self.integral_psi
            + g.k_d_psi * (field.yaw_rate - yaw_rate)
        )
        if g.drag_feedforward > 0.0:
            vx_d, vy_d = map_to_body(yaw, field.velocity[0], field.velocity[1])
            dx, dy, dz = self._hull_drag(vx_d, vy_d, field.yaw_rate)
            fx += g.drag_feedforward * dx
            fy += g.drag_feedforward * dy
            tz += g.drag_feedforward * dz
        return np.array([fx, fy, tz]), e_psi
