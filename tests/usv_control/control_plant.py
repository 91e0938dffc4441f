"""Test plant for the control tests: a 3-DOF hull with added mass, quadratic + linear drag,
first-order thruster lag and saturation, and an optional constant map-frame disturbance force.

Kept independent of usv_sim on purpose (the control cores are tested on their own); it uses the
same vehicle facts (usv_common.vehicle) and the same thruster matrix.
"""

from __future__ import annotations

import math

import numpy as np

from usv_common.vehicle import DEFAULT_VEHICLE, VehicleModel


class HullPlant:
    """Body frame: M nu' + C(nu) nu + D(nu) nu = B f + R^T F_map (semi-implicit Euler)."""

    def __init__(
        self,
        vehicle: VehicleModel = DEFAULT_VEHICLE,
        dt: float = 0.01,
        x: float = 0.0,
        y: float = 0.0,
        yaw: float = 0.0,
        disturbance_map: tuple[float, float] = (0.0, 0.0),
    ) -> None:
        self.vehicle = vehicle
        self.dt = dt
        self.pose = np.array([x, y, yaw], dtype=float)
        self.nu = np.zeros(3)  # u, v, r (base_link)
        self.thrust = np.zeros(vehicle.thruster_count)
        self.disturbance_map = np.asarray(disturbance_map, dtype=float)
        self.time = 0.0
        self._b = vehicle.thruster_matrix

    @property
    def velocity_map(self) -> np.ndarray:
        c, s = math.cos(self.pose[2]), math.sin(self.pose[2])
        u, v = self.nu[0], self.nu[1]
        return np.array([c * u - s * v, s * u + c * v])

    def step(self, command: np.ndarray) -> None:
        veh = self.vehicle
        cmd = np.clip(command, veh.thrust_lower, veh.thrust_upper)
        self.thrust += (cmd - self.thrust) * (self.dt / (veh.thruster_time_constant + self.dt))
        tau = self._b @ self.thrust
        yaw = self.pose[2]
        c, s = math.cos(yaw), math.sin(yaw)
        fx_d = c * self.disturbance_map[0] + s * self.disturbance_map[1]
        fy_d = -s * self.disturbance_map[0] + c * self.disturbance_map[1]
        u, v, r = self.nu
        mu = veh.mass + veh.added_mass_surge
        mv = veh.mass + veh.added_mass_sway
        iz = veh.iz + veh.added_inertia_yaw
        du = (
            tau[0] + fx_d + mv * v * r - veh.drag_quad_surge * abs(u) * u - veh.drag_lin_surge * u
        ) / mu
        dv = (
            tau[1] + fy_d - mu * u * r - veh.drag_quad_sway * abs(v) * v - veh.drag_lin_sway * v
        ) / mv
        dr = (tau[2] - veh.drag_quad_yaw * abs(r) * r - veh.drag_lin_yaw * r) / iz
        self.nu += self.dt * np.array([du, dv, dr])
        c, s = math.cos(self.pose[2]), math.sin(self.pose[2])
        u, v, r = self.nu
        self.pose += self.dt * np.array([c * u - s * v, s * u + c * v, r])
        self.time += self.dt


def lawnmower(lanes: int = 4, length: float = 20.0, spacing: float = 2.0) -> np.ndarray:
    """Back-and-forth lanes along x, ``spacing`` apart in y, starting at the origin (m)."""
    pts = []
    for i in range(lanes):
        y = i * spacing
        xs = (0.0, length) if i % 2 == 0 else (length, 0.0)
        pts += [(xs[0], y), (xs[1], y)]
    return np.array(pts)


def run_closed_loop(
    follower,
    allocator,
    plant: HullPlant,
    duration: float,
    rate_hz: float = 50.0,
    hold_after_done: float = 5.0,
):
    """Drive ``plant`` with ``follower`` + ``allocator`` for up to ``duration`` s (stopping
    ``hold_after_done`` s after the follower reports done); return the track (K, 2) at the
    control rate and the follower outputs."""
    steps_per_cycle = max(1, round(1.0 / (rate_hz * plant.dt)))
    track, outputs = [], []
    done_at = None
    for _ in range(int(duration * rate_hz)):
        vel = plant.velocity_map
        out = follower.update(
            plant.time, plant.pose[0], plant.pose[1], plant.pose[2], vel[0], vel[1], plant.nu[2]
        )
        forces = allocator.allocate(out.wrench).forces
        outputs.append(out)
        track.append(plant.pose[:2].copy())
        if out.done and done_at is None:
            done_at = plant.time
        if done_at is not None and plant.time >= done_at + hold_after_done:
            break
        for _ in range(steps_per_cycle):
            plant.step(forces)
    return np.array(track), outputs
