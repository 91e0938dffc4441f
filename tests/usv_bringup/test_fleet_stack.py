"""The fleet's node graph (usv_bringup.fleet_stack) and the separation figures of its
evaluation (usv_bringup.fleet_evaluate): pure, no ROS graph."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from support.nodes import MISSIONS
from usv_bringup import fleet_stack
from usv_bringup.fleet_evaluate import min_separation, separation_violations
from usv_bringup.stack import StackOptions


def test_every_boat_gets_its_stack_under_its_namespace(tmp_path):
    options = StackOptions(mission_file=str(MISSIONS / "01_convex_rect.geojson"))
    homes = [(0.0, 0.0), (5.0, 0.0), (0.0, 5.0)]
    nodes = fleet_stack.fleet_nodes(options, homes, tmp_path)
    labels = [fleet_stack.label(n) for n in nodes]
    assert labels[:2] == ["mcap_recorder", "simulator"]  # the recorder first: it misses nothing
    for b in ("boat1", "boat2", "boat3"):
        for name in fleet_stack.BOAT_NODES:
            assert f"{b}.{name}" in labels
    assert "coverage_planner" not in labels and labels[-1] == fleet_stack.COORDINATOR
    sim = nodes[1]
    assert sim.params["boats"] == ["boat1", "boat2", "boat3"]
    assert sim.params["boat_homes"] == [0.0, 0.0, 5.0, 0.0, 0.0, 5.0]
    bridges = [n for n in nodes if n.name == "teensy_bridge"]
    assert len({n.params["device"] for n in bridges}) == 3  # one stand-in each
    topics = nodes[0].params["topics"]
    assert "/boat3/sim/ground_truth" in topics and "/boat1/thrusters/command" in topics
    assert not any(t == "/clock" for t in topics)
    # The boat's parameter files, under /** so that the namespaced node gets them.
    ekf = next(n for n in nodes if fleet_stack.label(n) == "boat2.ekf")
    assert ekf.remaps["__ns"] == "/boat2"
    (merged,) = ekf.params_files
    doc = yaml.safe_load(open(merged))
    assert list(doc) == ["/**"] and doc["/**"]["ros__parameters"]


def test_separation_is_measured_at_common_instants():
    t = np.arange(0.0, 10.0, 0.05)
    a = np.column_stack([t, t, np.zeros_like(t)])
    b = np.column_stack([t, 10.0 - t, np.full_like(t, 2.0)])  # passes a at t = 5, 2 m apart
    c = np.column_stack([t + 0.025, t, np.zeros_like(t)])  # never at a common instant
    d, when, pair = min_separation({"boat1": a, "boat2": b})
    assert (
        d == pytest.approx(2.0, abs=1e-6) and when == pytest.approx(5.0) and pair == "boat1-boat2"
    )
    assert min_separation({"boat1": a, "boat3": c})[0] == np.inf
    assert separation_violations({"boat1": a, "boat2": b}, 3.0) > 0
    assert separation_violations({"boat1": a, "boat2": b}, 1.9) == 0
