"""The vehicle: hull mass properties, hydrodynamics, and the four tilted thrusters.

This module is the one place for vehicle facts. The thesis (Table 4.1) gives the hull: 0.80 m x
0.64 m catamaran, M = 16.66 kg, Iz = 1.37 kg m^2. It gives neither the thruster geometry, the
thrust limits nor the drag coefficients; the values below are the project's choices for this
hull (see each field), documented in the README.

Thruster layout (body frame, forward-left-up, origin at the centre of mass)::

        T2 (+x_t, +y_t), tilted -alpha       T3 (+x_t, -y_t), tilted +alpha
        T1 (-x_t, +y_t), tilted +alpha       T4 (-x_t, -y_t), tilted -alpha

A tilt is the angle of the thruster's forward axis from +x, counter-clockwise. This ordering
gives exactly the thesis' thruster matrix (eq. 4.3)::

    B = [[ cos a,  cos a,  cos a,  cos a],
         [ sin a, -sin a,  sin a, -sin a],
         [  -Tz,    -Tz,     Tz,     Tz ]],   Tz = x_t sin a + y_t cos a

derived here from geometry (column i = [direction_i; (position_i x direction_i)_z]).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Thruster:
    """One thruster: position (m, base_link) and tilt (rad from +x, counter-clockwise)."""

    name: str
    x: float
    y: float
    tilt: float

    @property
    def direction(self) -> np.ndarray:
        """Unit vector of positive thrust in base_link."""
        return np.array([math.cos(self.tilt), math.sin(self.tilt)])

    @property
    def wrench_column(self) -> np.ndarray:
        """[Fx (N), Fy (N), Mz (N m)] per newton of thrust: direction and position x direction."""
        ux, uy = self.direction
        return np.array([ux, uy, self.x * uy - self.y * ux])


def thruster_layout(x_t: float, y_t: float, alpha: float) -> tuple[Thruster, ...]:
    """The thesis' layout for thrusters at (+-x_t, +-y_t) (m) tilted by +-alpha (rad)."""
    return (
        Thruster("T1_rear_left", -x_t, +y_t, +alpha),
        Thruster("T2_front_left", +x_t, +y_t, -alpha),
        Thruster("T3_front_right", +x_t, -y_t, +alpha),
        Thruster("T4_rear_right", -x_t, -y_t, -alpha),
    )


@dataclass(frozen=True)
class VehicleModel:
    """Rigid-body, hydrodynamic and actuator parameters of the hull (SI units throughout).

    Drag acts on the velocity relative to the water in base_link (surge, sway, yaw), because the
    hull's resistance depends on how the water meets it: a catamaran slips forward far more
    easily than sideways. The thesis writes eq. 5.1 with map-frame velocities; the two agree for
    surge-only motion along x and differ in a turn, where body-frame drag is the physical one.
    """

    # Rigid body (thesis Table 4.1)
    mass: float = 16.66  # kg
    iz: float = 1.37  # kg m^2, yaw inertia about the centre of mass
    length: float = 0.80  # m, hull length
    beam: float = 0.64  # m, hull width

    # Added mass (project's estimate for two slender pontoons; strip theory orders of magnitude)
    added_mass_surge: float = 0.8  # kg (about 5 % of M: slender hulls moving end-on)
    added_mass_sway: float = 5.0  # kg (about 30 % of M: broadside pontoons)
    added_inertia_yaw: float = 0.4  # kg m^2

    # Quadratic drag k |v| v (thesis eq. 5.1-5.2), project's values: 0.5 * rho * Cd * A
    drag_quad_surge: float = 9.6  # N / (m/s)^2: Cd 0.8 on 2 x (0.10 m x 0.12 m) pontoon bows
    drag_quad_sway: float = 60.0  # N / (m/s)^2: Cd 0.6 on 2 x (0.80 m x 0.12 m) pontoon sides
    drag_quad_yaw: float = 0.6  # N m / (rad/s)^2
    # Linear (skin-friction) drag, so that a small drift decays instead of coasting for ever.
    drag_lin_surge: float = 1.0  # N / (m/s)
    drag_lin_sway: float = 3.0  # N / (m/s)
    drag_lin_yaw: float = 0.3  # N m / (rad/s)

    # Wind: F = 0.5 * rho_air * Cd * A * |v_rel| v_rel, per body axis (above-water profile)
    windage_area_front: float = 0.06  # m^2, 0.64 m beam x ~0.10 m freeboard and deck gear
    windage_area_side: float = 0.10  # m^2, 0.80 m length x ~0.12 m
    wind_drag_coefficient: float = 1.0  # -

    # Thrusters (project's choice: small rim-drive thrusters on Blue Robotics Basic ESCs)
    thruster_x: float = 0.30  # m, |x| of every thruster from the centre of mass
    thruster_y: float = 0.25  # m, |y| (pontoon centre lines)
    thruster_tilt: float = math.radians(30.0)  # rad, alpha
    max_forward_thrust: float = 10.0  # N per thruster
    max_reverse_thrust: float = 7.5  # N per thruster (propellers push less in reverse)
    thruster_time_constant: float = 0.10  # s, first-order lag of thrust behind command
    # Actual force per commanded newton, per thruster (1 = the bridge's thrust curve is right);
    # a fitted value comes from system identification (scripts/identify.sh).
    thruster_gains: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0)

    thrusters: tuple[Thruster, ...] = field(init=False)

    def __post_init__(self) -> None:
        for name in ("mass", "iz", "max_forward_thrust", "max_reverse_thrust"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"vehicle {name} must be > 0, got {getattr(self, name)}")
        object.__setattr__(
            self, "thrusters", thruster_layout(self.thruster_x, self.thruster_y, self.thruster_tilt)
        )
        gains = tuple(float(g) for g in self.thruster_gains)
        if len(gains) != len(self.thrusters) or not all(0.2 <= g <= 5.0 for g in gains):
            raise ValueError(
                f"thruster_gains must be {len(self.thrusters)} values in [0.2, 5], got {gains}"
            )
        object.__setattr__(self, "thruster_gains", gains)

    @property
    def thruster_count(self) -> int:
        return len(self.thrusters)

    @property
    def thruster_matrix(self) -> np.ndarray:
        """B (3 x n): [Fx, Fy, Mz] in base_link = B @ f, f = commanded thruster forces (N);
        column i is thruster i's wrench per newton times its gain."""
        return np.column_stack(
            [t.wrench_column * g for t, g in zip(self.thrusters, self.thruster_gains, strict=True)]
        )

    @property
    def thrust_lower(self) -> np.ndarray:
        """Lowest force of each thruster (N, negative = reverse)."""
        return np.full(self.thruster_count, -self.max_reverse_thrust)

    @property
    def thrust_upper(self) -> np.ndarray:
        """Highest force of each thruster (N)."""
        return np.full(self.thruster_count, self.max_forward_thrust)

    @property
    def footprint_radius(self) -> float:
        """Distance (m) from the centre of mass to the hull's far corner: the radius of the
        circle about base_link that holds the length x beam outline (0.51 m for this hull)."""
        return math.hypot(0.5 * self.length, 0.5 * self.beam)

    @property
    def yaw_lever(self) -> float:
        """T_z of thesis eq. 4.2 (m)."""
        return self.thruster_x * math.sin(self.thruster_tilt) + self.thruster_y * math.cos(
            self.thruster_tilt
        )


#: The boat of the thesis, with the project's choices for what the thesis leaves open.
DEFAULT_VEHICLE = VehicleModel()
