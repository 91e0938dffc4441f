"""A hull other than the model (usv_sim.plant) and the gusty, choppy lake (environment)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from usv_common.vehicle import DEFAULT_VEHICLE as VEH
from usv_sim.dynamics import HullSimulator
from usv_sim.environment import EnvironmentConfig, GustProcess, ShortWaves
from usv_sim.plant import (
    ADDED_MASS_FIELDS,
    DRAG_FIELDS,
    MASS_FIELDS,
    NOMINAL_PLANT,
    Plant,
    apply_dead_band,
    draw_plant,
)


def run(sim: HullSimulator, command, seconds: float):
    for _ in range(int(round(seconds / sim.dt))):
        state = sim.step(command)
    return state


def test_plant_draws_are_a_pure_function_of_the_seed_and_within_bounds():
    assert draw_plant(7) == draw_plant(7)
    assert draw_plant(7) != draw_plant(8)
    for seed in range(200):
        p = draw_plant(seed)
        ratio = p.to_dict()["ratio_to_model"]
        for names, half in ((MASS_FIELDS, 0.25), (ADDED_MASS_FIELDS, 0.5), (DRAG_FIELDS, 0.5)):
            for n in names:
                assert 1 - half <= ratio[n] <= 1 + half, (seed, n)
        assert all(0.85 <= g <= 1.15 for g in p.vehicle.thruster_gains)
        assert all(0.0 <= d <= 0.05 for d in p.dead_band)
        assert 0.0 <= p.delay <= 0.1
        assert math.hypot(*p.com_offset) <= 0.05
        assert not p.nominal
    # The draws spread over the bounds (not all stuck near the model).
    gains = np.array([draw_plant(s).vehicle.thruster_gains for s in range(200)])
    assert gains.min() < 0.87 and gains.max() > 1.13


@pytest.mark.parametrize("bad", [-1, 1.5, "3", True])
def test_plant_seed_must_be_a_natural_number(bad):
    with pytest.raises(ValueError):
        draw_plant(bad)


def test_the_nominal_plant_is_the_model_bit_for_bit():
    a, b = HullSimulator(x=1.0, yaw=0.3), HullSimulator(x=1.0, yaw=0.3, plant=NOMINAL_PLANT)
    assert NOMINAL_PLANT.nominal
    for _ in range(500):
        sa, sb = a.step([4.0, 1.0, -2.0, 3.0]), b.step([4.0, 1.0, -2.0, 3.0])
    assert (sa.x, sa.y, sa.yaw, sa.u, sa.v, sa.r) == (sb.x, sb.y, sb.yaw, sb.u, sb.v, sb.r)


def test_thruster_gain_scales_the_steady_surge_force():
    f = 4.0
    gain = 1.12
    plant = Plant(dataclasses.replace(VEH, thruster_gains=(gain,) * 4))
    fast = run(HullSimulator(plant=plant), [f] * 4, 60.0)
    ref = run(HullSimulator(), [gain * f] * 4, 60.0)
    assert fast.u == pytest.approx(ref.u, rel=1e-6)


def test_delay_holds_the_thrust_back_by_whole_steps():
    plant = Plant(delay=0.05)
    late, now = HullSimulator(plant=plant), HullSimulator()
    for _ in range(5):
        assert late.step([5.0] * 4).u == 0.0
    now_states = [now.step([5.0] * 4).u for _ in range(20)]
    late_states = [late.step([5.0] * 4).u for _ in range(15)]
    np.testing.assert_allclose(late_states, now_states[:15], rtol=1e-12)


def test_dead_band_swallows_small_commands_and_keeps_full_thrust():
    limit = VEH.max_forward_thrust
    d = 0.05
    assert apply_dead_band(0.02, d, limit) == 0.0  # pulse fraction 0.045 < 0.05
    assert apply_dead_band(limit, d, limit) == pytest.approx(limit)
    assert apply_dead_band(-7.5, d, 7.5) == pytest.approx(-7.5)
    assert 0.0 < apply_dead_band(1.0, d, limit) < 1.0
    sim = HullSimulator(plant=Plant(dead_band=(d,) * 4))
    s = run(sim, [0.02] * 4, 5.0)
    assert (s.x, s.y, s.u) == (0.0, 0.0, 0.0)


def test_centre_of_mass_offset_turns_a_pure_surge_command_and_outputs_base_link():
    plant = Plant(com_offset=(0.0, 0.04))  # centre of mass 4 cm to port
    sim = HullSimulator(plant=plant, x=2.0, y=3.0, yaw=0.4)
    s0 = sim.state
    assert (s0.x, s0.y, s0.yaw) == pytest.approx((2.0, 3.0, 0.4))
    s = run(sim, [4.0] * 4, 10.0)
    # Thrust along +x acting 4 cm to starboard of the centre of mass turns the bow to port.
    assert s.r > 1e-3
    assert run(HullSimulator(), [4.0] * 4, 10.0).r == 0.0


def test_gusts_have_the_stated_variance_and_correlation_time():
    env = EnvironmentConfig(
        wind_speed=5.0, gust_speed_std=1.0, gust_time_constant=4.0, gust_direction_std=0.2
    )
    gusts = GustProcess(env, np.random.default_rng(1))
    h = 0.1
    speeds, dirs = [], []
    for _ in range(100_000):
        wx, wy = gusts.sample(h)
        speeds.append(math.hypot(wx, wy))
        dirs.append(math.atan2(wy, wx))
    speeds = np.array(speeds)
    assert speeds.mean() == pytest.approx(5.0, abs=0.1)
    assert speeds.std() == pytest.approx(1.0, rel=0.1)
    assert np.std(dirs) == pytest.approx(0.2, rel=0.15)
    g = speeds - speeds.mean()
    lag = int(4.0 / h)
    rho = float(np.mean(g[:-lag] * g[lag:]) / np.var(g))
    assert rho == pytest.approx(math.exp(-1.0), abs=0.08)


def test_waves_are_periodic_bounded_and_along_the_wind():
    env = EnvironmentConfig(
        wind_from_deg=270.0, wave_force_amplitude=1.0, wave_moment_amplitude=0.1,
        wave_frequencies=(1.0,),
    )  # fmt: skip
    waves = ShortWaves(env, np.random.default_rng(0))
    t = np.arange(0.0, 10.0, 0.01)
    f = np.array([waves.body_force(ti, 0.0) for ti in t])
    assert np.abs(f[:, 0]).max() == pytest.approx(1.0, rel=1e-3)
    assert np.abs(f[:, 1]).max() < 1e-12  # heading along the waves: no sway force
    assert np.abs(f[:, 2]).max() == pytest.approx(0.1, rel=1e-3)
    np.testing.assert_allclose(f[:100], f[100:200], atol=1e-9)  # 1 Hz
    side = np.array([waves.body_force(ti, -math.pi / 2) for ti in t])
    np.testing.assert_allclose(side[:, 1], f[:, 0], atol=1e-12)  # broadside: all sway


@pytest.mark.parametrize(
    "kwargs",
    [
        {"wave_frequencies": (0.3,)},
        {"wave_frequencies": ()},
        {"gust_speed_std": -1.0},
        {"gust_time_constant": 0.0},
        {"gust_direction_std": 2.0},
        {"wave_force_amplitude": math.nan},
    ],
)
def test_environment_rejects_bad_gust_and_wave_parameters(kwargs):
    with pytest.raises(ValueError):
        EnvironmentConfig(**kwargs)


def test_a_gusty_choppy_lake_moves_an_idle_hull_and_is_seeded():
    env = EnvironmentConfig(
        wind_speed=5.0, gust_speed_std=1.0, gust_direction_std=0.2, wave_force_amplitude=1.0,
        wave_moment_amplitude=0.1,
    )  # fmt: skip
    a = run(HullSimulator(environment=env, seed=3), [0.0] * 4, 20.0)
    b = run(HullSimulator(environment=env, seed=3), [0.0] * 4, 20.0)
    c = run(HullSimulator(environment=env, seed=4), [0.0] * 4, 20.0)
    assert (a.x, a.y, a.yaw) == (b.x, b.y, b.yaw)
    assert (a.x, a.y) != (c.x, c.y)
    assert a.x > 0.5  # blown east
