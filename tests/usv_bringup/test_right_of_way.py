"""The fleet's run-time give-way rule (usv_bringup.right_of_way), pure."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from usv_bringup.right_of_way import (
    ASIDE_M,
    BoatState,
    GiveWayRule,
    closest_approach,
    give_way,
    head_on,
    on_starboard,
)


def east(x, y, speed=0.5):
    return BoatState(x, y, 0.0, speed, 0.0)


def north(x, y, speed=0.5):
    return BoatState(x, y, math.pi / 2, 0.0, speed)


def test_closest_approach_at_constant_velocity():
    gap, when = closest_approach(east(0.0, 0.0), north(5.0, -5.0), horizon=20.0)
    assert gap < 1e-9 and abs(when - 10.0) < 1e-9
    gap, when = closest_approach(east(0.0, 0.0), east(10.0, 0.0), horizon=20.0)  # same speed
    assert abs(gap - 10.0) < 1e-9 and when == 0.0


def test_crossing_the_boat_with_the_other_on_starboard_gives_way():
    a = east(0.0, 0.0)  # heading east; b comes from the south: on a's starboard side
    b = north(3.0, -3.0)
    assert on_starboard(a, b) and not on_starboard(b, a)
    waits, decided = give_way({"boat1": a, "boat2": b})
    assert set(waits) == {"boat1"} and decided[("boat1", "boat2")] == "boat1"
    # Apart and diverging: nobody waits.
    assert give_way({"boat1": east(0.0, 0.0), "boat2": east(0.0, 20.0)})[0] == {}


def test_a_decision_stands_until_the_pair_is_clear():
    a, b = east(0.0, 0.0), north(3.0, -3.0)
    _, decided = give_way({"boat1": a, "boat2": b})
    # boat1 has stopped to give way; boat2 goes on: boat1 keeps waiting, no role swap.
    stopped = east(0.0, 0.0, speed=0.0)
    waits, decided = give_way({"boat1": stopped, "boat2": north(3.0, -1.0)}, decided)
    assert set(waits) == {"boat1"}
    waits, decided = give_way({"boat1": stopped, "boat2": north(3.0, 8.0)}, decided)
    assert waits == {} and decided == {}


def test_a_boat_that_is_not_moving_or_done_never_gives_way():
    parked = BoatState(5.0, 0.5, 0.0, 0.0, 0.0, active=False)  # done, at its home
    waits, _ = give_way({"boat1": parked, "boat2": east(1.0, 0.0)})
    assert set(waits) == {"boat2"}


def test_both_wait_when_the_one_giving_way_stands_on_the_others_way():
    # boat2 comes from the south (boat1 has it on its starboard side: boat1 gives way) but
    # boat1 has already reached boat2's line: even stopped, it blocks boat2, so boat2 waits too.
    waits, decided = give_way({"boat1": east(0.0, 0.0), "boat2": north(0.5, -3.5)})
    assert set(waits) == {"boat1", "boat2"}
    assert decided[("boat1", "boat2")] == "boat1"


def test_a_parked_boat_stops_the_other_only_for_an_imminent_breach():
    # Boat 1 held at its home; boat 2 leaves its own home 4.7 m away, heading past it: the
    # straight-line prediction over 6 s would come to 2.7 m, but the path curves round it.
    parked = BoatState(0.0, 0.0, 0.0, 0.0, 0.0, active=False)
    leaving = BoatState(-2.5, -4.0, math.pi / 2, 0.0, 0.5)
    assert give_way({"boat1": parked, "boat2": leaving})[0] == {}
    close = BoatState(-2.5, -1.0, math.pi / 2, 0.0, 0.5)  # within 3 s of a 2.5 m pass
    assert set(give_way({"boat1": parked, "boat2": close})[0]) == {"boat2"}


def test_a_drifting_idle_boat_is_kept_clear_of_with_its_drift():
    # Failure corpus case 21: an idle boat (no lanes; now holding its home) that the wind
    # still sets at 0.15 m/s towards a boat going out slowly: their closest approach counts
    # its drift (3.5 - 3 x 0.25 m), so the boat going out waits; at rest it would pass 3.2 m.
    going = east(0.0, 0.0, speed=0.1)
    drifting = BoatState(3.5, 0.0, 0.0, -0.15, 0.0, active=False)
    assert set(give_way({"boat1": going, "boat2": drifting})[0]) == {"boat1"}
    at_rest = dataclasses.replace(drifting, vx=0.0)
    assert give_way({"boat1": going, "boat2": at_rest})[0] == {}


def test_a_boat_waiting_for_a_failed_hull_is_never_let_go_into_it():
    # The 0.38 m pass of the paper lake's kill run: max_wait released a boat into a dead hull.
    rule = GiveWayRule(max_wait=10.0)
    dead = BoatState(0.0, 0.0, 0.0, 0.0, 0.0, active=False, failed=True)
    coming = BoatState(-3.3, 0.0, 0.0, 0.5, 0.0)  # 3.3 m astern of it, sailing at it
    far = dataclasses.replace(coming, x=-4.0)  # its way turns round the hull 3.5 m off it
    assert rule.update(0.0, {"boat1": dead, "boat2": far}) == []
    assert [c[:2] for c in rule.update(0.0, {"boat1": dead, "boat2": coming})] == [
        ("boat2", "pause")
    ]
    for t in (11.0, 100.0, 1000.0):  # long past max_wait: still waiting
        assert rule.update(t, {"boat1": dead, "boat2": coming}) == []
    # Stopped, it may go on (on its way routed round the hull, leading off it); sailing past
    # the hull, or routed round it anew (``forget``), it is not stopped.
    stopped = dataclasses.replace(coming, vx=0.0)
    assert rule.update(1001.0, {"boat1": dead, "boat2": stopped}) == [("boat2", "resume", "clear")]
    passing = BoatState(-3.3, 3.3, 0.0, 0.5, 0.0)
    assert rule.update(1002.0, {"boat1": dead, "boat2": passing}) == []
    rule.update(1003.0, {"boat1": dead, "boat2": coming})
    rule.forget("boat2")
    assert rule.update(1004.0, {"boat1": dead, "boat2": passing}) == []
    # A parked boat that is not failed still lets a long waiter go (it may be on its way).
    rule = GiveWayRule(max_wait=10.0)
    parked = dataclasses.replace(dead, failed=False)
    rule.update(0.0, {"boat1": parked, "boat2": coming})
    assert [c[:2] for c in rule.update(11.0, {"boat1": parked, "boat2": coming})] == [
        ("boat2", "resume")
    ]
    # A boat let go once (another conflict) waits again when it meets a failed hull.
    assert [c[:2] for c in rule.update(12.0, {"boat1": dead, "boat2": coming})] == [
        ("boat2", "pause")
    ]
    # Routed round a failed hull while it gives way to a sailing boat, its follower restarts
    # unpaused on the new way: the next update pauses it again (the decision stands).
    rule = GiveWayRule(max_wait=60.0)
    a, b = east(0.0, 0.0), north(3.0, -3.0)  # boat1 has boat2 on its starboard side
    assert [c[:2] for c in rule.update(0.0, {"boat1": a, "boat2": b})] == [("boat1", "pause")]
    rule.forget("boat1")
    assert [c[:2] for c in rule.update(0.2, {"boat1": a, "boat2": b})] == [("boat1", "pause")]


def _head_on_in_a_corridor(max_wait: float):
    """Two hulls sailing at each other along one 12 m wide corridor (y in [-6, 6] m), each with
    its follower, the rule at 5 Hz as the coordinator applies it (pure: no ROS)."""
    from usv_bringup.fleet_loop import DT, shipped_gains
    from usv_common.vehicle import DEFAULT_VEHICLE
    from usv_control.allocation import ThrustAllocator
    from usv_control.follower import PathFollower, command_follower
    from usv_sim.dynamics import HullSimulator

    gains, rate_hz = shipped_gains()
    ends = {"boat1": ((-20.0, 0.0), (20.0, 0.0)), "boat2": ((20.0, 0.0), (-20.0, 0.0))}
    sims, followers = {}, {}
    for name, (a, b) in ends.items():
        yaw = 0.0 if b[0] > a[0] else math.pi
        sims[name] = HullSimulator(dt=DT, seed=len(sims), x=a[0], y=a[1], yaw=yaw)
        followers[name] = PathFollower(np.array([a, b]), gains, DEFAULT_VEHICLE)
    rule = GiveWayRule(max_wait, water=lambda x, y: abs(y) <= 6.0 and abs(x) <= 30.0)
    allocator = ThrustAllocator(DEFAULT_VEHICLE)
    steps = int(round(1.0 / (rate_hz * DT)))
    least, pauses, commands, t = math.inf, [], [], 0.0
    for cycle in range(int(200.0 * rate_hz)):
        t = cycle / rate_hz
        states = {}
        for name, sim in sims.items():
            s, f = sim.state, followers[name]
            v = s.velocity_map
            states[name] = BoatState(s.x, s.y, s.yaw, v[0], v[1], not f.done)
        if cycle % int(rate_hz / 5.0) == 0:
            for name, command, why in rule.update(t, states):
                s = sims[name].state
                pose = rule.aside.get(name, (s.x, s.y, s.yaw))
                command_follower(followers[name], command, pose if command == "pause" else None)
                commands.append((t, name, command, why))
                if command == "pause":
                    pauses.append((name, pose, (s.x, s.y)))
        a, b = (states[n] for n in ("boat1", "boat2"))
        least = min(least, math.hypot(a.x - b.x, a.y - b.y))
        if all(f.done for f in followers.values()):
            break
        for name, sim in sims.items():
            s = sim.state
            v = s.velocity_map
            out = followers[name].update(t, s.x, s.y, s.yaw, v[0], v[1], s.r)
            forces = allocator.allocate(out.wrench).forces
            for _ in range(steps):
                sim.step(forces)
    return followers, least, pauses, commands, t


def test_a_head_on_meeting_in_a_corridor_is_resolved_by_the_rule_not_by_max_wait():
    a, b = BoatState(-5.0, 0.0, 0.0, 0.5, 0.0), BoatState(5.0, 0.2, math.pi, -0.5, 0.0)
    assert head_on(a, b) and not head_on(a, BoatState(5.0, 0.0, 0.0, 0.5, 0.0))
    followers, least, pauses, commands, t = _head_on_in_a_corridor(max_wait=1000.0)
    assert all(f.done for f in followers.values()), t  # both at the far end
    assert least >= 3.0, least
    # One yields, once: it steps ASIDE_M to its starboard (right of its heading) ...
    ((name, (hx, hy, yaw), (x, y)),) = pauses
    assert name in ("boat1", "boat2")
    assert (hx - x, hy - y) == pytest.approx((ASIDE_M * math.sin(yaw), -ASIDE_M * math.cos(yaw)))
    # ... and went on once they had passed, long before max_wait could release anyone.
    assert not any(why.startswith("waited") for *_, why in commands)
    assert [c[1:] for c in commands if c[2] == "resume"] == [(name, "resume", "clear")]


def test_max_wait_lets_one_of_a_pair_go_at_a_time():
    # Both wait (the one giving way stands on the other's way); max_wait lets one go, the
    # other waits on while it passes (both let go at once crossed at 2.78 m on the paper lake).
    rule = GiveWayRule(max_wait=10.0)
    states = {"boat1": east(0.0, 0.0), "boat2": north(0.5, -3.5)}
    assert {c[:2] for c in rule.update(0.0, states)} == {("boat1", "pause"), ("boat2", "pause")}
    (cmd,) = rule.update(11.0, states)
    assert cmd[1] == "resume" and cmd[2].startswith("waited")
    other = "boat2" if cmd[0] == "boat1" else "boat1"
    assert rule.let_go[cmd[0]] == {other}
    assert rule.update(30.0, states) == []  # the other waits on: the first still passes it


def test_two_boats_both_giving_way_are_resolved_long_before_max_wait():
    # Pond 11 of the failure corpus: boat 1 stopped to give way on boat 3's way, so boat 3
    # waited too, and only max_wait (60 s, restarted by every new way round a drifting dead
    # hull) let one go: 200 s held beside a home. Now the one that waited longer goes after
    # deadlock_wait, routed round the other (the callers' pass), which waits on until it is by.
    rule = GiveWayRule(max_wait=60.0)
    states = {"boat1": east(0.0, 0.0), "boat2": north(0.5, -3.5)}
    assert {c[:2] for c in rule.update(0.0, states)} == {("boat1", "pause"), ("boat2", "pause")}
    stopped = {"boat1": east(0.0, 0.0, speed=0.0), "boat2": north(0.5, -3.5, speed=0.0)}
    for t in (1.0, 2.0, 3.0, 4.0):
        rule.forget("boat2")  # a new way (round a dead hull) pauses it again ...
        assert [c[:2] for c in rule.update(t, stopped)] == [("boat2", "pause")]
    (cmd,) = rule.update(5.2, stopped)  # ... but its wait's clock runs on
    assert cmd[:2] == ("boat1", "resume") and cmd[2].startswith("waited 5 s")
    assert rule.let_go == {"boat1": {"boat2"}}
    # Boat 1 passes (routed round boat 2): boat 2 waits on; boat 1 is not stopped again.
    passing = {"boat1": east(1.0, 0.0), "boat2": stopped["boat2"]}
    assert rule.update(6.0, passing) == []
    # Clear and opening: boat 1's pass is over, the pair judged afresh, boat 2 goes on.
    by = {"boat1": east(5.0, 0.0), "boat2": stopped["boat2"]}
    assert [c[:2] for c in rule.update(12.0, by)] == [("boat1", "resume"), ("boat2", "resume")]
    assert rule.waiting == {} and rule.let_go == {} and rule.decided == {}


def test_a_boat_let_go_is_stopped_again_before_it_breaches():
    # A boat let go past another is no longer held by the pair's decision, but it never sails
    # into the other (pond 11: a boat let go 235 s before passed a boat at its home at 0.49 m).
    rule = GiveWayRule(max_wait=60.0)
    stopped = {"boat1": east(0.0, 0.0, speed=0.0), "boat2": north(0.5, -3.5, speed=0.0)}
    rule.update(0.0, {"boat1": east(0.0, 0.0), "boat2": north(0.5, -3.5)})
    assert rule.update(5.2, stopped)[0][:2] == ("boat1", "resume")
    at_it = BoatState(0.5, -0.3, -math.pi / 2, 0.0, -0.5)  # 3.2 m off, closing at 0.5 m/s
    pause, go = rule.update(6.0, {"boat1": at_it, "boat2": stopped["boat2"]})
    assert pause[:2] == ("boat1", "pause") and "under 3 m of boat2" in pause[2]
    # Both wait again, and the one that waited longer (boat 2, past deadlock_wait) goes.
    assert go[:2] == ("boat2", "resume") and go[2].startswith("waited 6 s")
    assert rule.let_go == {"boat2": {"boat1"}}
    held = {"boat1": dataclasses.replace(at_it, vy=0.0), "boat2": stopped["boat2"]}
    assert rule.update(7.0, held) == []


def test_a_boat_that_fails_while_it_waits_is_never_resumed_by_the_rule():
    # The coordinator stops a failed boat (its PWM neutral): a resume would undo that.
    rule = GiveWayRule(max_wait=60.0)
    rule.update(0.0, {"boat1": east(0.0, 0.0), "boat2": north(0.5, -3.5)})
    assert set(rule.waiting) == {"boat1", "boat2"}
    dead = BoatState(0.0, 0.0, 0.0, 0.0, 0.0, active=False, failed=True)
    commands = rule.update(1.0, {"boat1": dead, "boat2": north(0.5, -3.5, speed=0.0)})
    assert all(boat != "boat1" for boat, *_ in commands), commands
    assert "boat1" not in rule.waiting
