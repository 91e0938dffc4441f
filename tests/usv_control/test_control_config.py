"""Parameter files of the control nodes load as valid configs; the defaults are the shipped
tuning, not the thesis controller (tests/usv_bringup/test_params_files.py checks every value)."""

from __future__ import annotations

import dataclasses

import pytest

from support.params import file_params, thesis_gains
from usv_control.avoidance import AvoidanceConfig
from usv_control.follower_node import FollowerNodeConfig
from usv_control.gains import FollowerGains


@pytest.mark.parametrize("name", ["gains_sim.yaml", "gains_experiment.yaml", "follower.yaml"])
def test_every_parameter_file_is_a_valid_follower_config(name):
    p = file_params(name, "path_follower")
    # The follower declares the avoidance layer's config under "avoidance.".
    avoidance = {
        k.removeprefix("avoidance."): v for k, v in p.items() if k.startswith("avoidance.")
    }
    p = {k: v for k, v in p.items() if not k.startswith("avoidance.")}
    known = {f.name for f in dataclasses.fields(FollowerNodeConfig)}
    assert set(p) <= known, f"unknown parameters: {set(p) - known}"
    known_avoidance = {f.name for f in dataclasses.fields(AvoidanceConfig)}
    assert set(avoidance) <= known_avoidance, f"unknown: {set(avoidance) - known_avoidance}"
    FollowerNodeConfig(**p)  # validates
    AvoidanceConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in avoidance.items()})


def test_defaults_are_the_shipped_tuning_not_the_thesis_controller():
    shipped = FollowerGains()
    thesis = thesis_gains("sim")
    # The shipped tuning adds an integral term, yaw damping and the hull-drag feedforward.
    assert shipped.k_i > 0.0 and shipped.k_d_psi > 0.0 and shipped.drag_feedforward == 1.0
    assert thesis.k_i == 0.0 and thesis.k_d_psi == 0.0 and thesis.drag_feedforward == 0.0
    assert (thesis.eta, thesis.k_f, thesis.k_p) == (shipped.eta, shipped.k_f, shipped.k_p)
