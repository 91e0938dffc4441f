"""Hull dynamics core: drift, steady speeds from the drag law, pure yaw, disturbances, seeds,
integrator accuracy, thrusters through the allocator's matrix."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from usv_common.vehicle import DEFAULT_VEHICLE as VEH
from usv_sim.dynamics import (
    Forcing,
    HullParameters,
    HullSimulator,
    rk4_step,
    state_derivative,
    steady_surge_speed,
)
from usv_sim.environment import (
    AIR_DENSITY,
    BoundedGaussian,
    EnvironmentConfig,
    truncated_normal_std,
)

ALPHA = VEH.thruster_tilt
AIR_FRONT = 0.5 * AIR_DENSITY * VEH.wind_drag_coefficient * VEH.windage_area_front
AIR_SIDE = 0.5 * AIR_DENSITY * VEH.wind_drag_coefficient * VEH.windage_area_side


def drag_root(force: float, lin: float, quad: float) -> float:
    """Positive root of lin*v + quad*v^2 = force (independent of the code under test)."""
    roots = np.roots([quad, lin, -force])
    return float(max(r.real for r in roots if abs(r.imag) < 1e-12))


def run(sim: HullSimulator, command, seconds: float):
    for _ in range(int(round(seconds / sim.dt))):
        state = sim.step(command)
    return state


def test_zero_input_in_calm_water_stays_exactly_still():
    sim = HullSimulator(x=3.0, y=-2.0, yaw=0.7)
    s = run(sim, np.zeros(4), 60.0)
    assert (s.x, s.y, s.u, s.v, s.r) == (3.0, -2.0, 0.0, 0.0, 0.0)
    assert s.yaw == pytest.approx(0.7, abs=1e-15)  # wrapping to [-pi, pi) rounds
    assert sim.time == pytest.approx(60.0)


def test_zero_input_drifts_with_the_current():
    current = (0.2, -0.1)
    sim = HullSimulator(environment=EnvironmentConfig(current_velocity=current), yaw=0.4)
    s = run(sim, np.zeros(4), 120.0)
    np.testing.assert_allclose(s.velocity_map, current, atol=2e-3)
    assert abs(s.r) < 1e-3
    # Position: current x time, less the distance lost while the hull was spun up.
    assert s.x == pytest.approx(0.2 * 120.0, rel=0.1)
    assert s.y == pytest.approx(-0.1 * 120.0, rel=0.1)


def test_zero_input_drifts_downwind():
    env = EnvironmentConfig(wind_speed=5.0, wind_from_deg=180.0)  # blowing north
    s = run(HullSimulator(environment=env), np.zeros(4), 60.0)
    assert s.velocity_map[1] > 0.05 and abs(s.velocity_map[0]) < 1e-9


def test_zero_input_moves_with_disturbance_only():
    env = EnvironmentConfig(disturbance_std=(0.4, 0.4, 0.05), disturbance_bound=(1.2, 1.2, 0.15))
    s = run(HullSimulator(environment=env), np.zeros(4), 30.0)
    assert math.hypot(s.x, s.y) > 1e-3  # it moves; without disturbance it would not (above)
    assert math.hypot(s.x, s.y) < 5.0  # zero-mean: no systematic drift


def test_constant_surge_reaches_the_drag_law_speed():
    f = 5.0
    force = 4 * f * math.cos(ALPHA)  # the lateral and yaw parts cancel in this layout
    sim = HullSimulator()
    s = run(sim, [f] * 4, 60.0)
    # Water drag plus the still air's drag on the moving hull's front profile.
    expected = drag_root(force, VEH.drag_lin_surge, VEH.drag_quad_surge + AIR_FRONT)
    assert s.u == pytest.approx(expected, rel=0.01)
    assert s.u == pytest.approx(expected, rel=1e-6)  # the law exactly, in fact
    assert abs(s.v) < 1e-12 and abs(s.r) < 1e-12 and abs(s.y) < 1e-9
    assert steady_surge_speed(force) == pytest.approx(expected, rel=1e-12)


def test_constant_sway_force_reaches_the_sway_drag_law_speed():
    f = 4.0  # T1, T3 forward and T2, T4 reverse: pure +y
    s = run(HullSimulator(), [f, -f, f, -f], 60.0)
    expected = drag_root(4 * f * math.sin(ALPHA), VEH.drag_lin_sway, VEH.drag_quad_sway + AIR_SIDE)
    assert s.v == pytest.approx(expected, rel=0.01)
    assert abs(s.u) < 1e-12 and abs(s.r) < 1e-12


def test_pure_yaw_moment_rotates_without_translating():
    f = 2.0
    sim = HullSimulator(x=1.0, y=2.0)
    s = run(sim, [-f, -f, f, f], 30.0)
    assert abs(s.x - 1.0) < 1e-12 and abs(s.y - 2.0) < 1e-12
    assert abs(s.u) < 1e-12 and abs(s.v) < 1e-12
    expected = drag_root(4 * f * VEH.yaw_lever, VEH.drag_lin_yaw, VEH.drag_quad_yaw)
    assert s.r == pytest.approx(expected, rel=0.01)


def test_thrusters_enter_through_the_allocator_matrix():
    p = HullParameters(VEH)
    rng = np.random.default_rng(3)
    for _ in range(20):
        f = rng.uniform(-7.0, 9.0, 4)
        state = np.concatenate([[0.0, 0.0, 0.3], [0.0, 0.0, 0.0], f])
        d = state_derivative(state, f, p)
        wrench = VEH.thruster_matrix @ f
        inertia = [VEH.mass + VEH.added_mass_surge, VEH.mass + VEH.added_mass_sway,
                   VEH.iz + VEH.added_inertia_yaw]  # fmt: skip
        np.testing.assert_allclose(d[3:6], wrench / inertia, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(d[6:10], 0.0, atol=1e-12)  # already at the command


def test_thrust_lag_and_saturation():
    sim = HullSimulator()
    s = run(sim, [50.0, -50.0, 3.0, 0.0], VEH.thruster_time_constant)
    expected = np.array([VEH.max_forward_thrust, -VEH.max_reverse_thrust, 3.0, 0.0])
    np.testing.assert_allclose(s.thrust, expected * (1 - math.exp(-1.0)), rtol=1e-4, atol=1e-9)
    s = run(sim, [50.0, -50.0, 3.0, 0.0], 2.0)
    np.testing.assert_allclose(s.thrust, expected, rtol=1e-6, atol=1e-9)


def test_rk4_step_error_against_a_ten_times_finer_step():
    """dt 0.01 s (the simulator's) vs 0.001 s over 20 s of turning, accelerating, reversing."""
    env = EnvironmentConfig(current_velocity=(0.1, 0.05), wind_speed=5.0, wind_from_deg=212.7)
    coarse = HullSimulator(environment=env, dt=0.01)
    fine = HullSimulator(environment=env, dt=0.001)
    for k in range(2000):
        t = k * 0.01
        cmd = [6.0 + 4 * math.sin(t), 5.0 - 3 * math.cos(0.7 * t), 8.0 * math.sin(0.3 * t), -2.0]
        a = coarse.step(cmd)
        for _ in range(10):
            b = fine.step(cmd)
    assert math.hypot(a.x, a.y) > 2.0 and abs(a.r) > 1.0  # it went somewhere, turning
    assert math.hypot(a.x - b.x, a.y - b.y) < 1e-5
    assert abs(a.yaw - b.yaw) < 1e-6
    assert abs(a.u - b.u) + abs(a.v - b.v) + abs(a.r - b.r) < 1e-6


@settings(max_examples=40, deadline=None)
@given(
    st.floats(-1.5, 1.5), st.floats(-0.5, 0.5), st.floats(-2.0, 2.0), st.floats(-math.pi, math.pi)
)
def test_unforced_hull_only_loses_kinetic_energy(u, v, r, yaw):
    """Coriolis terms do no work, drag only dissipates: 0.5 nu^T M nu never grows."""
    p = HullParameters(VEH)
    s = [0.0, 0.0, yaw, u, v, r, 0.0, 0.0, 0.0, 0.0]
    zero = (0.0, 0.0, 0.0, 0.0)
    energy = 0.5 * (p.m11 * u * u + p.m22 * v * v + p.m33 * r * r)
    for _ in range(300):
        s = rk4_step(s, zero, p, Forcing(), 0.01)
        e = 0.5 * (p.m11 * s[3] ** 2 + p.m22 * s[4] ** 2 + p.m33 * s[5] ** 2)
        assert e <= energy + 1e-12
        energy = e


def test_disturbances_stay_inside_their_bound_and_match_their_std():
    std, bound = (0.4, 0.8, 0.05), (1.2, 0.8, 0.2)
    src = BoundedGaussian(std, bound, np.random.default_rng(7))
    draws = np.array([src.sample() for _ in range(20000)])
    assert np.all(np.abs(draws) <= bound)
    for axis in range(3):
        expected = truncated_normal_std(std[axis], bound[axis])
        assert np.std(draws[:, axis]) == pytest.approx(expected, rel=0.03)
        assert abs(np.mean(draws[:, axis])) < 0.03 * std[axis]


def test_hull_disturbance_is_held_and_bounded():
    env = EnvironmentConfig(
        disturbance_std=(1.0, 1.0, 0.1), disturbance_bound=(1.5, 1.5, 0.15), disturbance_period=0.2
    )
    sim = HullSimulator(environment=env)
    seen = []
    for _ in range(2000):
        sim.step(np.zeros(4))
        seen.append(sim.disturbance)
    seen = np.array(seen)
    assert np.all(np.abs(seen) <= np.array(env.disturbance_bound))
    changes = np.flatnonzero(np.any(np.diff(seen, axis=0) != 0.0, axis=1)) + 1
    assert set(changes % 20) == {0}  # redrawn every 20 steps of 0.01 s, only then
    assert len(changes) == 99


def test_same_seed_same_run_other_seed_other_run():
    env = EnvironmentConfig(disturbance_std=(0.5, 0.5, 0.1), disturbance_bound=(1.5, 1.5, 0.3))

    def trace(seed):
        sim = HullSimulator(environment=env, seed=seed)
        return np.array([sim.state_vector for _ in range(300) if sim.step([3.0, 2.0, 3.0, 2.0])])

    a, b, c = trace(11), trace(11), trace(12)
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)


def test_bad_inputs_raise_clear_errors():
    sim = HullSimulator()
    for bad in ([1.0, 2.0, 3.0], [1.0, math.nan, 0.0, 0.0], [math.inf, 0.0, 0.0, 0.0]):
        with pytest.raises(ValueError, match="4 finite forces"):
            sim.step(bad)
    with pytest.raises(ValueError, match="dt"):
        HullSimulator(dt=0.0)
    with pytest.raises(ValueError, match="multiple of dt"):
        HullSimulator(environment=EnvironmentConfig(disturbance_period=0.015))
    with pytest.raises(ValueError, match="half its std"):
        EnvironmentConfig(disturbance_std=(1.0, 0.0, 0.0), disturbance_bound=(0.2, 0.0, 0.0))
    with pytest.raises(ValueError, match="current_velocity"):
        EnvironmentConfig(current_velocity=(0.1, 0.2, 0.3))
    with pytest.raises(ValueError, match="wind_speed"):
        EnvironmentConfig(wind_speed=-1.0)


def test_wind_force_follows_the_windage_areas():
    """At rest, 5 m/s wind along the bow then the beam: a = 0.5 rho C_d A w^2 / (m + a)."""
    for yaw, area, inertia, axis in (
        (0.0, VEH.windage_area_front, VEH.mass + VEH.added_mass_surge, 3),
        (-math.pi / 2, VEH.windage_area_side, VEH.mass + VEH.added_mass_sway, 4),
    ):
        state = [0.0, 0.0, yaw, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        d = state_derivative(state, np.zeros(4), HullParameters(), Forcing(wind=(5.0, 0.0)))
        expected = 0.5 * AIR_DENSITY * VEH.wind_drag_coefficient * area * 25.0 / inertia
        # Wind toward +x (east): surge at yaw 0; at yaw -pi/2 east is the hull's left (+y).
        assert d[axis] == pytest.approx(expected, rel=1e-12)


def test_slowly_varying_current_is_followed_by_a_drifting_hull():
    env = EnvironmentConfig(
        current_velocity=(0.1, 0.0), current_variation=(0.0, 0.1), current_period=60.0
    )
    assert env.current_at(15.0) == pytest.approx((0.1, 0.1))
    assert env.current_at(45.0) == pytest.approx((0.1, -0.1))
    sim = HullSimulator(environment=env)
    run(sim, np.zeros(4), 120.0)  # settle into the periodic drift
    x0, y0 = sim.state.x, sim.state.y
    north, current_north = [], []
    for _ in range(600):  # one period, 0.1 s samples
        s = run(sim, np.zeros(4), 0.1)
        north.append(s.velocity_map[1])
        current_north.append(env.current_at(sim.time)[1])
    # Over a period the hull drifts with the mean current, and its north speed swings with
    # the current's (lagging it by the drag time constant: a passive hull is not a tracer).
    assert (sim.state.x - x0) / 60.0 == pytest.approx(0.1, abs=0.005)
    assert abs(sim.state.y - y0) / 60.0 < 0.005
    assert np.corrcoef(north, current_north)[0, 1] > 0.8
    assert 0.03 < np.ptp(north) / 2 <= 0.1
