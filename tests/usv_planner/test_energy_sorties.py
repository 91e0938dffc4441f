"""Sorties (usv_planner.sorties): the split of a plan for a battery, the run-time return on the
measured state of charge, and the resume where cleaning stopped. Pure: no ROS."""

import math

import numpy as np
import pytest

from support.nodes import ROOT
from usv_common.energy import BatterySpec, Weather
from usv_common.vehicle import DEFAULT_VEHICLE
from usv_planner.api import plan_mission_file
from usv_planner.sorties import (
    HOLD_AFTER_S,
    HOLD_BEFORE_S,
    WATCH_MARGIN,
    Budget,
    EnergyWatch,
    SortieError,
    SortieMission,
    SortiePlanner,
    arc_length,
    planner_for_plan,
)

SMALL_POND = ROOT / "tests" / "data" / "small_pond.geojson"


def straight(a, b):
    """Open water: the transit is the straight line."""
    return np.array([a, b], dtype=float)


def lawnmower(lanes: int = 8, length: float = 40.0, spacing: float = 2.0) -> np.ndarray:
    """home (0, 0) -> boustrophedon lanes from (5, 0) -> home."""
    pts = [[0.0, 0.0]]
    for k in range(lanes):
        y = k * spacing
        xs = (5.0, 5.0 + length) if k % 2 == 0 else (5.0 + length, 5.0)
        pts += [[xs[0], y], [xs[1], y]]
    pts.append([0.0, 0.0])
    return np.array(pts)


def test_budget_refuses_bad_capacity_and_reserve():
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="capacity"):
            Budget(bad)
    for bad in (-0.01, 0.91, math.nan):
        with pytest.raises(ValueError, match="reserve"):
            Budget(10.0, bad)
    b = Budget(100.0, 0.2)
    assert b.usable_wh == pytest.approx(80.0)
    assert b.sortie_wh < b.usable_wh


def test_a_battery_that_covers_the_plan_gives_one_sortie_the_plan_itself():
    work = lawnmower()
    planner = SortiePlanner(straight, work[0], Budget(1000.0))
    sorties = planner.split(work)
    assert len(sorties) == 1
    np.testing.assert_allclose(sorties[0].path, work)
    assert sorties[0].clean_to == pytest.approx(arc_length(work)[-1])


def test_each_sortie_ends_at_home_within_the_budget_and_together_they_cover_the_work():
    work = lawnmower(lanes=10)
    whole = SortiePlanner(straight, work[0], Budget(1000.0)).energy(work).energy_wh
    budget = Budget(whole / 0.8 * 0.4, 0.2)  # usable energy = 40 % of the plan
    planner = SortiePlanner(straight, work[0], budget)
    sorties = planner.split(work)
    assert len(sorties) >= 3
    s = 0.0
    for sortie in sorties:
        np.testing.assert_allclose(sortie.path[0], work[0])
        np.testing.assert_allclose(sortie.path[-1], work[0])
        assert sortie.energy_wh <= budget.sortie_wh + 1e-9
        assert sortie.clean_from == pytest.approx(s)  # the next starts where the last ended
        assert sortie.clean_to > sortie.clean_from
        s = sortie.clean_to
    assert s == pytest.approx(arc_length(work)[-1])


def test_work_too_far_for_the_battery_is_a_one_line_error():
    work = np.array([[0.0, 0.0], [500.0, 0.0], [500.0, 2.0], [0.0, 0.0]])
    planner = SortiePlanner(straight, work[0], Budget(5.0, 0.2))
    with pytest.raises(SortieError) as err:
        planner.split(work)
    assert "\n" not in str(err.value) and "sortie" in str(err.value)


def soc_after(spec: BatterySpec, used_wh: float) -> float:
    """The state of charge of a full pack after ``used_wh`` (bisection on energy_wh)."""
    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if spec.energy_wh(1.0) - spec.energy_wh(mid) < used_wh else (mid, hi)
    return 0.5 * (lo + hi)


def test_the_packs_energy_follows_its_ocv_curve():
    spec = BatterySpec(100.0)
    assert spec.energy_wh(0.0) == 0.0
    assert spec.energy_wh(1.0) == pytest.approx(100.0, rel=0.06)  # nominal 3.7 V x Ah
    # a Wh costs more charge near empty than near full
    assert spec.energy_wh(1.0) - spec.energy_wh(0.9) > spec.energy_wh(0.3) - spec.energy_wh(0.2)


def _one_sortie(lanes: int = 6):
    work = lawnmower(lanes=lanes)
    whole = SortiePlanner(straight, work[0], Budget(1000.0)).energy(work).energy_wh
    capacity = whole / 0.8 * 1.25  # the whole plan in one sortie, with the margin
    planner = SortiePlanner(straight, work[0], Budget(capacity, 0.2))
    (sortie,) = planner.split(work)
    return planner, sortie, BatterySpec(capacity)


def fly(watch, spec, factor: float, until: float):
    """Checks every metre to ``until`` drawing ``factor`` x the plan: the first decision to
    turn home (and where), or the last decision."""
    for s in np.arange(0.0, until + 1e-9, 1.0):
        decision = watch.check(s, soc_after(spec, factor * watch.sortie.planned_wh_at(s)))
        if decision.return_home:
            return decision, s
    return decision, s


def test_the_watch_keeps_going_when_the_rest_fits_and_turns_home_when_it_would_not():
    planner, sortie, spec = _one_sortie()
    half = 0.5 * sortie.length
    # As planned: on at half way, ending above the reserve.
    on_plan, _ = fly(EnergyWatch(sortie, planner, start_soc=1.0), spec, 1.0, half)
    assert not on_plan.return_home and on_plan.predicted_end_wh >= 0.0
    # Twice the planned consumption (a strong wind): the rest would break the reserve.
    windy, where = fly(EnergyWatch(sortie, planner, start_soc=1.0), spec, 2.0, half)
    assert windy.return_home and windy.predicted_end_wh < 0.0 and where < half
    assert windy.wh_per_planned_wh == pytest.approx(2.0 * (1.0 + WATCH_MARGIN), rel=0.02)
    assert "reserve" in windy.reason


def test_the_watch_goes_on_while_it_can_still_get_home_with_the_reserve():
    planner, sortie, spec = _one_sortie()
    decision, _ = fly(EnergyWatch(sortie, planner, start_soc=1.0), spec, 1.5, 0.2 * sortie.length)
    assert decision.predicted_end_wh < 0.0  # the whole sortie would not fit ...
    assert not decision.return_home  # ... but the boat is near home with plenty left


def test_the_watch_turns_home_in_time_to_bring_the_reserve_home():
    """Flown at 1.4 x the plan: where the watch turns, the way home at that rate still ends
    above the reserve."""
    planner, sortie, spec = _one_sortie()
    watch = EnergyWatch(sortie, planner, start_soc=1.0)
    for s in np.arange(0.0, sortie.length, 1.0):
        soc = soc_after(spec, 1.4 * sortie.planned_wh_at(s))
        if watch.check(s, soc).return_home:
            break
    else:
        pytest.fail("the watch never turned home")
    home_wh = 1.4 * planner.home_energy(sortie.point(s))
    assert watch.above_reserve_wh(soc) - home_wh >= 0.0
    assert s > sortie.out_length  # it cleaned first


def test_a_mission_resumes_where_cleaning_stopped_and_finishes():
    work = lawnmower(lanes=8)
    whole = SortiePlanner(straight, work[0], Budget(1000.0)).energy(work).energy_wh
    planner = SortiePlanner(straight, work[0], Budget(whole / 0.8 * 0.6, 0.2))
    mission = SortieMission(planner, work)
    first = mission.next_sortie()
    # Turned home two thirds into its cleaning (e.g. the wind): the next starts there.
    s_stop = first.out_length + 0.66 * (first.clean_to - first.clean_from)
    resume = mission.returned_early(first, s_stop)
    assert first.clean_from < resume < first.clean_to
    assert resume == pytest.approx(first.work_s(s_stop) - 1.0, abs=1e-6)
    second = mission.next_sortie()
    assert second.clean_from == pytest.approx(resume)
    flown = [first, second]
    mission.completed(second)
    while (nxt := mission.next_sortie()) is not None:
        flown.append(nxt)
        mission.completed(nxt)
        assert len(flown) < 10
    assert mission.finished and mission.returned_for_energy == 1
    assert mission.next_s == pytest.approx(arc_length(work)[-1])


def test_sorties_on_a_planned_pond_use_the_planners_transits():
    plan = plan_mission_file(SMALL_POND)
    whole = plan.stats["energy_wh"]
    # 60 % of the plan and of 1 Wh more per sortie: the pond's far end is ~23 m from home,
    # and its round trip with the holds and the turn at home (SortiePlanner.dock_wh) takes
    # ~1 Wh (the plan itself is 1.9-2.5 Wh), so a share of the plan alone might not clean a
    # metre there; one sortie still cannot take the whole plan.
    budget = Budget((whole + 1.0) / 0.8 * 0.6, 0.2)
    planner = planner_for_plan(plan, budget)
    sorties = planner.split(plan.path)
    assert len(sorties) >= 2
    for sortie in sorties:
        assert sortie.energy_wh <= budget.sortie_wh + 1e-9
        np.testing.assert_allclose(sortie.path[-1], plan.mission.home, atol=1e-6)
    # in wind the same battery needs at least as many sorties
    windy = planner_for_plan(plan, budget, Weather(5.0, 0.0))
    assert len(windy.split(plan.path)) >= len(sorties)


def test_a_sortie_that_turns_home_before_cleaning_is_flagged_as_stalled():
    work = lawnmower(lanes=8)
    whole = SortiePlanner(straight, work[0], Budget(1000.0)).energy(work).energy_wh
    mission = SortieMission(SortiePlanner(straight, work[0], Budget(whole, 0.2)), work)
    first = mission.next_sortie()
    mission.completed(first)
    second = mission.next_sortie()
    mission.returned_early(second, 0.5 * second.out_length)  # still on its way out
    assert mission.stalled and mission.next_s == pytest.approx(second.clean_from)


def test_the_start_of_a_sortie_is_not_taken_for_its_rate():
    """Turning on the spot at home costs energy the plan does not count: the rate is measured
    from settle_m on, so a costly start does not send the boat home."""
    planner, sortie, spec = _one_sortie()
    watch = EnergyWatch(sortie, planner, start_soc=1.0)
    start_cost = 0.03 * spec.capacity_wh  # 3 % of the pack before the boat gets going
    for s in np.arange(0.0, 0.6 * sortie.length, 1.0):
        used = (start_cost if s > 0 else 0.0) + sortie.planned_wh_at(s)
        decision = watch.check(s, soc_after(spec, used))
        assert not decision.return_home, (s, decision)
    assert decision.wh_per_planned_wh == pytest.approx(1.0 + WATCH_MARGIN, rel=0.01)


def test_a_sorties_estimate_counts_its_turn_and_holds_at_home():
    """Beyond its path: the hold before it, the turn on the spot to the first leg, and the
    hold after it, all on the sortie's charge (in energy_wh and its duration)."""
    work = lawnmower(lanes=2)
    planner = SortiePlanner(straight, work[0], Budget(1000.0))
    sortie = planner.split(work)[0]
    path = planner.energy(sortie.path)
    before, after = planner.dock_wh
    hotel_s = DEFAULT_VEHICLE.hotel_power / 3600.0
    assert before > HOLD_BEFORE_S * hotel_s and after > HOLD_AFTER_S * hotel_s
    assert sortie.energy_wh == pytest.approx(path.energy_wh + before + after)
    assert sortie.duration_s == pytest.approx(path.duration_s + HOLD_BEFORE_S + HOLD_AFTER_S)
    assert sortie.planned_wh_at(0.0) == pytest.approx(before)  # spent at home, before s = 0
    assert sortie.planned_wh_at(sortie.length) == pytest.approx(sortie.energy_wh)
