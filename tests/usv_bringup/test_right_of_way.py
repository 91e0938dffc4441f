"""The fleet's run-time give-way rule (usv_bringup.right_of_way), pure."""

from __future__ import annotations

import math

from usv_bringup.right_of_way import BoatState, closest_approach, give_way, on_starboard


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
