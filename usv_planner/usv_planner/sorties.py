"""Sorties: a plan cut into trips from home that each come home with the battery's reserve, and
the run-time decision to come home early on the measured state of charge (no ROS here).

The work is the plan's path (home -> cells -> home, map m) and its arc length ``s``. A sortie
cleans ``work[clean_from .. clean_to]``: the planner's shortest free-space transit from home to
``work(clean_from)`` (``FreeSpace.path_between``, the same transits the plan uses), the work up
to a vertex, and the transit home from there (the last sortie ends with the plan's own way home).

``SortiePlanner.split`` is greedy: each sortie runs to the farthest work vertex whose transit
home still fits the sortie budget (``Budget.sortie_wh``: capacity x (1 - reserve), less a
margin for the estimate's error), energies from ``usv_common.energy.estimate_path_energy`` (the
planner's estimate) plus the sortie's phases at home (``SortiePlanner.dock_wh``): the hold
before it while the follower takes it, the turn on the spot from the heading held at home to
its first leg (``turn_on_the_spot``, counted as pi) and the hold after it
(``hold_power``: hotel load and station keeping). After a sortie comes home,
``SortieMission`` re-splits the rest of the work from where cleaning stopped, so the next
sortie starts there.

``EnergyWatch`` is the run-time rule: the state of charge measured at the sortie's start and
now gives the Wh drawn (``BatterySpec.energy_wh``: the OCV curve, so a Wh costs more SoC as
the pack empties), and against the planned energy of the part flown, how many real Wh a
planned Wh costs (wind stronger than planned costs more; ``WATCH_MARGIN`` on top). The boat
turns home when the rest of the sortie at that rate would end below the reserve AND going on
``lookahead_m`` further before the way home would too. So it cleans as long as it can still get
home with the reserve.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from usv_common.energy import (
    CALM_WEATHER,
    DEFAULT_BATTERY,
    DEFAULT_RESERVE,
    FOLLOWER_LIMITS,
    BatterySpec,
    SpeedLimits,
    Weather,
    check_capacity,
    check_reserve,
    estimate_path_energy,
    hold_power,
    turn_on_the_spot,
)
from usv_common.vehicle import DEFAULT_VEHICLE, VehicleModel

#: The estimate came within 4 % of the simulated energy on whole lakes (bench_energy) and 3 %
#: on the small pond's sorties through the full stack (with the turn and the holds at home,
#: ``dock_wh``; 15 % low without them): a sortie is planned to use at most
#: 1 / (1 + ESTIMATE_MARGIN) of the usable energy; EnergyWatch covers what the margin does not.
ESTIMATE_MARGIN = 0.10
#: m the resumed cleaning starts before where it stopped (the follower's rounded-corner arc
#: length is mapped back onto the polyline's; this overlap covers the difference).
RESUME_OVERLAP_M = 1.0
#: The run-time check counts this much more than the measured rate (its later part of the pack).
#: The turn and the holds at home are in each sortie's estimate (``SortiePlanner.dock_wh``).
WATCH_MARGIN = 0.05
#: s the boat holds at home before a sortie (the follower taking the sent sortie after the
#: recharge: 5.6-8.5 sim s measured through the full stack at rtf 20) and after it (the
#: runner's 2 s hold confirmation and its recharge request: 4.4-7.4 s), on the sortie's charge.
HOLD_BEFORE_S = 10.0
HOLD_AFTER_S = 5.0
#: rad the boat may turn on the spot at home before a sortie: it holds the heading of its way
#: home, about the reverse of the way out (measured 155-180 deg): counted as the worst, pi.
HOME_TURN_RAD = math.pi


class SortieError(ValueError):
    """The work cannot be split into sorties with this battery (one-line message)."""


@dataclass(frozen=True)
class Budget:
    """A battery for sorties: capacity (Wh), reserve (fraction of capacity brought home)."""

    capacity_wh: float
    reserve: float = DEFAULT_RESERVE
    margin: float = ESTIMATE_MARGIN

    def __post_init__(self) -> None:
        check_capacity(self.capacity_wh)
        check_reserve(self.reserve)
        if not (math.isfinite(self.margin) and self.margin >= 0.0):
            raise ValueError(f"estimate margin must be >= 0, got {self.margin}")

    @property
    def usable_wh(self) -> float:
        """Wh a sortie may use: capacity x (1 - reserve)."""
        return self.capacity_wh * (1.0 - self.reserve)

    @property
    def sortie_wh(self) -> float:
        """Wh a sortie is planned to use at most (the usable energy less the margin)."""
        return self.usable_wh / (1.0 + self.margin)


def arc_length(path: np.ndarray) -> np.ndarray:
    """Cumulative arc length (m) at each vertex of a polyline (n, 2)."""
    d = np.hypot(*np.diff(path, axis=0).T) if len(path) > 1 else np.zeros(0)
    return np.concatenate(([0.0], np.cumsum(d)))


def point_at(path: np.ndarray, s_vertex: np.ndarray, s: float) -> np.ndarray:
    """The point at arc length ``s`` (m, clipped) of the polyline."""
    s = min(max(s, 0.0), float(s_vertex[-1]))
    return np.array([np.interp(s, s_vertex, path[:, 0]), np.interp(s, s_vertex, path[:, 1])])


#: m: interior vertices closer than this to the last kept one are dropped when a sortie is
#: joined (a transit from a lane end just outside the eroded free space starts with a jog of
#: ~0.1 m to its nearest inside point; the follower circled on it, drawing 2.6 x the plan).
MIN_LEG_M = 0.5


def _join(*parts: np.ndarray) -> np.ndarray:
    """Polylines joined end to start, without repeated points or legs under MIN_LEG_M."""
    pts = np.vstack([p for p in parts if len(p)])
    keep = [0]
    for i in range(1, len(pts) - 1):
        if np.hypot(*(pts[i] - pts[keep[-1]])) >= MIN_LEG_M:
            keep.append(i)
    last = len(pts) - 1
    if last > 0:
        if np.hypot(*(pts[last] - pts[keep[-1]])) < MIN_LEG_M and len(keep) > 1:
            keep.pop()  # the end (home) is kept; the vertex just before it goes
        keep.append(last)
    return pts[keep]


@dataclass(frozen=True, eq=False)
class Sortie:
    """One trip: ``path`` (n, 2) m from home to home, cleaning work[clean_from .. clean_to]
    (arc length on the work path, m) along path[out_length .. out_length + clean length]."""

    path: np.ndarray
    clean_from: float
    clean_to: float
    out_length: float  # m of the sortie's path before its cleaning starts
    energy_wh: float
    duration_s: float
    s_vertex: np.ndarray  # arc length (m) at each vertex of path
    energy_at_vertex: np.ndarray  # planned Wh from the sortie's start to each vertex

    @property
    def length(self) -> float:
        return float(self.s_vertex[-1])

    def planned_wh_at(self, s: float) -> float:
        """Planned Wh from the sortie's start to arc length ``s`` (m)."""
        return float(np.interp(s, self.s_vertex, self.energy_at_vertex))

    def point(self, s: float) -> np.ndarray:
        return point_at(self.path, self.s_vertex, s)

    def work_s(self, s: float) -> float:
        """Arc length on the work path of the sortie's arc length ``s`` (clipped to its
        cleaning): where cleaning stood when the boat was at ``s``."""
        done = min(max(s - self.out_length, 0.0), self.clean_to - self.clean_from)
        return self.clean_from + done


class SortiePlanner:
    """Splits work into sorties for a battery; ``way_home`` and ``home_energy`` from any point.

    ``transit(a, b)`` -> polyline a -> b in free water (the planner's ``FreeSpace.path_between``).
    """

    def __init__(
        self,
        transit: Callable[[np.ndarray, np.ndarray], np.ndarray],
        home: np.ndarray,
        budget: Budget,
        weather: Weather = CALM_WEATHER,
        limits: SpeedLimits = FOLLOWER_LIMITS,
        vehicle: VehicleModel = DEFAULT_VEHICLE,
    ) -> None:
        self.transit = transit
        self.home = np.asarray(home, dtype=float).reshape(2)
        self.budget = budget
        self.weather = weather
        self.limits = limits
        self.vehicle = vehicle
        self._home_cache: dict[tuple[float, float], tuple[np.ndarray, float]] = {}
        hold_w = hold_power(vehicle, weather)
        #: Wh of a sortie's phases at home, not on its path: (before: the hold and the turn on
        #: the spot to the first leg, after: the hold), usv_common.energy's models
        self.dock_wh = (
            hold_w * HOLD_BEFORE_S / 3600.0 + turn_on_the_spot(HOME_TURN_RAD, vehicle, limits)[0],
            hold_w * HOLD_AFTER_S / 3600.0,
        )

    def energy(self, path: np.ndarray):
        return estimate_path_energy(path, self.vehicle, self.limits, self.weather)

    def way_home(self, xy: np.ndarray) -> np.ndarray:
        """The transit (m, 2) from ``xy`` to home."""
        return self._home(xy)[0]

    def home_energy(self, xy: np.ndarray) -> float:
        """Planned Wh of the transit from ``xy`` home."""
        return self._home(xy)[1]

    def _home(self, xy: np.ndarray) -> tuple[np.ndarray, float]:
        xy = np.asarray(xy, dtype=float).reshape(2)
        key = (round(float(xy[0]), 3), round(float(xy[1]), 3))
        hit = self._home_cache.get(key)
        if hit is None:
            if np.hypot(*(xy - self.home)) < 1e-6:
                path = np.array([xy, self.home])
            else:
                path = np.asarray(self.transit(xy, self.home), dtype=float)
            hit = (path, self.energy(path).energy_wh)
            self._home_cache[key] = hit
        return hit

    def _sortie(
        self, work: np.ndarray, s_work: np.ndarray, start_s: float, b: int, last: bool
    ) -> Sortie:
        start = point_at(work, s_work, start_s)
        first = int(np.searchsorted(s_work, start_s, side="right"))
        cleaning = np.vstack([start[None], work[first : b + 1]])
        out = self.way_home(start)[::-1]
        back = np.empty((0, 2)) if last else self.way_home(work[b])
        path = _join(out, cleaning, back)
        est = self.energy(path)
        before, after = self.dock_wh
        at_vertex = before + np.asarray(est.energy_at_waypoint, dtype=float)
        at_vertex[-1] += after
        return Sortie(
            path=path,
            clean_from=start_s,
            clean_to=float(s_work[b]),
            out_length=float(arc_length(out)[-1]),
            energy_wh=float(at_vertex[-1]),
            duration_s=est.duration_s + HOLD_BEFORE_S + HOLD_AFTER_S,
            s_vertex=arc_length(path),
            energy_at_vertex=at_vertex,
        )

    def next_sortie(self, work: np.ndarray, start_s: float = 0.0) -> Sortie:
        """The longest sortie that starts cleaning at work arc length ``start_s`` (m) and
        fits the budget; SortieError if not even the next vertex can be reached."""
        work = np.asarray(work, dtype=float).reshape(-1, 2)
        s_work = arc_length(work)
        total = float(s_work[-1])
        start_s = min(max(start_s, 0.0), total)
        budget = self.budget.sortie_wh
        # Planned energy along the work (from start_s), for the greedy bound; exact per sortie.
        first = int(np.searchsorted(s_work, start_s, side="right"))
        rest = np.vstack([point_at(work, s_work, start_s)[None], work[first:]])
        e_rest = np.asarray(self.energy(rest).energy_at_waypoint, dtype=float)
        e_out = self.home_energy(rest[0]) + sum(self.dock_wh)
        last_vertex = len(work) - 1
        # Candidates: the vertices after start_s whose cleaning alone fits, farthest first.
        fits = np.flatnonzero(e_out + e_rest[1:] <= budget)
        for k in fits[::-1]:
            b = first + int(k)
            is_last = b == last_vertex
            if not is_last and e_out + e_rest[k + 1] + self.home_energy(work[b]) > budget:
                continue
            sortie = self._sortie(work, s_work, start_s, b, is_last)
            if sortie.energy_wh <= budget:
                return sortie
        p = rest[0]
        raise SortieError(
            f"the plan's point ({p[0]:.1f}, {p[1]:.1f}) m cannot be cleaned and left within one "
            f"sortie of {budget:.1f} Wh (battery {self.budget.capacity_wh:g} Wh, reserve "
            f"{self.budget.reserve:.0%}, margin {self.budget.margin:.0%})"
        )

    def split(self, work: np.ndarray, start_s: float = 0.0) -> list[Sortie]:
        """All sorties of the work from arc length ``start_s`` (m), in order."""
        work = np.asarray(work, dtype=float).reshape(-1, 2)
        total = float(arc_length(work)[-1])
        sorties: list[Sortie] = []
        s = start_s
        while s < total - 1e-6 or not sorties:
            sortie = self.next_sortie(work, s)
            sorties.append(sortie)
            if sortie.clean_to <= s + 1e-9 and sortie.clean_to < total - 1e-6:
                raise SortieError(f"no progress at work arc length {s:.1f} m")
            s = sortie.clean_to
        return sorties


@dataclass(frozen=True)
class Decision:
    """What EnergyWatch.check says: go on, or turn home now (with why)."""

    return_home: bool
    wh_per_planned_wh: float  # real Wh one planned Wh costs (measured, >= 1, with the margin)
    predicted_end_wh: float  # Wh above the reserve left at the sortie's end at that rate
    reason: str = ""


@dataclass
class EnergyWatch:
    """The run-time reserve check of one sortie (see the module doc).

    ``start_soc``: measured SoC (0-1) when the sortie started. ``check(s, soc)``: the boat is at
    the sortie's arc length ``s`` (m) with measured SoC ``soc``.
    """

    sortie: Sortie
    planner: SortiePlanner
    start_soc: float
    lookahead_m: float = 10.0
    #: share of the capacity planned (from the baseline) before the measured rate is trusted
    #: over 1 (the plan's)
    learn_after: float = 0.05
    #: m along the sortie where the baseline of the rate is taken: the start (turning on the
    #: spot at home, speeding up) costs energy once, which the plan counts as a lump at home
    #: (``SortiePlanner.dock_wh``), not per metre
    settle_m: float = 5.0
    pack: BatterySpec = DEFAULT_BATTERY  # the OCV curve and cells (the capacity: the budget's)

    def __post_init__(self) -> None:
        base = self.pack
        self.spec = BatterySpec(
            self.planner.budget.capacity_wh,
            base.cells,
            base.nominal_cell_voltage,
            base.cell_ocv,
            base.internal_resistance,
        )
        self.baseline: tuple[float, float] | None = None  # (s m, SoC) the rate counts from

    def above_reserve_wh(self, soc: float) -> float:
        """Wh the pack holds above the reserve at ``soc`` (negative below it)."""
        return self.spec.energy_wh(soc) - self.spec.energy_wh(self.planner.budget.reserve)

    def rate(self, s: float, soc: float) -> float:
        """Real Wh per planned Wh since the baseline (at least 1), with WATCH_MARGIN."""
        if self.baseline is None and s >= min(self.settle_m, self.sortie.length):
            self.baseline = (s, soc)
        if self.baseline is None:
            return 1.0 + WATCH_MARGIN
        s0, soc0 = self.baseline
        planned = self.sortie.planned_wh_at(s) - self.sortie.planned_wh_at(s0)
        if planned < self.learn_after * self.planner.budget.capacity_wh:
            return 1.0 + WATCH_MARGIN
        used = self.spec.energy_wh(soc0) - self.spec.energy_wh(soc)
        return max(1.0, used / planned) * (1.0 + WATCH_MARGIN)

    def check(self, s: float, soc: float) -> Decision:
        rate = self.rate(s, soc)
        left = self.above_reserve_wh(soc)
        end_wh = left - rate * (self.sortie.energy_wh - self.sortie.planned_wh_at(s))
        if end_wh >= 0.0:
            return Decision(False, rate, end_wh)
        # On the way out the question is whether it can clean lookahead_m and come back.
        ahead = min(max(s, self.sortie.out_length) + self.lookahead_m, self.sortie.length)
        go_on = self.sortie.planned_wh_at(ahead) - self.sortie.planned_wh_at(s)
        way_home = self.planner.home_energy(self.sortie.point(ahead)) + self.planner.dock_wh[1]
        home_wh = left - rate * (go_on + way_home)
        if home_wh >= 0.0 and ahead > s:
            return Decision(False, rate, end_wh)
        return Decision(
            True,
            rate,
            end_wh,
            f"SoC {soc:.3f} ({left:.2f} Wh above the reserve {self.planner.budget.reserve:.2f}):"
            f" the rest of the sortie would end {-end_wh:.2f} Wh below it, and going "
            f"{ahead - s:.0f} m further before the way home {max(-home_wh, 0.0):.2f} Wh below "
            f"(measured {rate:.2f} Wh per planned Wh)",
        )


@dataclass
class SortieMission:
    """The sequence of sorties of one mission: what to fly next, where cleaning stopped."""

    planner: SortiePlanner
    work: np.ndarray
    next_s: float = 0.0
    flown: int = 0
    returned_for_energy: int = 0
    log: list[str] = field(default_factory=list)

    @property
    def work_length(self) -> float:
        return float(arc_length(np.asarray(self.work, dtype=float))[-1])

    @property
    def finished(self) -> bool:
        return self.flown > 0 and self.next_s >= self.work_length - 1e-6

    stalled: bool = False  # a sortie turned home before it cleaned anything

    def next_sortie(self) -> Sortie | None:
        """The next sortie from where cleaning stopped (None once the work is done)."""
        if self.finished:
            return None
        return self.planner.next_sortie(self.work, self.next_s)

    def completed(self, sortie: Sortie) -> None:
        """The sortie was flown to its end (home)."""
        self.flown += 1
        self.next_s = max(self.next_s, sortie.clean_to)

    def returned_early(self, sortie: Sortie, s: float, length_ratio: float = 1.0) -> float:
        """The boat turned home at the sortie's arc length ``s`` (the follower's, scaled by
        ``length_ratio`` = polyline length / follower path length); returns where the next
        sortie resumes on the work (m), a little before where cleaning stopped."""
        self.flown += 1
        self.returned_for_energy += 1
        stop = sortie.work_s(s * length_ratio)
        resume = max(stop - RESUME_OVERLAP_M, sortie.clean_from)
        self.stalled = stop <= sortie.clean_from + RESUME_OVERLAP_M
        self.next_s = max(resume, self.next_s)
        return self.next_s


def planner_for_plan(plan, budget: Budget, weather: Weather = CALM_WEATHER) -> SortiePlanner:
    """A SortiePlanner on a usv_planner Plan's free space (its mission and safety distance)."""
    from usv_planner.api import free_space

    space = free_space(plan.mission, plan.mission.safety_distance)
    return SortiePlanner(space.path_between, plan.mission.home, budget, weather)
