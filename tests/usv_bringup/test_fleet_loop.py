"""The fleet in process (usv_bringup.fleet_loop): the coordinator's share, schedule and
give-way rule over simulated hulls keep every pair of hulls >= 3 m apart on seeded ponds,
measured from the true tracks; and the rule's pause / resume / max_wait over time."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from support.fleet_lakes import pond
from usv_bringup.fleet_loop import run_fleet_loop
from usv_bringup.right_of_way import BoatState, GiveWayRule
from usv_planner import fleet
from usv_planner.api import plan_mission_file
from usv_sim.environment import EnvironmentConfig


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


#: The gusty lake day (config/sim_wind.yaml + sim_gusty.yaml): a healthy boat's push is
#: partly taken by the weather, which the thruster-failure watch must not call a failure.
GUSTY = EnvironmentConfig(
    wind_speed=5.0,
    wind_from_deg=200.0,
    current_velocity=(0.05, 0.0),
    disturbance_std=(0.8, 0.8, 0.1),
    disturbance_bound=(2.4, 2.4, 0.3),
    gust_speed_std=1.0,
    gust_time_constant=8.0,
    gust_direction_std=0.2,
    gust_direction_time_constant=20.0,
    wave_force_amplitude=1.0,
    wave_moment_amplitude=0.1,
    wave_frequencies=(0.7, 1.0, 1.4),
)


@pytest.mark.parametrize(
    ("seed", "boats", "lost", "kind", "weather"),
    [(0, 3, 1, "follower", None), (1, 2, 2, "thrusters", GUSTY)],
)
def test_a_boat_that_fails_is_noticed_and_the_others_sweep_its_lanes(
    tmp_path, seed, boats, lost, kind, weather
):
    plan = plan_mission_file(pond(tmp_path / "pond.geojson", seed))
    with pytest.raises(ValueError):
        run_fleet_loop(plan, boats, fail={boats + 1: (10.0, kind)})
    share = fleet.share_plan(plan, fleet.home_points(plan, boats))
    delays = fleet.start_delays(share)[0]
    at = delays[lost - 1] + 0.5 * share.boats[lost - 1].duration_s  # halfway through its share
    run = run_fleet_loop(plan, boats, seed=seed, environment=weather, fail={lost: (at, kind)})
    failure = run["failures"][f"boat{lost}"]
    assert failure["kind"] == kind and failure["noticed_s"] - failure["at_s"] <= 5.0
    assert list(run["failures"]) == [f"boat{lost}"]  # no healthy boat taken for failed
    # A follower still running is stopped (zero wrench: neutral PWM if the thrusters recover).
    assert failure.get("stopped", kind == "follower") is True
    assert run["reassigned_cells"] >= 1 and run["reassigned_lanes"] >= 1
    assert run["completed"], run["sim_time_s"]  # every other boat home
    assert run["separation_violations"] == 0 and run["min_separation_m"] >= 3.0, (
        run["min_separation_m"],
        run["min_separation_at_s"],
        run["min_separation_pair"],
    )
    # Of the cleanable area less the water round its hull no other boat may come to (3 m):
    # on a pond's small targets that disc alone is up to 10 % of the whole, and where the hull
    # lies at the lanes' ends the water behind it is cut off too (seed 1: 0.96; the bundled
    # lake's figure, >= 0.98, is the bench's: scripts/bench_fleet.py --loop --fail-boat).
    assert run["swept_fraction_clear"] >= 0.95, run["swept_fraction"]
    if weather is not None:  # a dead hull in a 5 m/s wind drifts on (the others keep clear)
        return
    # Its thrust neutral: it coasts to rest, its lanes are re-shared then (the others keep
    # clear of the stretch it may still drift along), and it creeps no farther.
    dead = run["tracks"][f"boat{lost}"]
    after = dead[dead[:, 0] >= failure["reshared_s"]]
    creep = float(np.hypot(*(after[-1, 1:] - after[0, 1:])))
    assert creep < fleet.AT_REST_M_S * fleet.DRIFT_AHEAD_S


def test_a_boat_that_fails_once_the_others_are_home_is_noticed_and_its_lanes_swept(tmp_path):
    # Failure corpus case 1 (scripts/bench_fleet.py --failure-corpus): the schedule holds boat
    # 1 back 160 s, boat 2 is home by ~165 s, boat 1's thrusters die at 265 s. The run ended
    # there before (every boat not yet failed was home) with boat 1's lanes unswept.
    plan = plan_mission_file(pond(tmp_path / "pond.geojson", 1))
    run = run_fleet_loop(plan, 2, seed=1, fail={1: (265.0, "thrusters")})
    failure = run["failures"]["boat1"]
    assert list(run["failures"]) == ["boat1"]
    assert failure["noticed_s"] - failure["at_s"] <= 5.0
    assert run["reassigned_lanes"] >= 1 and run["completed"]
    back_out = run["tracks"]["boat2"]
    back_out = back_out[back_out[:, 0] >= failure["reshared_s"]]
    assert float(np.ptp(back_out[:, 1:], axis=0).max()) > 5.0  # it sailed out again
    assert run["separation_violations"] == 0
    assert run["swept_fraction_clear"] >= 0.98, run["swept_fraction"]


def test_a_boat_with_no_lanes_holds_station_at_its_home_in_the_wind(tmp_path):
    # Failure corpus case 21: a boat the share gave no lanes had no path and no thrust, and
    # drifted downwind onto the home where another was held (0.02 m). Here one lane for two
    # boats; a 2 m/s wind from the north sets boat 2 (5 m north of boat 1's home) onto it: with
    # no thrust it drifted 9.2 m through boat 1's home, and boat 1 came home 87 s late (the
    # rule kept it waiting off the drifting hull). Now it holds station at its home.
    homes = [[-20.0, -10.0], [-20.0, -5.0]]
    lake = pond(tmp_path / "pond.geojson", 0, homes=homes, targets=[(0.0, -12.0, 12.0, -10.0)])
    plan = plan_mission_file(lake)
    share = fleet.share_plan(plan, np.array(homes))
    assert [b.lanes[1] > b.lanes[0] for b in share.boats] == [True, False]
    run = run_fleet_loop(plan, 2, environment=EnvironmentConfig(wind_speed=2.0, wind_from_deg=0))
    assert run["completed"] and run["swept_fraction"] >= 0.98
    idle = run["tracks"]["boat2"]
    assert np.max(np.hypot(idle[:, 1] - homes[1][0], idle[:, 2] - homes[1][1])) < 0.5
    assert run["separation_violations"] == 0 and run["min_separation_m"] >= 3.0
    assert run["makespan_s"] < share.makespan_s + 30.0  # boat 1 not held up


def test_an_idle_share_is_sent_as_a_hold_on_its_home():
    # What the coordinator publishes to a boat with no lanes (fleet.holds): a path its
    # follower is done on at once, holding station at the end point, its home.
    from usv_control.follower import FollowerState, PathFollower

    home = np.array([3.0, -4.0])
    idle = fleet.BoatShare(1, home, np.vstack([home, home]), [], (0, 0), (), 0.0, 0.0)
    path = fleet.holds(idle).path
    assert np.allclose(path[-1], home) and len(path) == 2
    follower = PathFollower(path)
    out = follower.update(0.0, 3.1, -4.0, 0.0, 0.0, 0.0, 0.0)  # it starts at its home
    assert out.done and out.state == FollowerState.HOLDING
    out = follower.update(0.05, 4.0, -4.0, 0.0, 0.0, 0.0, 0.0)  # set 1 m east of it
    assert out.done and out.state == FollowerState.HOLDING
    assert out.wrench[0] < 0.0  # pushes back towards its home (facing east)
    working = dataclasses.replace(idle, lanes=(0, 2))
    assert fleet.holds(working) is working
