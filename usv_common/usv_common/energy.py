"""Energy facts and the one energy model: battery pack, speed schedule, a path's energy.

Used by the simulator (usv_sim.battery integrates ``VehicleModel.electrical_power`` into a
``BatterySpec``) and by the planner (``estimate_path_energy`` before the start), so both count
the same watts. No ROS here.

Battery (``BatterySpec``): a 4S lithium-ion pack, the Blue Robotics 14.8 V 18 Ah battery by
default (266 Wh, the pack sold beside the T200 and Basic ESC). Open-circuit voltage per cell vs
state of charge is a piecewise-linear fit of a typical NMC 18650 discharge curve (4.2 V full,
3.7 V at half, 3.0 V empty); under load the pack sags by ``I R`` (``internal_resistance``, the
pack's 4 x ~12 mOhm cells plus wiring). State of charge counts charge (Ah), as a real power
module's coulomb counter does.

Path energy (``estimate_path_energy``): the follower's speed schedule rebuilt from its public
parameters (``SpeedLimits``: cruise speed on lanes and transits, corners rounded with
``corner_radius`` and taken at ``sqrt(lateral_accel R)``, speed changes at
``longitudinal_accel``, ``end_speed`` at the end), sampled every ``spacing`` m. At every sample the
thrust needed is the hull's drag on the water-relative velocity, the wind's force on the
above-water profile, the inertia of the speed change (surge), the centripetal force and yaw drag
of a turn; a minimum-norm allocation over the four thrusters gives each thruster's force, and
``VehicleModel.electrical_power`` its watts, hotel load included. Time is the integral of
``ds / v``. So each turn costs the time of slowing down, turning and speeding up again, and the
force of the heading change, not only its length.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from usv_common.frames import map_to_body
from usv_common.interp import interp
from usv_common.vehicle import DEFAULT_VEHICLE, VehicleModel

#: Air density at 20 deg C (kg/m^3), as the simulator's wind force uses it.
AIR_DENSITY = 1.204

#: Default share of the battery a sortie must bring home (fraction of capacity).
DEFAULT_RESERVE = 0.20


@dataclass(frozen=True)
class BatterySpec:
    """A battery pack: capacity (Wh at the nominal voltage), cells in series, OCV curve, R."""

    capacity_wh: float = 266.4  # Blue Robotics Lithium-ion Battery 14.8 V 18 Ah
    cells: int = 4
    nominal_cell_voltage: float = 3.7  # V
    #: (state of charge 0-1, open-circuit cell voltage V), increasing in both.
    cell_ocv: tuple[tuple[float, float], ...] = (
        (0.0, 3.0),
        (0.05, 3.3),
        (0.10, 3.45),
        (0.20, 3.55),
        (0.50, 3.70),
        (0.80, 3.95),
        (1.0, 4.2),
    )
    internal_resistance: float = 0.06  # Ohm, whole pack

    def __post_init__(self) -> None:
        check_capacity(self.capacity_wh)
        if self.cells < 1 or not self.nominal_cell_voltage > 0.0:
            raise ValueError("battery cells must be >= 1 and the nominal cell voltage > 0 V")
        if not (math.isfinite(self.internal_resistance) and self.internal_resistance >= 0.0):
            raise ValueError(
                f"internal_resistance must be >= 0 Ohm, got {self.internal_resistance}"
            )
        soc, volts = zip(*self.cell_ocv, strict=True)
        if (
            soc[0] != 0.0
            or soc[-1] != 1.0
            or np.any(np.diff(soc) <= 0)
            or np.any(np.diff(volts) < 0)
        ):
            raise ValueError("cell_ocv must rise from state of charge 0 to 1")

    @property
    def nominal_voltage(self) -> float:
        """Pack nominal voltage (V)."""
        return self.cells * self.nominal_cell_voltage

    @property
    def capacity_ah(self) -> float:
        """Charge (Ah) the capacity stands for at the nominal voltage."""
        return self.capacity_wh / self.nominal_voltage

    @cached_property
    def _ocv_table(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """cell_ocv as (states of charge, cell volts), float tuples (read at every sim step)."""
        soc, volts = zip(*self.cell_ocv, strict=True)
        return tuple(map(float, soc)), tuple(map(float, volts))

    def open_circuit_voltage(self, soc: float) -> float:
        """Pack open-circuit voltage (V) at state of charge ``soc`` (0-1, clipped)."""
        soc_pts, volts = self._ocv_table
        return self.cells * interp(min(max(soc, 0.0), 1.0), soc_pts, volts)

    def energy_wh(self, soc: float) -> float:
        """Wh the pack holds at state of charge ``soc`` (0-1, clipped) down to empty, at the
        open-circuit voltage: charge x OCV integrated over the curve (I R losses not counted)."""
        soc = min(max(soc, 0.0), 1.0)
        pts, volts = (np.asarray(v, dtype=float) for v in zip(*self.cell_ocv, strict=True))
        x = np.concatenate([pts[pts < soc], [soc]])
        v = np.interp(x, pts, volts)
        integral = float(np.sum(0.5 * (v[1:] + v[:-1]) * np.diff(x)))  # cell V x SoC
        return self.cells * integral * self.capacity_ah

    def terminal(self, soc: float, power: float) -> tuple[float, float]:
        """(terminal voltage V, current A) delivering ``power`` W at ``soc``: V = OCV - I R,
        P = V I. Beyond the pack's peak power (OCV^2 / 4R) the current is the peak's."""
        ocv = self.open_circuit_voltage(soc)
        r = self.internal_resistance
        if r <= 0.0:
            return ocv, power / ocv
        disc = max(ocv * ocv - 4.0 * r * power, 0.0)
        current = (ocv - math.sqrt(disc)) / (2.0 * r)
        return ocv - current * r, current


def check_capacity(capacity_wh: float) -> float:
    """``capacity_wh`` if it is a finite number > 0, else ValueError with one line."""
    if not (
        isinstance(capacity_wh, int | float) and math.isfinite(capacity_wh) and capacity_wh > 0
    ):
        raise ValueError(f"battery capacity must be a finite number > 0 Wh, got {capacity_wh}")
    return float(capacity_wh)


def check_reserve(reserve: float) -> float:
    """``reserve`` (fraction) if it lies in [0, 0.9], else ValueError with one line."""
    if not (isinstance(reserve, int | float) and math.isfinite(reserve) and 0.0 <= reserve <= 0.9):
        raise ValueError(f"battery reserve must be within 0-90 %, got {reserve * 100:g} %")
    return float(reserve)


@dataclass(frozen=True)
class SpeedLimits:
    """The follower's speed schedule and heading-loop parameters (config/follower.yaml
    path_follower; a test checks that the two agree): m/s, m/s^2, m."""

    cruise_speed: float = 0.5
    lateral_accel: float = 0.3
    longitudinal_accel: float = 0.3
    corner_radius: float = 0.25
    end_speed: float = 0.1
    min_speed: float = 0.1
    #: the heading loop's gains (k_p_psi N m/rad, k_d_psi N m s/rad): a turn on the spot
    heading_kp: float = 5.0
    heading_kd: float = 1.0


@dataclass(frozen=True)
class Weather:
    """Mean wind (m/s, direction it blows TOWARD, rad from +x CCW) and water current (map, m/s)."""

    wind_speed: float = 0.0
    wind_direction: float = 0.0
    current: tuple[float, float] = (0.0, 0.0)


#: The shipped defaults as module-level values (immutable).
DEFAULT_BATTERY = BatterySpec()
FOLLOWER_LIMITS = SpeedLimits()
CALM_WEATHER = Weather()


@dataclass(frozen=True)
class EnergyEstimate:
    """A path's estimate: totals plus cumulative energy (Wh) and time (s) at every waypoint."""

    energy_wh: float
    duration_s: float
    propulsion_wh: float
    hotel_wh: float
    turn_extra_wh: float  # energy of the slowing, turning and re-accelerating at corners
    energy_at_waypoint: np.ndarray  # (n,) Wh from the path's start to waypoint i
    time_at_waypoint: np.ndarray  # (n,) s

    def between(self, i: int, j: int) -> float:
        """Energy (Wh) from waypoint i to waypoint j."""
        return float(self.energy_at_waypoint[j] - self.energy_at_waypoint[i])


def _corner_geometry(pts: np.ndarray, radius: float):
    """Per interior vertex: deflection phi (rad), tangent length t (m), arc radius R (m), as the
    follower rounds them (tangent length min(r tan(phi/2), r, half of each leg))."""
    d = np.diff(pts, axis=0)
    legs = np.hypot(d[:, 0], d[:, 1])
    heading = np.arctan2(d[:, 1], d[:, 0])
    phi = np.abs(np.angle(np.exp(1j * np.diff(heading))))
    tan_half = np.tan(0.5 * np.minimum(phi, math.pi - 1e-6))
    t = np.minimum.reduce(
        [radius * tan_half, np.full(phi.shape, radius), 0.5 * legs[:-1], 0.5 * legs[1:]]
    )
    with np.errstate(divide="ignore", invalid="ignore"):
        arc_r = np.where(tan_half > 1e-9, t / tan_half, np.inf)
    return legs, heading, phi, t, arc_r


def estimate_path_energy(
    path_xy: np.ndarray,
    vehicle: VehicleModel = DEFAULT_VEHICLE,
    limits: SpeedLimits = SpeedLimits(),
    weather: Weather = Weather(),
    spacing: float = 0.1,
) -> EnergyEstimate:
    """Energy (Wh) and time (s) to follow the polyline ``path_xy`` (n x 2, map m) end to end."""
    pts = np.asarray(path_xy, dtype=float).reshape(-1, 2)
    n_in = len(pts)
    keep = np.concatenate(([True], np.hypot(*np.diff(pts, axis=0).T) > 1e-9))[:n_in]
    idx = np.flatnonzero(keep)
    pts = pts[keep]
    if len(pts) < 2:
        zeros = np.zeros(n_in)
        return EnergyEstimate(0.0, 0.0, 0.0, 0.0, 0.0, zeros, zeros)
    legs, heading, phi, t, arc_r = _corner_geometry(pts, limits.corner_radius)
    s_vertex = np.concatenate(([0.0], np.cumsum(legs)))
    length = float(s_vertex[-1])
    s = np.linspace(0.0, length, max(int(math.ceil(length / spacing)) + 1, 2))
    ds = s[1] - s[0]
    # Speed bounds: cruise; each corner's arc over [s_v - t, s_v + t]; the end.
    v_arc = np.sqrt(limits.lateral_accel * np.minimum(arc_r, 1e9))
    v_arc = np.clip(v_arc, limits.min_speed, limits.cruise_speed)
    bound = np.full(s.shape, limits.cruise_speed)
    curvature = np.zeros(s.shape)
    sv = s_vertex[1:-1]
    lo = np.searchsorted(s, sv - t, side="left")
    hi = np.searchsorted(s, sv + t, side="right")
    for a, b, v, r in zip(lo, hi, v_arc, arc_r, strict=True):
        b = max(b, a + 1)
        np.minimum(bound[a:b], v, out=bound[a:b])
        curvature[a:b] = np.maximum(curvature[a:b], 1.0 / r if np.isfinite(r) else 0.0)
    bound[-1] = min(limits.end_speed, limits.cruise_speed)
    # Speed changes at most at longitudinal_accel: forward and backward min-plus passes.
    two_a = 2.0 * limits.longitudinal_accel
    v2 = bound**2
    v2 = np.minimum(v2, two_a * s + np.minimum.accumulate(v2 - two_a * s))
    v2 = np.minimum(v2, -two_a * s + np.minimum.accumulate((v2 + two_a * s)[::-1])[::-1])
    v = np.sqrt(np.maximum(v2, limits.min_speed**2 * 0.25))
    # Heading of the path at each sample (of its leg) and the body-frame forces needed.
    leg = np.clip(np.searchsorted(s_vertex, s, side="right") - 1, 0, len(legs) - 1)
    psi = heading[leg]
    cos_p, sin_p = np.cos(psi), np.sin(psi)
    cur = np.asarray(weather.current, dtype=float)
    u_r = v - (cur[0] * cos_p + cur[1] * sin_p)  # surge relative to the water
    v_r = -(-cur[0] * sin_p + cur[1] * cos_p)  # sway relative to the water (path-aligned hull)
    veh = vehicle
    fx = veh.drag_quad_surge * np.abs(u_r) * u_r + veh.drag_lin_surge * u_r
    fy = veh.drag_quad_sway * np.abs(v_r) * v_r + veh.drag_lin_sway * v_r
    accel = np.gradient(v2, s) * 0.5 if len(s) > 2 else np.zeros(s.shape)
    fx = fx + (veh.mass + veh.added_mass_surge) * accel
    yaw_rate = v * curvature
    fy = fy + (veh.mass + veh.added_mass_surge) * v * yaw_rate  # centripetal force of the turn
    mz = veh.drag_quad_yaw * yaw_rate**2 + veh.drag_lin_yaw * yaw_rate
    if weather.wind_speed > 0.0:
        wx = weather.wind_speed * math.cos(weather.wind_direction)
        wy = weather.wind_speed * math.sin(weather.wind_direction)
        a_u = wx * cos_p + wy * sin_p - v  # air relative to the hull, body frame
        a_v = -wx * sin_p + wy * cos_p
        q = 0.5 * AIR_DENSITY * veh.wind_drag_coefficient
        fx = fx - q * veh.windage_area_front * np.abs(a_u) * a_u
        fy = fy - q * veh.windage_area_side * np.abs(a_v) * a_v
    forces = np.stack([fx, fy, mz], axis=1) @ np.linalg.pinv(veh.thruster_matrix).T
    forces = np.clip(forces, veh.thrust_lower, veh.thrust_upper)
    thrust_w = veh.thruster_power(forces).sum(axis=1)
    dt = ds / np.maximum(0.5 * (v[1:] + v[:-1]), 1e-3)
    p_mid = 0.5 * (thrust_w[1:] + thrust_w[:-1])
    e_prop = np.concatenate(([0.0], np.cumsum(p_mid * dt))) / 3600.0
    time_s = np.concatenate(([0.0], np.cumsum(dt)))
    hotel_wh = veh.hotel_power * time_s / 3600.0
    energy = e_prop + hotel_wh
    # Turn extra: the same path at cruise everywhere would cost this much less.
    cruise_p = float(np.median(thrust_w)) + veh.hotel_power
    straight_wh = cruise_p * length / limits.cruise_speed / 3600.0
    at_vertex = np.interp(s_vertex, s, energy)
    t_vertex = np.interp(s_vertex, s, time_s)
    e_wp = np.interp(np.arange(n_in), idx, at_vertex)
    t_wp = np.interp(np.arange(n_in), idx, t_vertex)
    return EnergyEstimate(
        energy_wh=float(energy[-1]),
        duration_s=float(time_s[-1]),
        propulsion_wh=float(e_prop[-1]),
        hotel_wh=float(hotel_wh[-1]),
        turn_extra_wh=max(float(energy[-1]) - straight_wh, 0.0),
        energy_at_waypoint=e_wp,
        time_at_waypoint=t_wp,
    )


def turn_on_the_spot(
    angle: float,
    vehicle: VehicleModel = DEFAULT_VEHICLE,
    limits: SpeedLimits = SpeedLimits(),
    dt: float = 0.02,
    max_s: float = 60.0,
) -> tuple[float, float]:
    """(thruster Wh, s) a start from rest costs on top of the same start heading along the
    path, when the hull first points ``angle`` rad off it (e.g. the heading it held at home).

    The hull is fully actuated: it speeds up along the path at ``longitudinal_accel`` while the
    heading loop's PD moment ``k_p e - k_d r`` turns it, ``(I_z + added) r' = M - yaw drag(r)``;
    meanwhile the water meets it partly broadside (sway drag, sway added mass). Thruster forces
    by the minimum-norm allocation, clipped at their limits, until the heading error is under
    1 deg and the yaw rate under 0.02 rad/s. The hotel load's time is the path's, not extra."""
    veh = vehicle
    inertia = veh.iz + veh.added_inertia_yaw
    pinv = np.linalg.pinv(veh.thruster_matrix)
    e, r, t, v, wh = abs(float(angle)), 0.0, 0.0, 0.0, 0.0
    while t < max_s and (e > math.radians(1.0) or abs(r) > 0.02):
        accel = limits.longitudinal_accel if v < limits.cruise_speed else 0.0
        moment = limits.heading_kp * e - limits.heading_kd * r
        watts = []
        for err, mz in ((e, moment), (0.0, 0.0)):  # this start, and the aligned one
            u, w = v * math.cos(err), v * math.sin(err)  # body-frame velocity
            fx = veh.drag_quad_surge * abs(u) * u + veh.drag_lin_surge * u
            fy = veh.drag_quad_sway * abs(w) * w + veh.drag_lin_sway * w
            fx += (veh.mass + veh.added_mass_surge) * accel * math.cos(err)
            fy += (veh.mass + veh.added_mass_sway) * accel * math.sin(err)
            forces = np.clip(pinv @ np.array([fx, fy, mz]), veh.thrust_lower, veh.thrust_upper)
            watts.append(float(veh.thruster_power(forces).sum()))
            if err:
                moment = float(veh.thruster_matrix[2] @ forces)  # what the thrusters give
        wh += (watts[0] - watts[1]) * dt / 3600.0
        r += (moment - veh.drag_quad_yaw * abs(r) * r - veh.drag_lin_yaw * r) / inertia * dt
        e -= r * dt
        v = min(v + accel * dt, limits.cruise_speed)
        t += dt
    return max(wh, 0.0), t


def hold_power(
    vehicle: VehicleModel = DEFAULT_VEHICLE, weather: Weather = Weather(), heading: float = 0.0
) -> float:
    """Battery load (W) holding position at ``heading`` (rad, map): hotel load plus the thrust
    against the current's drag and the wind's force on the hull at rest."""
    veh = vehicle
    cur = np.asarray(weather.current, dtype=float)
    u_c, v_c = map_to_body(heading, float(cur[0]), float(cur[1]))
    u_r, v_r = -u_c, -v_c  # water past the hull, body frame
    fx = veh.drag_quad_surge * abs(u_r) * u_r + veh.drag_lin_surge * u_r
    fy = veh.drag_quad_sway * abs(v_r) * v_r + veh.drag_lin_sway * v_r
    wx = weather.wind_speed * math.cos(weather.wind_direction)
    wy = weather.wind_speed * math.sin(weather.wind_direction)
    a_u, a_v = map_to_body(heading, wx, wy)
    q = 0.5 * AIR_DENSITY * veh.wind_drag_coefficient
    fx -= q * veh.windage_area_front * abs(a_u) * a_u
    fy -= q * veh.windage_area_side * abs(a_v) * a_v
    forces = np.linalg.pinv(veh.thruster_matrix) @ np.array([fx, fy, 0.0])
    forces = np.clip(forces, veh.thrust_lower, veh.thrust_upper)
    return float(veh.electrical_power(forces))
