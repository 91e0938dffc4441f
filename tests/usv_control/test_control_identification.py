"""System identification core: the manoeuvre sequence and the fit on a perturbed simulated hull."""

from __future__ import annotations

import numpy as np
import pytest

from usv_control.identification import IdentificationData, IdentificationError, identify
from usv_control.manoeuvre import (
    IDENTIFICATION_SEQUENCE,
    SHORT_SEQUENCE,
    ManoeuvrePlayer,
    sequence_duration,
)
from usv_sim.dynamics import HullSimulator
from usv_sim.environment import EnvironmentConfig
from usv_sim.plant import DRAG_FIELDS, draw_plant

CHOP = EnvironmentConfig(disturbance_std=(0.4, 0.4, 0.05), disturbance_bound=(1.2, 1.2, 0.15))


def fly(plant, seed=0, noise=0.01):
    """The short manoeuvre on ``plant`` (the long one costs 5 x the CPU): commands at 25 Hz,
    odometry-like velocities with noise."""
    sim = HullSimulator(environment=CHOP, plant=plant, seed=seed)
    player = ManoeuvrePlayer(SHORT_SEQUENCE)
    rng = np.random.default_rng(seed)
    ct, cf, vt, vel = [], [], [], []
    forces = (0.0,) * 4
    for k in range(int(round(player.duration / sim.dt))):
        if k % 4 == 0:
            forces = player.forces_at(sim.time)
            ct.append(sim.time)
            cf.append(forces)
        s = sim.step(forces)
        if k % 4 == 0:
            vt.append(sim.time)
            vel.append((s.u, s.v, s.r) + rng.normal(0.0, [noise, noise, noise / 2]))
    return IdentificationData.from_series(np.array(ct), np.array(cf), np.array(vt), np.array(vel))


def test_the_player_walks_the_sequence_and_is_idle_outside_it():
    player = ManoeuvrePlayer()
    assert player.duration == pytest.approx(sequence_duration()) and player.duration > 120.0
    assert player.forces_at(-1.0) == (0.0,) * 4 and player.forces_at(player.duration) == (0.0,) * 4
    first_move = IDENTIFICATION_SEQUENCE[1]
    assert player.forces_at(IDENTIFICATION_SEQUENCE[0].duration + 0.1) == first_move.forces
    with pytest.raises(ValueError):
        ManoeuvrePlayer(())


def test_the_long_sequence_holds_each_axis_at_two_levels_each_way_and_names_resolve():
    """The long sequence is the short one, then steady holds: every hold is one axis' pattern
    (surge, sway or yaw), held 20 s or more, at two levels each way. A bad name is refused."""
    from usv_control.manoeuvre import LONG_SEQUENCE, SEQUENCES, SHORT_SEQUENCE
    from usv_control.manoeuvre_node import ManoeuvreConfig

    assert LONG_SEQUENCE[: len(SHORT_SEQUENCE) - 1] == SHORT_SEQUENCE[:-1]
    holds = [s for s in LONG_SEQUENCE if "hold" in s.name and "coast" not in s.name]
    assert holds and all(s.duration >= 20.0 for s in holds)
    for axis in ("surge", "sway", "yaw"):
        levels = {s.forces[2] for s in holds if s.name.startswith(axis)}
        assert len({abs(f) for f in levels}) == 2 and min(levels) < 0.0 < max(levels), axis
    assert sequence_duration(LONG_SEQUENCE) > 3.0 * sequence_duration(SHORT_SEQUENCE)
    assert set(SEQUENCES) == {"short", "long"}
    with pytest.raises(ValueError, match="sequence"):
        ManoeuvreConfig(sequence="nonsense")


@pytest.mark.parametrize("seed", [5])
def test_fit_recovers_drag_and_gains_of_a_perturbed_hull_within_15_percent(seed):
    plant = draw_plant(seed)
    fit = identify(fly(plant, seed), mass=plant.vehicle.mass)  # the boat was weighed
    true = plant.vehicle
    for name in DRAG_FIELDS:
        assert getattr(fit.vehicle, name) == pytest.approx(getattr(true, name), rel=0.15), name
    np.testing.assert_allclose(fit.vehicle.thruster_gains, true.thruster_gains, rtol=0.15)
    assert abs(fit.delay - plant.delay) <= 0.05
    assert max(fit.prediction_nrmse) < 0.5


def test_a_log_without_excitation_is_refused_with_the_reason():
    t = np.arange(0.0, 60.0, 0.04)
    data = IdentificationData.from_series(t, np.zeros((len(t), 4)), t, np.zeros((len(t), 3)))
    with pytest.raises(IdentificationError, match="excite"):
        identify(data)
    with pytest.raises(IdentificationError, match="overlap"):
        IdentificationData.from_series(t[:10], np.zeros((10, 4)), t[:10], np.zeros((10, 3)))


def _true_parameters(plant):
    v = plant.vehicle
    return np.array([
        v.mass + v.added_mass_sway, v.iz + v.added_inertia_yaw, v.drag_lin_surge,
        v.drag_quad_surge, v.drag_lin_sway, v.drag_quad_sway, v.drag_lin_yaw, v.drag_quad_yaw,
        *v.thruster_gains, *plant.dead_band, *plant.com_offset, plant.delay,
    ])  # fmt: skip


def test_the_output_error_model_is_the_simulators_hull_and_sees_a_wrong_drag():
    """Simulated with the TRUE plant's parameters from the true states, the output-error
    model's segments follow the simulator's base_link track (dead bands, delay, lag, gains and
    centre of mass included) to under a centimetre over 10 s; a 20 % wrong sway drag shows."""
    from usv_common.vehicle import DEFAULT_VEHICLE
    from usv_control.output_error import OutputErrorProblem, SensorSeries

    plant = draw_plant(5)
    sim = HullSimulator(environment=EnvironmentConfig(), plant=plant, seed=0)
    player = ManoeuvrePlayer()
    rows, ct, cf = [], [], []
    forces = (0.0,) * 4
    for k in range(int(round(31.0 / sim.dt))):  # the sway steps at two levels and a coast
        t = 53.0 + k * sim.dt
        if k % 4 == 0:
            forces = player.forces_at(t)
            ct.append(sim.time)
            cf.append(forces)
        s = sim.step(forces)
        rows.append((sim.time, s.x, s.y, s.yaw, s.u, s.v, s.r))
    a = np.array(rows)
    sensors = SensorSeries(a[::10, 0], a[::10, 1:3], a[:, 0], a[:, 3], a[:, 6])
    v = plant.vehicle
    problem = OutputErrorProblem(
        np.array(ct), np.array(cf), sensors, v.mass + v.added_mass_surge, DEFAULT_VEHICLE
    )
    assert problem.segments == 3
    start = problem.initial_states(a[:, 0], a[:, 4:7])
    p = _true_parameters(plant)
    sigma = np.concatenate([np.full(len(m[4]), m[5]) for m in problem.meas])
    fixes = 2 * len(problem.meas[0][4])

    def position_error(params):  # m, every fix of every 10 s segment
        return np.abs(problem.residuals(params, start) * sigma)[:fixes]

    assert position_error(p).max() < 0.01, position_error(p).max()
    wrong = p.copy()
    wrong[5] *= 1.2  # quadratic sway drag
    assert position_error(wrong).max() > 5.0 * position_error(p).max()
