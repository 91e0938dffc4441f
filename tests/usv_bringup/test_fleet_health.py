"""The coordinator's watch over its boats (usv_bringup.fleet_health): a follower gone quiet and
a boat that does not progress while commanded are noticed, once; paused, held and finished
boats are not failures."""

from __future__ import annotations

import pytest

from usv_bringup.fleet_health import FailureWatch, HealthConfig


def _feed(watch, boat, t, x, working=True, yaw=0.0):
    watch.heard(boat, t, working)
    watch.pose(boat, t, x, 0.0, yaw)


def test_a_quiet_follower_is_noticed_within_its_stale_time_once():
    watch = FailureWatch(HealthConfig(stale_s=2.0))
    t = 0.0
    while t <= 10.0:  # both sail at 0.5 m/s
        _feed(watch, "boat1", t, 0.5 * t)
        _feed(watch, "boat2", t, 0.5 * t)
        assert watch.update(t) == []
        t = round(t + 0.2, 6)
    while t <= 12.4 + 1e-9:  # boat2's follower is gone at 10 s
        _feed(watch, "boat1", t, 0.5 * t)
        noticed = watch.update(t)
        if noticed:
            break
        t = round(t + 0.2, 6)
    assert [b for b, _ in noticed] == ["boat2"] and "no follower status" in noticed[0][1]
    assert 12.0 < t <= 12.4
    _feed(watch, "boat1", t + 0.2, 0.5 * (t + 0.2))
    assert watch.update(t + 0.2) == [] and list(watch.failed) == ["boat2"]  # noticed once


def test_no_progress_while_commanded_is_a_failure_paused_or_turning_is_not():
    watch = FailureWatch(HealthConfig(stall_s=3.0, stall_m=0.3, stall_rad=0.3))
    for i in range(60):  # 12 s: boat1 paused in place, boat2 turns on the spot, boat3 sails
        t = 0.2 * i
        _feed(watch, "boat1", t, 0.0, working=False)
        _feed(watch, "boat2", t, 0.0, yaw=0.2 * t)
        _feed(watch, "boat3", t, 0.5 * t)
        assert watch.update(t) == []
    noticed = []
    for i in range(60, 100):  # boat3's thrusters die at 12 s: it stops dead at x = 6 m
        t = 0.2 * i
        _feed(watch, "boat3", t, 6.0)
        _feed(watch, "boat1", t, 0.0, working=False)
        _feed(watch, "boat2", t, 0.0, yaw=0.2 * t)
        noticed += [(t, b, why) for b, why in watch.update(t)]
    assert [(b, "no progress" in why) for _, b, why in noticed] == [("boat3", True)]
    assert 14.0 <= noticed[0][0] <= 15.3  # within its stall time of the stop


def test_a_follower_that_died_while_held_is_noticed_at_its_start():
    watch = FailureWatch(HealthConfig(stale_s=2.0))
    watch.heard("boat2", 0.0, working=False)  # held at home by the schedule, then silent
    assert watch.update(30.0) == []  # not due yet: no verdict
    watch.due("boat2")  # its scheduled start
    assert [b for b, _ in watch.update(30.2)] == ["boat2"]


def test_bad_thresholds_are_refused():
    with pytest.raises(ValueError):
        HealthConfig(stale_s=0.0)
    with pytest.raises(ValueError):
        HealthConfig(stall_m=float("nan"))


def _hull_run(watch, boat, seconds, thrust_works, headwind=0.0, t0=0.0, u0=0.5, dt=0.04):
    """A boat on a lane under a PI speed controller (0.5 m/s) with the watch's hull model;
    ``thrust_works`` False: its thrusters give nothing (the controller pushes harder).
    ``headwind`` N against it. Returns the sim s the watch noticed it failed (or None)."""
    h = watch.hull
    u, f, integral = u0, 0.0, 2.9
    t = t0
    noticed = None
    while t < t0 + seconds:
        error = 0.5 - u
        integral += 0.8 * error * dt
        command = max(min(2.9 + 6.0 * error + integral, 35.0), -25.0)
        f += min(dt / h.lag_s, 1.0) * ((command if thrust_works else 0.0) - f)
        dl, dq = h.drag_surge
        u += dt * (f - headwind - (dl + dq * abs(u)) * u) / h.m_surge
        t = round(t + dt, 9)
        watch.heard(boat, t, True)
        watch.effort(boat, t, command, 0.0, u, 0.0)
        if noticed is None and any(b == boat for b, _ in watch.update(t)):
            noticed = t
    return noticed


def test_a_hull_that_does_not_answer_its_thrusters_is_noticed_while_it_still_coasts():
    watch = FailureWatch()
    assert _hull_run(watch, "boat1", 30.0, thrust_works=True) is None
    noticed = _hull_run(watch, "boat1", 10.0, thrust_works=False, t0=30.0)
    assert noticed is not None and noticed - 30.0 <= 5.0  # the 5 s
    assert "does not answer its commands" in watch.failed["boat1"][1]
    # Still moving when noticed: the old test (no progress in 3 s) waited for it to stop.
    assert noticed - 30.0 < 4.5


def test_a_headwind_that_slows_a_healthy_boat_is_not_a_failure():
    watch = FailureWatch()
    # 3 N against it (twice the 5 m/s gusty day's wind on this hull), its speed sagging.
    assert _hull_run(watch, "boat2", 60.0, thrust_works=True, headwind=3.0) is None
    gains = [g for _, g, _ in watch.response("boat2", 60.0)]
    assert gains and min(gains) > 0.35
