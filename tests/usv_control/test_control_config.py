"""Parameter files of the control nodes: the thesis' gain sets, and the shipped defaults load."""

from __future__ import annotations

import dataclasses

import pytest
import yaml

from support.nodes import CONFIG
from usv_control.follower_node import FollowerNodeConfig
from usv_control.gains import THESIS_EXPERIMENT, THESIS_SIMULATION

TABLE_5_1 = ("eta", "k_f", "k_p", "k_i", "k_d", "k_p_psi", "k_i_psi", "k_d_psi")


def params(name: str, node: str) -> dict:
    doc = yaml.safe_load((CONFIG / name).read_text())
    return doc[f"/**/{node}"]["ros__parameters"]


@pytest.mark.parametrize(
    "name,expected",
    [
        ("gains_sim.yaml", {"eta": 0.5, "k_f": 8.0, "k_p": 20, "k_i": 0, "k_d": 0,
                            "k_p_psi": 5.0, "k_i_psi": 0, "k_d_psi": 0}),
        ("gains_experiment.yaml", {"eta": 0.5, "k_f": 4.0, "k_p": 20, "k_i": 1.0, "k_d": 0,
                                   "k_p_psi": 2.0, "k_i_psi": 0, "k_d_psi": 1.2}),
    ],
)  # fmt: skip
def test_gain_files_hold_the_thesis_table(name, expected):
    p = params(name, "path_follower")
    assert {k: p[k] for k in TABLE_5_1} == expected
    core = THESIS_SIMULATION if "sim" in name else THESIS_EXPERIMENT
    assert {k: getattr(core, k) for k in TABLE_5_1} == expected


@pytest.mark.parametrize("name", ["gains_sim.yaml", "gains_experiment.yaml", "follower.yaml"])
def test_every_parameter_file_is_a_valid_follower_config(name):
    p = params(name, "path_follower")
    known = {f.name for f in dataclasses.fields(FollowerNodeConfig)}
    assert set(p) <= known, f"unknown parameters: {set(p) - known}"
    FollowerNodeConfig(**p)  # validates


def test_allocator_section_of_the_shipped_defaults():
    from usv_control.allocator_node import AllocatorConfig

    p = params("follower.yaml", "thrust_allocator")
    assert set(p) <= {f.name for f in dataclasses.fields(AllocatorConfig)}
    AllocatorConfig(**p)
