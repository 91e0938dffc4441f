"""Path follower core: bad input, closed loop on a lawnmower (test plant), corners, end hold."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from control_plant import HullPlant, lawnmower, run_closed_loop

from support.params import thesis_gains
from usv_control.allocation import ThrustAllocator
from usv_control.follower import FollowerState, PathFollower, predict_pose
from usv_control.gains import FollowerGains
from usv_control.path import polyline_cross_track

THESIS_SIMULATION = thesis_gains("sim")  # Table 5.1a
THESIS_EXPERIMENT = thesis_gains("experiment")  # Table 5.1b


@pytest.mark.parametrize(
    "path,reason",
    [
        ([], "empty"),
        ([[2.0, 3.0]], "1 point"),
        ([[2.0, 3.0]] * 5, "fewer than 2 distinct"),
        ([[0, 0], [1, math.nan]], "not finite"),
    ],
)
def test_unusable_path_gives_zero_wrench_and_fault(path, reason):
    f = PathFollower(path, THESIS_SIMULATION)
    out = f.update(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert out.state == FollowerState.FAULT
    np.testing.assert_array_equal(out.wrench, 0.0)
    assert reason in out.message and not out.done
    assert f.halt("stale").state == FollowerState.FAULT


def test_path_with_repeated_points_is_followed():
    f = PathFollower([[0, 0], [0, 0], [10, 0], [10, 0]], THESIS_SIMULATION)
    out = f.update(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert out.state == FollowerState.FOLLOWING
    assert out.path_length == pytest.approx(10.0)


def test_non_finite_odometry_stops_and_recovers():
    f = PathFollower([[0, 0], [10, 0]], THESIS_SIMULATION)
    assert f.update(0.0, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0).state == FollowerState.FOLLOWING
    for bad in (
        (0.02, math.nan, 0, 0, 0, 0, 0),
        (0.04, 0, 0, 0, math.inf, 0, 0),
        (math.nan, 0, 0, 0, 0, 0, 0),
    ):
        out = f.update(*bad)
        assert out.state == FollowerState.STOPPED
        np.testing.assert_array_equal(out.wrench, 0.0)
        assert "not finite" in out.message
    out = f.update(0.06, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0)
    assert out.state == FollowerState.FOLLOWING and np.any(out.wrench != 0)


def test_halt_gives_zero_wrench_and_resets_integrators():
    gains = dataclasses.replace(THESIS_SIMULATION, k_i=1.0)
    f = PathFollower([[0, 0], [10, 0]], gains)
    for i in range(20):
        f.update(i * 0.02, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0)
    assert np.any(f.tracker.integral_v != 0)
    out = f.halt("odometry stale (0.6 s)")
    assert out.state == FollowerState.STOPPED and "stale" in out.message
    np.testing.assert_array_equal(out.wrench, 0.0)
    np.testing.assert_array_equal(f.tracker.integral_v, 0.0)


def test_clock_jumping_back_does_not_break_the_loop():
    f = PathFollower([[0, 0], [10, 0]], THESIS_SIMULATION)
    f.update(5.0, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0)
    out = f.update(1.0, 0.0, 0.1, 0.0, 0.0, 0.0, 0.0)  # sim restarted
    assert out.state == FollowerState.FOLLOWING and np.all(np.isfinite(out.wrench))


def test_gains_are_validated():
    with pytest.raises(ValueError, match="eta"):
        FollowerGains(eta=0.0)
    with pytest.raises(ValueError, match="k_p"):
        FollowerGains(k_p=-1.0)
    with pytest.raises(ValueError, match="end_speed"):
        FollowerGains(eta=0.2, end_speed=0.3)


LAWN = lawnmower(3, 10.0, 2.0)


def closed_loop(gains, disturbance=(0.0, 0.0)):
    f = PathFollower(LAWN, gains)
    plant = HullPlant(disturbance_map=disturbance)
    track, outs = run_closed_loop(f, ThrustAllocator(), plant, 400.0)
    return f, plant, track, outs


def test_closed_loop_follows_lanes_and_turns_and_ends_holding_at_the_end():
    f, plant, track, outs = closed_loop(THESIS_SIMULATION)
    xte = polyline_cross_track(LAWN, track)
    assert outs[-1].done and outs[-1].state == FollowerState.HOLDING
    assert math.sqrt(np.mean(xte**2)) < 0.03
    # Corners: never more than the rounding bound plus a few cm off the plan (lanes 2 m apart).
    assert xte.max() < f.path.corner_deviation + 0.05
    assert np.hypot(*(plant.pose[:2] - LAWN[-1])) < 0.05
    progress = np.array([o.progress for o in outs])
    assert np.all(np.diff(progress) > -0.01) and progress[-1] == pytest.approx(1.0, abs=0.02)


def test_closed_loop_no_overshoot_into_the_next_lane_in_a_side_push():
    # 1.5 N northwards: the push is towards the next lane on every lane.
    f, plant, track, outs = closed_loop(THESIS_EXPERIMENT, disturbance=(0.0, 1.5))
    xte = polyline_cross_track(LAWN, track)
    assert outs[-1].done
    assert xte.max() < 0.15
    assert all(o.waypoint in range(len(LAWN) - 1) for o in outs)
    assert np.hypot(*(plant.pose[:2] - LAWN[-1])) < 0.1
    # Holding the heading of the last leg; these gains damp yaw (k_d_psi > 0).
    last = LAWN[-1] - LAWN[-2]
    assert abs(math.remainder(plant.pose[2] - math.atan2(last[1], last[0]), 2 * math.pi)) < 0.05


def test_closed_loop_drives_a_dead_end_spur_and_carries_on():
    # Out along a spur to its tip, back along it, then on to the next lane (planner spurs).
    path = np.array([[0.0, 0.0], [10.0, 0.0], [4.0, 0.0], [4.0, 2.0], [10.0, 2.0]])
    f = PathFollower(path, THESIS_SIMULATION)
    plant = HullPlant()
    track, outs = run_closed_loop(f, ThrustAllocator(), plant, 200.0)
    assert outs[-1].done
    # The tip was reached (within the search's reach of the sharp corner plus a little).
    assert track[:, 0].max() > 10.0 - 0.1
    assert polyline_cross_track(path, track).max() < 0.1
    assert np.hypot(*(plant.pose[:2] - path[-1])) < 0.05


def test_predict_pose_moves_the_odometry_to_now():
    x, y, yaw = predict_pose(1.0, 2.0, 0.5, 0.4, -0.2, 0.1, 0.25)
    assert (x, y, yaw) == pytest.approx((1.1, 1.95, 0.525))
    assert predict_pose(1.0, 2.0, 0.5, 0.4, -0.2, 0.1, 0.0) == (1.0, 2.0, 0.5)


#: The paper lake's plan near (63.2, -16.1) at 15c9b8c, moved to the origin: a lane, a 1.95 m
#: turn south, a 0.35 m boundary leg east, then the next lane back west over that leg's line.
HAIRPIN = np.array(
    [[-11.0, 0.0], [0.0, 0.0], [-0.02, -1.95], [0.33, -1.95], [-10.67, -1.86], [-10.33, -3.81]]
)


def test_closed_loop_takes_a_hairpin_whose_leg_is_too_short_to_turn_on():
    # The way back lies on the short leg's line: the nearest point used to flip back to that
    # leg and the boat shuttled at its tip for ever. A sharp corner passed is never gone back
    # over, so the hairpin is taken at once, without the no-progress rule.
    gains = dataclasses.replace(FollowerGains(), progress_timeout=0.0)
    f = PathFollower(HAIRPIN, gains)
    plant = HullPlant(x=-11.0, y=0.0)
    track, outs = run_closed_loop(f, ThrustAllocator(), plant, 150.0)
    assert outs[-1].done, f"stuck at s = {outs[-1].along_track:.2f} m of {f.length:.2f} m"
    assert not f.advanced
    along = np.array([o.along_track for o in outs])
    tip = f.path.sharp_corners[0]
    after = along[np.argmax(along > tip) :]
    assert np.all(after >= tip)  # never back over the tip once past it
    assert polyline_cross_track(HAIRPIN, track).max() < 0.4


def circling(f, centre, radius, duration, rate_hz=25.0, period=20.0):
    """Feed ``f`` a boat circling ``centre`` (map m) at ``radius`` m for ``duration`` s."""
    outs = []
    for k in range(int(duration * rate_hz)):
        t = k / rate_hz
        a = 2.0 * math.pi * t / period
        w = 2.0 * math.pi / period
        x, y = centre[0] + radius * math.cos(a), centre[1] + radius * math.sin(a)
        vx, vy = -radius * w * math.sin(a), radius * w * math.cos(a)
        outs.append(f.update(t, x, y, a + 0.5 * math.pi, vx, vy, w))
    return outs


def test_a_waypoint_the_boat_circles_without_reaching_is_passed_after_the_timeout():
    # A dead-end spur's tip (a sharp corner) the boat circles 0.4 m short of: the search does
    # not look past the tip until the progress reaches it, so the progress never grows.
    path = np.array([[0.0, 0.0], [10.0, 0.0], [4.0, 0.0], [4.0, 2.0], [10.0, 2.0]])
    gains = dataclasses.replace(FollowerGains(), progress_timeout=20.0, progress_distance=0.5)
    f = PathFollower(path, gains)
    outs = circling(f, (9.0, 0.0), 0.6, 19.0)
    assert not f.advanced and all(o.along_track < 10.0 for o in outs)
    outs += circling(f, (9.0, 0.0), 0.6, 45.0)[len(outs) :]
    assert f.advanced, "the follower never gave up on the tip"
    start, end = f.advanced[0]
    assert 10.0 < end <= start + gains.search_ahead + gains.progress_distance
    said = [o.message for o in outs if o.message.startswith("no progress")]
    assert said and "near waypoint 1: advanced" in said[0]
    # The progress never goes back before what it advanced to.
    first = next(i for i, o in enumerate(outs) if o.message.startswith("no progress"))
    assert all(o.along_track >= end - 1e-9 for o in outs[first + 1 :])


def test_no_progress_rule_is_off_while_paused_and_at_zero_timeout():
    path = np.array([[0.0, 0.0], [10.0, 0.0]])
    off = PathFollower(path, dataclasses.replace(FollowerGains(), progress_timeout=0.0))
    for k in range(2000):  # 80 s standing still at the start
        off.update(k / 25.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert not off.advanced
    f = PathFollower(path, dataclasses.replace(FollowerGains(), progress_timeout=5.0))
    f.hold_pose = (0.0, 0.0, 0.0)  # paused (command_follower "pause")
    for k in range(500):
        f.update(k / 25.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert not f.advanced


def test_a_boat_that_cannot_reach_the_end_is_done_after_the_timeout():
    # Held 1 m short of the end (inside the search's reach, outside the arrival radius).
    path = np.array([[0.0, 0.0], [10.0, 0.0]])
    f = PathFollower(path, dataclasses.replace(FollowerGains(), progress_timeout=5.0))
    outs = [f.update(k / 25.0, 9.0, 0.4, 0.0, 0.0, 0.0, 0.0) for k in range(25 * 12)]
    assert outs[-1].done and outs[-1].state == FollowerState.HOLDING
    assert any("at the end of the path" in o.message for o in outs)
