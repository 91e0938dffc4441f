"""System identification core: the manoeuvre sequence and the fit on a perturbed simulated hull."""

from __future__ import annotations

import numpy as np
import pytest

from usv_control.identification import IdentificationData, IdentificationError, identify
from usv_control.manoeuvre import IDENTIFICATION_SEQUENCE, ManoeuvrePlayer, sequence_duration
from usv_sim.dynamics import HullSimulator
from usv_sim.environment import EnvironmentConfig
from usv_sim.plant import DRAG_FIELDS, draw_plant

CHOP = EnvironmentConfig(disturbance_std=(0.4, 0.4, 0.05), disturbance_bound=(1.2, 1.2, 0.15))


def fly(plant, seed=0, noise=0.01):
    """The manoeuvre on ``plant``: commands at 25 Hz, odometry-like velocities with noise."""
    sim = HullSimulator(environment=CHOP, plant=plant, seed=seed)
    player = ManoeuvrePlayer()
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
