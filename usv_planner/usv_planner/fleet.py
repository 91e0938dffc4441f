"""Sharing one coverage plan among N boats so that the last boat home is as early as possible.

The plan's tour (``api.Plan``: home -> cells -> home) is cut into N contiguous runs of its
lanes; boat k sails from its own home to the first lane of its run, follows the plan's own path
through the run (its lanes, turns and the transits between its cells, all already collision
free), and returns to its home. Its time is that path's duration at the follower's speed
schedule (``usv_common.energy.estimate_path_energy``: cruise on lanes, slowing at corners).

The split (``split_tour``) is exact for its problem: a DP over (lanes covered, boats used)
minimises the makespan over every cut of the tour into at most N contiguous runs and every
assignment of runs to boats (all permutations of the boats, N <= 4: their homes differ). Its
transit costs are lazy: the straight line home <-> lane end (a lower bound) until the DP's
optimum uses a pair, which is then replaced by the shortest way through free water
(``transit.FreeSpace``); when the optimum uses only true costs it is the true optimum
(``share_plan``). Contiguous runs keep each boat in one stretch of the lake, away from the
others (the separation rule of a fleet), and make the share a slice of a path already planned.

Pure Python (numpy, shapely): no rclpy.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry import LineString, Point

from usv_common.energy import FOLLOWER_LIMITS, SpeedLimits, estimate_path_energy
from usv_planner.api import (
    JOIN_TOLERANCE,
    Plan,
    Segment,
    anchor_point,
    free_space,
)
from usv_planner.transit import FreeSpace

MAX_BOATS = 4
HOME_SPACING_M = 5.0  # boats without listed homes start this far apart
MAX_ITEMS = 1500  # lanes per DP (more are grouped in runs of consecutive lanes)
MAX_LAZY_ROUNDS = 60
SEPARATION_M = 3.0  # hull centre to hull centre, never closer
SCHEDULE_MARGIN_M = 1.5  # kept on top of it in the plan (tracking error, the EKF's error)


@dataclass(frozen=True)
class BoatShare:
    """One boat's part of a fleet plan (map frame, m, s)."""

    index: int  # 0-based boat number (boat1 = 0)
    home: np.ndarray  # (2,)
    path: np.ndarray  # (M, 2): home -> its lanes -> home
    segments: list[Segment]
    lanes: tuple[int, int]  # [first, last) lane numbers of the plan it sweeps
    cells: tuple[int, ...]  # ids of the plan's cells it sweeps (a cell may be shared)
    duration_s: float  # at the follower's speed schedule
    length_m: float


@dataclass(frozen=True)
class FleetShare:
    boats: list[BoatShare]
    makespan_s: float  # the last boat home, s after the start
    lanes: int  # lanes of the plan
    exact: bool  # the split's optimum rests on true transit costs only
    extra: dict = field(default_factory=dict)


# --------------------------------------------------------------------------- the pure split


def block_costs(
    go: np.ndarray, back: np.ndarray, t_start: np.ndarray, t_end: np.ndarray
) -> np.ndarray:
    """Cost (s) of boat k sweeping items a..b: ``go[k, a] + t_end[b] - t_start[a] + back[k, b]``
    as an (N, L, L) array, inf where a > b. ``t_start``/``t_end``: when the whole tour reaches
    item i's start / end (s); ``go``/``back`` (N, L): home k -> item start, item end -> home."""
    n, m = go.shape
    c = (go - t_start[None, :])[:, :, None] + (t_end[None, :] + back)[:, None, :]
    lower = np.tril(np.ones((m, m), dtype=bool), -1)
    c[:, lower] = np.inf
    return c


def split_tour(costs: np.ndarray) -> tuple[float, list[tuple[int, int, int]]]:
    """Min-makespan cut of L ordered items into contiguous runs, at most one per boat.

    ``costs`` (N, L, L): ``block_costs``. Returns (makespan, runs) with runs = (boat, a, b_excl)
    in tour order, idle boats left out. Exact: every permutation of the boats, and for each a DP
    ``best[j][i]`` = least makespan sweeping items 0..i-1 with the first j boats of it.
    """
    n, m, _ = costs.shape
    if m == 0:
        return 0.0, []
    best_value, best_runs = math.inf, []
    seen: set[tuple[int, ...]] = set()
    for perm in itertools.permutations(range(n)):
        if perm in seen:
            continue
        seen.add(perm)
        value, runs = _split_in_order(costs, perm)
        if value < best_value - 1e-9:
            best_value, best_runs = value, runs
    return best_value, best_runs


def _split_in_order(costs: np.ndarray, perm: tuple[int, ...]) -> tuple[float, list]:
    m = costs.shape[1]
    best = np.full(m + 1, np.inf)
    best[0] = 0.0
    choice = []  # per boat: (start index a for each end i, idle mask)
    for k in perm:
        cand = np.maximum(best[:m, None], costs[k])  # [a, b]: runs a..b for boat k
        a_best = np.argmin(cand, axis=0)
        run_value = cand[a_best, np.arange(m)]
        new = best.copy()  # boat k idle
        take = run_value < new[1:] - 1e-12
        new[1:] = np.where(take, run_value, new[1:])
        choice.append((a_best, take))
        best = new
    runs, i = [], m
    for j in range(len(perm) - 1, -1, -1):
        a_best, take = choice[j]
        if i > 0 and take[i - 1]:
            a = int(a_best[i - 1])
            runs.append((perm[j], a, i))
            i = a
    return float(best[m]), runs[::-1]


# --------------------------------------------------------------------------- homes


def home_points(plan: Plan, count: int, listed=(), spacing: float = HOME_SPACING_M) -> np.ndarray:
    """Homes of ``count`` boats (count, 2) m: the ``listed`` ones first (default: the
    mission file's ``usv.home`` list; boat 1 = the mission's home unless listed), then points
    on rings ``spacing`` apart around the first home, in water that keeps the safety distance,
    at least ``spacing`` from every other home and, of those, most nearly across the direction
    to the lanes, then farthest from the plan's path."""
    if not 1 <= count <= MAX_BOATS:
        raise ValueError(f"boats must be 1..{MAX_BOATS}, got {count}")
    if len(listed) == 0 and getattr(plan.mission, "homes", None) is not None:
        listed = plan.mission.homes  # usv.home's list (one home: boat 1's)
    homes = [np.asarray(h, float) for h in listed][:count]
    if not homes:
        homes = [np.asarray(plan.mission.home, float)]
    water = plan.mission.free_water.buffer(-plan.mission.safety_distance)
    # Side by side, across the way to the work: of the free spots on a ring, the one most
    # nearly perpendicular to the direction from the first home to the lanes (so no boat's
    # way out or home passes another's home), then the one farthest from the plan's path.
    route = LineString(plan.path) if len(plan.path) > 1 else Point(plan.path[0])
    origin = homes[0]
    work = plan.lane_region.centroid if not plan.lane_region.is_empty else Point(origin)
    toward = np.asarray(work.coords[0]) - origin
    toward = toward / max(float(np.hypot(*toward)), 1e-9)
    ring = 1
    while len(homes) < count and ring <= 40:
        spots = []
        for step in range(8 * ring):
            angle = 2.0 * math.pi * step / (8 * ring)
            xy = origin + ring * spacing * np.array([math.cos(angle), math.sin(angle)])
            if water.covers(Point(xy)) and all(
                np.hypot(*(xy - h)) >= spacing - 1e-9 for h in homes
            ):
                along = abs(float(np.dot(xy - origin, toward))) / (ring * spacing)
                spots.append((round(along, 1), -route.distance(Point(xy)), step, xy))
        if spots:
            homes.append(min(spots, key=lambda s: s[:3])[3])
        else:
            ring += 1
    if len(homes) < count:
        raise ValueError(f"no room for {count} homes {spacing:g} m apart near home")
    return np.asarray(homes)


# --------------------------------------------------------------------------- the share of a plan


def lane_items(plan: Plan) -> list[Segment]:
    """The plan's lanes in tour order (the units the boats share)."""
    return [s for s in plan.segments if s.kind == "lane"]


def _groups(lanes: list[Segment]) -> list[tuple[int, int]]:
    """Items of the DP as (first lane, last lane) runs: single lanes up to MAX_ITEMS."""
    size = max(1, math.ceil(len(lanes) / MAX_ITEMS))
    return [(i, min(i + size, len(lanes)) - 1) for i in range(0, len(lanes), size)]


class _Transits:
    """Free-water transits home <-> point with their lengths, computed on demand. Boat k's
    transits keep ``keep`` m from every other boat's home (a boat waiting there, before its
    start or after its return, is an obstacle the schedule cannot time away)."""

    def __init__(self, plan: Plan, homes: np.ndarray, keep: float) -> None:
        self.space = free_space(plan.mission, plan.mission.safety_distance)
        self.homes = np.asarray(homes, float).reshape(-1, 2)
        self.keep = keep
        self._spaces: dict[int, FreeSpace] = {}
        self._cache: dict[tuple, np.ndarray] = {}

    def _space(self, boat: int) -> FreeSpace:
        if boat not in self._spaces:
            others = [Point(h).buffer(self.keep) for i, h in enumerate(self.homes) if i != boat]
            space = self.space
            if others and self.keep > 0.0:
                free = self.space.geometry.difference(shapely.union_all(others))
                if not free.is_empty:
                    space = FreeSpace(free)
            self._spaces[boat] = space
        return self._spaces[boat]

    def path(self, boat: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        key = (boat, *np.round(a, 6), *np.round(b, 6))
        if key not in self._cache:
            space = self._space(boat)
            try:
                a_in, ca = anchor_point(space, a)
                b_in, cb = anchor_point(space, b)
                if ca != cb:  # the other homes' discs cut the way: the plain free water
                    raise ValueError("the other homes cut the way")
                middle = space.path_between(a_in, b_in)
            except ValueError:  # PlanningError, or no way through the cut free space
                a_in, _ = anchor_point(self.space, a)
                b_in, _ = anchor_point(self.space, b)
                middle = self.space.path_between(a_in, b_in)
            self._cache[key] = _dedupe(np.vstack([a[None], middle, b[None]]))
        return self._cache[key]

    def length(self, boat: int, a: np.ndarray, b: np.ndarray) -> float:
        p = self.path(boat, a, b)
        return float(np.hypot(*np.diff(p, axis=0).T).sum())


def _dedupe(pts: np.ndarray) -> np.ndarray:
    keep = np.concatenate(([True], np.hypot(*np.diff(pts, axis=0).T) > JOIN_TOLERANCE))
    out = pts[keep]
    return out if len(out) >= 2 else np.vstack([pts[0], pts[-1]])


def share_plan(plan: Plan, homes: np.ndarray, limits: SpeedLimits = FOLLOWER_LIMITS) -> FleetShare:
    """Share ``plan``'s lanes among ``len(homes)`` boats: least makespan (see module doc)."""
    homes = np.asarray(homes, float).reshape(-1, 2)
    n = len(homes)
    if not 1 <= n <= MAX_BOATS:
        raise ValueError(f"boats must be 1..{MAX_BOATS}, got {n}")
    lanes = lane_items(plan)
    if not lanes:
        return _share_from_runs(plan, homes, [], 0, True, limits)
    tau = estimate_path_energy(plan.path, limits=limits).time_at_waypoint
    groups = _groups(lanes)
    first = np.array([lanes[a].start for a, _ in groups])
    last = np.array([lanes[b].end for _, b in groups])
    p_first, p_last = plan.path[first], plan.path[last]
    speed = limits.cruise_speed
    # Lower bounds first: the straight line; the true way through free water once used.
    go = np.hypot(*(p_first[None] - homes[:, None]).transpose(2, 0, 1)) / speed
    back = np.hypot(*(p_last[None] - homes[:, None]).transpose(2, 0, 1)) / speed
    true_go = np.zeros(go.shape, bool)
    true_back = np.zeros(back.shape, bool)
    transits = _Transits(plan, homes, SEPARATION_M + SCHEDULE_MARGIN_M)
    exact = False
    for _ in range(MAX_LAZY_ROUNDS):
        _, runs = split_tour(block_costs(go, back, tau[first], tau[last]))
        stale = False
        for k, a, b in runs:
            if not true_go[k, a]:
                go[k, a] = transits.length(k, homes[k], p_first[a]) / speed
                true_go[k, a] = stale = True
            if not true_back[k, b - 1]:
                back[k, b - 1] = transits.length(k, p_last[b - 1], homes[k]) / speed
                true_back[k, b - 1] = stale = True
        if not stale:
            exact = True
            break
    lane_runs = [(k, groups[a][0], groups[b - 1][1] + 1) for k, a, b in runs]
    return _share_from_runs(plan, homes, lane_runs, len(lanes), exact, limits, transits)


def _share_from_runs(plan, homes, runs, lane_count, exact, limits, transits=None) -> FleetShare:
    lanes = lane_items(plan)
    by_boat = {k: (a, b) for k, a, b in runs}
    boats = []
    for k, home in enumerate(homes):
        if k in by_boat:
            a, b = by_boat[k]
            boats.append(_boat(plan, k, home, lanes, a, b, transits, limits))
        else:  # idle: stays at home
            path = np.vstack([home, home])
            boats.append(BoatShare(k, home, path, [], (0, 0), (), 0.0, 0.0))
    makespan = max((b.duration_s for b in boats), default=0.0)
    return FleetShare(boats, makespan, lane_count, exact)


def _boat(plan, k, home, lanes, a, b, transits, limits) -> BoatShare:
    s0, s1 = lanes[a].start, lanes[b - 1].end
    out = transits.path(k, home, plan.path[s0])
    ret = transits.path(k, plan.path[s1], home)
    body = plan.path[s0 : s1 + 1]
    offset = len(out) - 1 - s0  # plan index i -> boat index i + offset
    segments = [Segment("transit", -1, 0, len(out) - 1, _length(out))]
    for seg in plan.segments:
        if seg.start >= s0 and seg.end <= s1:
            segments.append(
                Segment(seg.kind, seg.cell_id, seg.start + offset, seg.end + offset, seg.length)
            )
    end = s1 + offset
    segments.append(Segment("transit", -1, end, end + len(ret) - 1, _length(ret)))
    segments = [s for s in segments if s.end > s.start]
    path = np.vstack([out, body[1:], ret[1:]])
    cells = tuple(sorted({lanes[i].cell_id for i in range(a, b)}))
    est = estimate_path_energy(path, limits=limits)
    return BoatShare(k, home, path, segments, (a, b), cells, est.duration_s, _length(path))


def _length(p: np.ndarray) -> float:
    return float(np.hypot(*np.diff(p, axis=0).T).sum()) if len(p) > 1 else 0.0


def boat_plan(plan: Plan, share: BoatShare) -> Plan:
    """The Plan one boat follows (its path, segments and cells; stats of its share)."""
    cells = [c for c in plan.cells if c.id in share.cells]
    stats = dict(plan.stats)
    kinds = ("lane", "turn", "transit")
    length = {k: sum(s.length for s in share.segments if s.kind == k) for k in kinds}
    stats.update(
        length_m=share.length_m,
        lane_length_m=length["lane"],
        turn_length_m=length["turn"],
        transit_length_m=length["transit"],
        cells=len(cells),
        lanes=share.lanes[1] - share.lanes[0],
        duration_s=round(share.duration_s, 1),
        fleet_boat=share.index + 1,
        home_m=[float(v) for v in share.home],
    )
    return Plan(
        mission=plan.mission,
        lane_spacing=plan.lane_spacing,
        path=share.path,
        segments=share.segments,
        cells=cells,
        stats=stats,
        unreachable_targets=plan.unreachable_targets,
        lane_region=plan.lane_region,
    )


# --------------------------------------------------------------------------- the schedule

SCHEDULE_STEP_S = 5.0  # start delays are multiples of this
SCHEDULE_MAX_DELAY_S = 600.0


def timed_positions(boat: BoatShare, times: np.ndarray, delay: float, limits=FOLLOWER_LIMITS):
    """Where ``boat`` is at ``times`` (s) when it starts ``delay`` s late: at home before its
    start and after its return, on its path at the follower's speed schedule in between."""
    if len(boat.path) < 2 or boat.duration_s <= 0.0:
        return np.broadcast_to(boat.home, (len(times), 2)).copy()
    tau = estimate_path_energy(boat.path, limits=limits).time_at_waypoint
    local = np.clip(times - delay, 0.0, tau[-1])
    return np.column_stack(
        [np.interp(local, tau, boat.path[:, 0]), np.interp(local, tau, boat.path[:, 1])]
    )


def start_delays(
    share: FleetShare,
    separation: float = SEPARATION_M + SCHEDULE_MARGIN_M,
    step: float = SCHEDULE_STEP_S,
    max_delay: float = SCHEDULE_MAX_DELAY_S,
    dt: float = 1.0,
) -> tuple[list[float], float, float]:
    """Start delays (s) per boat that keep the planned tracks ``separation`` apart.

    Greedy, longest boat first (it keeps delay 0: the makespan's boat): each next boat takes
    the least multiple of ``step`` up to ``max_delay`` at which its planned track stays
    ``separation`` from every boat already scheduled at every instant (``dt`` s apart), or the
    delay with the widest gap if none does. Returns (delays, the planned tracks' least
    distance m, makespan with the delays s)."""
    boats = share.boats
    n = len(boats)
    delays = [0.0] * n
    if n < 2:
        return delays, math.inf, share.makespan_s
    horizon = max(b.duration_s for b in boats) + max_delay + step
    times = np.arange(0.0, horizon + dt, dt)
    order = sorted(range(n), key=lambda k: -boats[k].duration_s)
    placed: list[np.ndarray] = [timed_positions(boats[order[0]], times, 0.0)]
    worst = math.inf
    for k in order[1:]:
        best = (-math.inf, 0.0)
        for d in np.arange(0.0, max_delay + 1e-9, step):
            xy = timed_positions(boats[k], times, float(d))
            gap = min(float(np.min(np.hypot(*(xy - other).T))) for other in placed)
            if gap > best[0] + 1e-9:
                best = (gap, float(d))
            if gap >= separation:
                best = (gap, float(d))
                break
        delays[k] = best[1]
        worst = min(worst, best[0])
        placed.append(timed_positions(boats[k], times, best[1]))
    makespan = max(b.duration_s + d for b, d in zip(boats, delays, strict=True))
    return delays, worst, makespan
