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
