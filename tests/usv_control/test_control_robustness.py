"""The robustness bench's in-process loop: the follower on a perturbed hull, fed by the EKF core
on the simulated IMU and RTK GPS (scripts/bench_control.run, feedback "ekf"), as the stack is."""

from __future__ import annotations

import pathlib
import sys
from types import SimpleNamespace

import numpy as np
import pytest

SCRIPTS = pathlib.Path(__file__).resolve().parents[2] / "scripts"
sys.path.insert(0, str(SCRIPTS))

import bench_control as bc  # noqa: E402

from usv_common.geodesy import LocalFrame  # noqa: E402
from usv_sim.plant import draw_plant  # noqa: E402

PATH = np.array([[0.0, 0.0], [6.0, 0.0], [6.0, 2.0], [-2.0, 2.0], [-2.0, 0.0], [0.0, 0.0]])
PLAN = SimpleNamespace(
    path=PATH, mission=SimpleNamespace(home=(0.0, 0.0), frame=LocalFrame(37.459, 126.952))
)


@pytest.mark.parametrize("feedback", ["truth", "ekf"])
def test_the_loop_tracks_a_perturbed_hull_with_either_feedback(feedback):
    gains = bc.load_gains(bc.SHIPPED)
    env = bc.load_environment(bc.ROOT / "config" / "sim.yaml")
    r = bc.run(PLAN, gains, env, seed=2, plant=draw_plant(2), feedback=feedback)
    assert r["done"] and r["end_error_m"] < 0.1
    # Scored independently: ground truth against the planned polyline, walked by progress.
    assert len(r["xte_plan"]) == len(r["track"]) > 100
    assert float(np.sqrt(np.mean(r["xte_plan"] ** 2))) < 0.05
    if feedback == "ekf":
        # The EKF starts with init_position_sigma 5 m: the follower waits (zero wrench, not
        # scored) until the estimate is certain enough, then never stops again.
        assert 0 < r["stopped_cycles"] < 25
    else:
        assert r["stopped_cycles"] == 0


def test_an_unknown_feedback_is_refused():
    with pytest.raises(ValueError, match="feedback"):
        bc.run(PLAN, bc.load_gains(bc.SHIPPED), bc.load_environment(), feedback="gps")
