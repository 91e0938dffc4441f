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

Electrical power (usv_common.energy uses it for the simulator's battery and the planner's
estimate): per thruster ``P(T) = P0 + k |T|^1.5`` W, the form of actuator-disk (momentum) theory,
``P_ideal = T^1.5 / sqrt(2 rho A)``, with the efficiency folded into k. The boat runs Blue Robotics
Basic ESCs, i.e. T200-class thrusters; k is calibrated to Blue Robotics' published T200 figure at
12 V: full throttle 3.71 kgf (36.4 N) forward and 2.92 kgf (28.6 N) reverse at 205 W
(bluerobotics.com, T200 Thruster technical details). So k = (205 - P0) / 36.4^1.5 = 0.93 forward
and (205 - P0) / 28.6^1.5 = 1.34 reverse (W / N^1.5); P0 = 0.3 W is the ESC's idle draw (the
Basic ESC's controller and gate drivers, ~25 mA at 12 V; project's estimate). At 10 N, this
hull's limit, P = 29.7 W per thruster. The fit is made at full throttle; momentum theory's
exponent carries it down to the small thrusts a 0.5 m/s cruise needs, where a real propeller is
somewhat less efficient (so the model is, if anything, optimistic there).

Hotel load (everything on the battery but the thrusters): ``VehicleModel.hotel_*`` (W), each
figure's source in ``HOTEL_LOAD_SOURCES``.
"""

from __future__ import annotations

import functools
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

    # Electrical power per thruster, P = P0 + k |T|^1.5 (module docstring: T200 at 12 V, 205 W)
    thruster_idle_power: float = 0.3  # W, P0: ESC armed at zero thrust
    thruster_power_coefficient: float = 0.93  # W / N^1.5, k forward: (205 - 0.3) / 36.4^1.5
    thruster_reverse_power_coefficient: float = 1.34  # W / N^1.5: (205 - 0.3) / 28.6^1.5
    # Hotel load (W) by consumer, sources in HOTEL_LOAD_SOURCES (plain floats: node parameters)
    hotel_nuc: float = 18.0  # W
    hotel_pixhawk: float = 2.5  # W
    hotel_gps: float = 0.8  # W
    hotel_teensy: float = 0.5  # W
    hotel_router: float = 4.0  # W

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
        powers = (
            self.thruster_idle_power,
            self.thruster_power_coefficient,
            self.thruster_reverse_power_coefficient,
            *self.hotel_load.values(),
        )
        if not all(math.isfinite(p) and p >= 0.0 for p in powers):
            raise ValueError(f"power model values must be finite and >= 0 W, got {powers}")

    @property
    def hotel_load(self) -> dict[str, float]:
        """Hotel load (W) by consumer (keys of HOTEL_LOAD_SOURCES)."""
        return {name: getattr(self, f"hotel_{name}") for name in HOTEL_LOAD_SOURCES}

    @functools.cached_property
    def hotel_power(self) -> float:
        """Sum of the hotel load (W): computer, autopilot, GPS, Teensy, router (computed once:
        the fields are frozen, and the simulator asks at every step)."""
        return float(sum(self.hotel_load.values()))

    def thruster_power(self, forces: np.ndarray | list[float]) -> np.ndarray:
        """Electrical power (W) of each thruster at actual thrust ``forces`` (N, ... x n):
        ``P0 + k |T|^1.5``, k the forward or reverse coefficient by the sign of T."""
        f = np.asarray(forces, dtype=float)
        k = np.where(
            f >= 0.0, self.thruster_power_coefficient, self.thruster_reverse_power_coefficient
        )
        return self.thruster_idle_power + k * np.abs(f) ** 1.5

    def electrical_power(self, forces: np.ndarray | list[float]) -> float | np.ndarray:
        """Battery load (W): hotel + every thruster at ``forces`` (N, last axis = thrusters)."""
        if isinstance(forces, (list, tuple)) or (
            isinstance(forces, np.ndarray) and forces.ndim == 1
        ):
            return self._one_sample_power(forces)
        return self.hotel_power + self.thruster_power(forces).sum(axis=-1)

    def _one_sample_power(self, forces) -> float:
        """``electrical_power`` of one set of forces in plain floats: the simulator drains the
        battery at every 10 ms step, where numpy's per-call cost was most of the work."""
        fwd, rev = self.thruster_power_coefficient, self.thruster_reverse_power_coefficient
        idle = self.thruster_idle_power
        total = 0.0
        for f in forces.tolist() if isinstance(forces, np.ndarray) else forces:
            total += idle + (fwd if f >= 0.0 else rev) * abs(float(f)) ** 1.5
        return self.hotel_power + total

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
    def min_reversal_leg(self) -> float:
        """Shortest straight leg (m) a path may have next to a heading reversal: one hull length
        (0.80 m). The follower stops and turns round on a reversal's sharp corner; on a leg
        shorter than the hull, still turning from the corner before, it cannot line up with
        the leg first and circles (the paper lake's 0.35 m leg, session 8)."""
        return self.length

    @property
    def yaw_lever(self) -> float:
        """T_z of thesis eq. 4.2 (m)."""
        return self.thruster_x * math.sin(self.thruster_tilt) + self.thruster_y * math.cos(
            self.thruster_tilt
        )


#: Where each hotel-load figure comes from (W at the battery, typical while running the stack).
HOTEL_LOAD_SOURCES = {
    "nuc": "Intel NUC (i5, 15 W TDP class): ~18 W average running the ROS stack, board, SSD and "
    "DC-DC losses included (Intel's 15 W package power plus the platform; project's estimate)",
    "pixhawk": "Pixhawk (FMUv5/v6 class) with its power module: 0.5 A at 5 V (PX4 hardware docs "
    "list ~250-500 mA)",
    "gps": "RTK GNSS: u-blox ZED-F9P 68 mA at 3.3 V (u-blox data sheet) plus the active antenna "
    "and board regulator: ~0.8 W",
    "teensy": "Teensy 4.0 at 600 MHz: ~100 mA at 5 V (PJRC's figure)",
    "router": "travel Wi-Fi router (GL.iNet class): ~4 W (vendors give 2-6 W)",
}

#: The boat of the thesis, with the project's choices for what the thesis leaves open.
DEFAULT_VEHICLE = VehicleModel()
