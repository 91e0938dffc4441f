"""The fleet in process (usv_bringup.fleet_loop): the coordinator's share, schedule and
give-way rule over simulated hulls keep every pair of hulls >= 3 m apart on seeded ponds,
measured from the true tracks; and the rule's pause / resume / max_wait over time."""

from __future__ import annotations

import pytest

from support.fleet_lakes import pond
from usv_bringup.fleet_loop import run_fleet_loop
from usv_bringup.right_of_way import BoatState, GiveWayRule
from usv_planner.api import plan_mission_file


@pytest.mark.parametrize(("seed", "boats"), [(0, 3), (1, 2)])
def test_the_fleet_keeps_its_separation_in_closed_loop(tmp_path, seed, boats):
    # Seed 1: both boats' transits share one corridor past the other's home (a 1.0 m pass
    # and 137 instants under 3 m before the transits kept clear of the other homes).
    plan = plan_mission_file(pond(tmp_path / "pond.geojson", seed))
    run = run_fleet_loop(plan, boats, seed=seed)
    assert run["completed"], run["sim_time_s"]
    assert run["separation_violations"] == 0 and run["min_separation_m"] >= 3.0, (
        run["min_separation_m"],
        run["min_separation_at_s"],
        run["min_separation_pair"],
    )
    assert run["swept_fraction"] >= 0.98
    assert set(run["tracks"]) == {f"boat{k + 1}" for k in range(boats)}


def test_the_rule_pauses_resumes_and_lets_a_long_waiter_go():
    rule = GiveWayRule(max_wait=10.0)
    a = BoatState(0.0, 0.0, 0.0, 0.5, 0.0)  # east; b comes from the south: on a's starboard
    b = BoatState(3.0, -3.0, 1.5708, 0.0, 0.5)
    assert rule.update(0.0, {"boat1": a}) == []  # one boat: nothing to decide
    assert [c[:2] for c in rule.update(0.0, {"boat1": a, "boat2": b})] == [("boat1", "pause")]
    assert rule.update(5.0, {"boat1": a, "boat2": b}) == []  # still waiting
    (cmd,) = rule.update(11.0, {"boat1": a, "boat2": b})
    assert cmd[:2] == ("boat1", "resume") and cmd[2].startswith("waited")
    assert rule.update(12.0, {"boat1": a, "boat2": b}) == []  # let go: not paused again
    far = BoatState(3.0, 30.0, 1.5708, 0.0, 0.5)
    assert [c[:2] for c in rule.update(13.0, {"boat1": a, "boat2": far})] == [("boat1", "resume")]
    with pytest.raises(ValueError):
        GiveWayRule(max_wait=0.0)
