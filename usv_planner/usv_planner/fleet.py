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

import dataclasses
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
    lane_ids: tuple[int, ...] = ()  # the plan's lane of each of its lane segments, in path
    # order (() = ``range(*lanes)``: a first share's one run); a boat that took lanes over
    # sweeps the rest of its own, then those: not one run

    def plan_lanes(self) -> tuple[int, ...]:
        """The plan's lane numbers of its lane segments, in the order it sweeps them."""
        return self.lane_ids or tuple(range(*self.lanes))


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

    def __init__(self, plan: Plan, homes: np.ndarray, keep: float, avoid=()) -> None:
        self.space = free_space(plan.mission, plan.mission.safety_distance)
        if avoid:  # (geometry, radius m) no boat comes nearer: a failed hull
            free = self.space.geometry.difference(
                shapely.union_all([g.buffer(r) for g, r in avoid])
            )
            if not free.is_empty:
                self.space = FreeSpace(free)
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
    cut = [(k, groups[a][0], groups[b - 1][1] + 1) for k, a, b in runs]
    return _share_from_runs(plan, homes, cut, len(lanes), exact, limits, transits)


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


HOLD_LEG_M = 0.1  # m: a hold path's one leg, well inside the follower's arrival radius


def hold_path(home: np.ndarray, heading: float = 0.0) -> np.ndarray:
    """(2, 2) map m: the path of a boat with no work (no lanes in the share), one leg of
    ``HOLD_LEG_M`` ending at its home along ``heading`` (rad, CCW from +x). Shorter than the
    follower's arrival radius, so its follower is done at once and holds station at the end
    point, its home (an idle hull with no thrust drifts downwind onto the others' homes)."""
    end = np.asarray(home, float)[:2]
    back = HOLD_LEG_M * np.array([math.cos(heading), math.sin(heading)])
    return np.vstack([end - back, end])


def holds(boat: BoatShare) -> BoatShare:
    """``boat`` as it is sent (its follower's path): an idle share (no lanes) as its home's
    ``hold_path``, any other as it is."""
    if boat.lanes[1] > boat.lanes[0]:
        return boat
    return dataclasses.replace(boat, path=hold_path(boat.home))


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
    return BoatShare(
        k, home, path, segments, (a, b), cells, est.duration_s, _length(path), tuple(range(a, b))
    )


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


# --------------------------------------------------------------------------- a boat that fails

FAILED_KEEP_M = SEPARATION_M + 0.5  # the others' paths keep this from a failed hull (at rest)
DETOUR_STEP_M = 0.5  # resolution of a path's detour round a failed hull
AT_REST_M_S = 0.05  # a failed hull slower than this has come to rest: its lanes are re-shared
DRIFT_WAIT_S = 30.0  # or after this long adrift (wind), with its drift ahead kept clear
DRIFT_AHEAD_S = 20.0  # the stretch it may still drift along: its velocity times this
REROUTE_AT_M = SEPARATION_M + 0.25  # a way that comes this near a failed hull as it is now
# is routed round it again (at FAILED_KEEP_M: it drifts 0.25 m towards the way first)
PASS_AHEAD_M = 60.0  # a boat let go past others that wait is routed round them this far ahead
DETOUR_AHEAD_M = 20.0  # a way is routed round a failed hull only this far ahead of the boat
# (40 s at the cleaning speed): a hull adrift will be elsewhere by the time the boat gets
# farther, and lanes cut round where it lay then would stay unswept for nothing


def _lane_segments(boat: BoatShare) -> list[Segment]:
    return [s for s in boat.segments if s.kind == "lane"]


def unfinished_lanes(boat: BoatShare, waypoint: int) -> tuple[int, ...]:
    """The plan's lanes of ``boat``'s share not yet swept when it is on the leg from its path's
    vertex ``waypoint`` (the follower's ``waypoint``), in the order it would sweep them (a boat
    that took lanes over: the rest of its own, then those): the lane it is on counts as
    unswept (it is swept again whole)."""
    ids = boat.plan_lanes()
    return tuple(i for i, s in zip(ids, _lane_segments(boat), strict=True) if waypoint < s.end)


def _rest(
    boat: BoatShare, waypoint: int, position: np.ndarray, end: int
) -> tuple[np.ndarray, list[Segment]]:
    """The boat's path from ``position`` (on the leg from vertex ``waypoint``) to its vertex
    ``end``, with its segments re-indexed."""
    w = max(int(waypoint), 0)
    pts = np.vstack([position[None], boat.path[w + 1 : end + 1]])
    segments = []
    for s in boat.segments:
        if s.end > w and s.start < end:
            start, stop = max(s.start - w, 0), min(s.end, end) - w
            segments.append(Segment(s.kind, s.cell_id, start, stop, _length(pts[start : stop + 1])))
    return pts, segments


def rest_of_sweep(
    boat: BoatShare, waypoint: int, position: np.ndarray
) -> tuple[np.ndarray, list[Segment]]:
    """The boat's own path from ``position`` (on the leg from vertex ``waypoint``) to the end
    of its last lane, with its segments re-indexed; just ``position`` once its lanes are done."""
    position = np.asarray(position, float).reshape(2)
    lanes = _lane_segments(boat)
    if not lanes or waypoint >= lanes[-1].end:
        return position[None], []
    return _rest(boat, waypoint, position, lanes[-1].end)


def _assemble(pieces: list[tuple[str, int, np.ndarray]]) -> tuple[np.ndarray, list[Segment]]:
    """One path and its segments from consecutive pieces (kind, cell id, points), each piece
    starting where the last ended."""
    path, segments = [pieces[0][2][:1]], []
    n = 0
    for kind, cell, pts in pieces:
        if len(pts) < 2:
            continue
        path.append(pts[1:])
        segments.append(Segment(kind, cell, n, n + len(pts) - 1, _length(pts)))
        n += len(pts) - 1
    return np.vstack(path), segments


def detour(
    path: np.ndarray,
    segments: list[Segment],
    hull,
    radius: float,
    space: FreeSpace,
    within: float = math.inf,
) -> tuple[np.ndarray, list[Segment]]:
    """``path`` with every stretch that comes within ``radius`` m of ``hull`` (a shapely
    geometry: a point, or the stretch it may still drift along), entered within ``within`` m
    along it, replaced by the shortest way round it through ``space`` (free water, the hull's
    surroundings cut out here), each detour keeping the segment of the point where it leaves
    the path."""
    out, new_segments, _ = _detour(path, segments, hull, radius, space, within)
    return out, new_segments


def _ahead(path: np.ndarray, within: float) -> np.ndarray:
    """The first ``within`` m of ``path`` (its points up to there and the point there)."""
    if not math.isfinite(within) or len(path) < 2:
        return path
    line = LineString(path)
    if line.length <= within:
        return path
    arc = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))))
    n = int(np.searchsorted(arc, within, side="right"))
    end = np.asarray(line.interpolate(within).coords[0])
    return np.vstack([path[:n], end[None]])


def _detour(
    path, segments, hull, radius, space, within=math.inf
) -> tuple[np.ndarray, list[Segment], list[int]]:
    """``detour``, and which of ``segments`` are left (indices; one wholly within ``radius`` is
    gone)."""
    if len(path) < 2 or LineString(_ahead(path, within)).distance(hull) >= radius:
        return path, segments, list(range(len(segments)))
    pts, owner = [], []
    for k, s in enumerate(segments):  # densified where it matters, each point with its segment
        piece = path[s.start : s.end + 1]
        if LineString(piece).distance(hull) < radius + DETOUR_STEP_M:
            piece = np.asarray(shapely.segmentize(LineString(piece), DETOUR_STEP_M).coords, float)
        first = 0 if not pts else 1
        pts.extend(piece[first:])
        owner.extend([k] * (len(piece) - first))
    pts = np.asarray(pts)
    inside = shapely.distance(shapely.points(pts), hull) < radius
    if math.isfinite(within):  # only the stretches entered within ``within`` m
        arc = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))))
        entered = inside & ~np.concatenate(([False], inside[:-1]))
        run = np.cumsum(entered)  # which stretch inside each point is in (1-based)
        late = np.flatnonzero(entered & (arc > within))
        if len(late):
            inside &= run < run[late[0]]
    free = space.geometry.difference(hull.buffer(radius * 0.98, quad_segs=16))
    around = FreeSpace(free) if not free.is_empty else space
    # Round the hull along the edge of what it keeps clear (sweeping as near it as allowed),
    # the shorter way that stays in free water.
    ring = np.asarray(hull.buffer(radius * 1.01, quad_segs=16).exterior.coords, float)[:-1]
    water = space.geometry.buffer(1e-3)
    out_pts, out_owner, i = [], [], 0
    while i < len(pts):
        if not inside[i] or i == 0:
            out_pts.append(pts[i])
            out_owner.append(owner[i])
            i += 1
            continue
        j = i
        while j < len(pts) and inside[j]:
            j += 1
        if j == len(pts):  # the path ends in the disc (its home): leave it
            out_pts.extend(pts[i:])
            out_owner.extend(owner[i:])
            break
        way = _round_the_hull(ring, out_pts[-1], pts[j], water)
        if way is None:  # the ring runs aground: the shortest way round through free water
            try:
                a, _ = anchor_point(around, out_pts[-1])
                b, _ = anchor_point(around, pts[j])
                way = around.path_between(a, b)[1:-1]
            except ValueError:  # no way round at all: straight on
                way = np.zeros((0, 2))
        out_pts.extend(way)
        out_owner.extend([owner[i - 1]] * len(way))
        i = j
    out = np.asarray(out_pts)
    keep = np.concatenate(([True], np.hypot(*np.diff(out, axis=0).T) > JOIN_TOLERANCE))
    out, kept_owner = out[keep], np.asarray(out_owner)[keep]
    new_segments, kept = [], []
    for k, s in enumerate(segments):
        idx = np.flatnonzero(kept_owner == k)
        if len(idx) == 0:
            continue
        start = int(idx[0]) - (1 if idx[0] > 0 else 0)  # joined to the last piece's end
        end = int(idx[-1])
        if end > start:
            piece = out[start : end + 1]
            new_segments.append(Segment(s.kind, s.cell_id, start, end, _length(piece)))
            kept.append(k)
    return out, new_segments, kept


def _round_the_hull(ring: np.ndarray, a: np.ndarray, b: np.ndarray, water) -> np.ndarray | None:
    """The ring's vertices from the one nearest ``a`` to the one nearest ``b``, the shorter
    way of the two that stays in ``water``; None if neither does."""
    i = int(np.argmin(np.hypot(*(ring - a).T)))
    j = int(np.argmin(np.hypot(*(ring - b).T)))
    n = len(ring)
    forward = ring[[(i + k) % n for k in range((j - i) % n + 1)]]
    backward = ring[[(i - k) % n for k in range((i - j) % n + 1)]]
    for way in sorted((forward, backward), key=len):
        if water.covers(LineString(np.vstack([a, way, b]))):
            return way
    return None


def _share(k, home, path, segments, ids, cells, limits) -> BoatShare:
    """A boat's share on ``path`` whose lane segments sweep the plan's lanes ``ids``."""
    est = estimate_path_energy(path, limits=limits)
    span = (min(ids), max(ids) + 1) if ids else (0, 0)
    return BoatShare(k, home, path, segments, span, cells, est.duration_s, _length(path), ids)


def _detoured(
    boat: BoatShare, hull, keep: float, space: FreeSpace, limits, within: float = DETOUR_AHEAD_M
) -> BoatShare:
    """``boat`` with its path ``detour``-ed ``keep`` m round ``hull`` over its first ``within``
    m (a lane wholly within that is left unswept: it is no longer among its lanes)."""
    lane_at = {
        k: n for n, k in enumerate(k for k, s in enumerate(boat.segments) if s.kind == "lane")
    }
    ids = boat.plan_lanes()
    path, segments, kept = _detour(boat.path, boat.segments, hull, keep, space, within)
    left = tuple(ids[lane_at[k]] for k in kept if k in lane_at)
    return _share(boat.index, boat.home, path, segments, left, boat.cells, limits)


def drift_hull(xy: np.ndarray, drift: np.ndarray | None = None):
    """A failed hull as the others keep clear of it (shapely, map m): its point, or the
    stretch ``drift`` (m) it may still drift along."""
    xy = np.asarray(xy, float).reshape(2)
    drift = np.zeros(2) if drift is None else np.asarray(drift, float).reshape(2)
    return LineString([xy, xy + drift]) if np.hypot(*drift) > 1e-6 else Point(xy)


def lane_runs(ids: list[int]) -> list[tuple[int, int]]:
    """Plan lanes (ascending) as runs [first, last) of consecutive lanes."""
    runs: list[tuple[int, int]] = []
    for i in ids:
        if runs and runs[-1][1] == i:
            runs[-1] = (runs[-1][0], i + 1)
        else:
            runs.append((i, i + 1))
    return runs


def _tour_times(path, items, ids, tau, speed) -> tuple[np.ndarray, np.ndarray]:
    """When a tour through ``items`` (the plan's lanes ``ids``, ascending) reaches each one's
    start and end (s): the plan's own times within a run of consecutive lanes, a straight
    transit at ``speed`` across a gap (lanes swept already)."""
    t0, t1 = np.empty(len(items)), np.empty(len(items))
    shift = 0.0
    for n, (seg, i) in enumerate(zip(items, ids, strict=True)):
        if n and i != ids[n - 1] + 1:
            gap = float(np.hypot(*(path[seg.start] - path[items[n - 1].end]))) / speed
            shift = t1[n - 1] + gap - tau[seg.start]
        t0[n], t1[n] = tau[seg.start] + shift, tau[seg.end] + shift
    return t0, t1


@dataclass(frozen=True)
class Reshare:
    """The unfinished lanes of a failed boat given to the others (``usv_planner.fleet``)."""

    failed: int  # 0-based boat number
    lanes: tuple[int, ...]  # the plan's lanes it had not swept (its own and any it took over)
    cells: tuple[int, ...]  # their cells
    boats: dict[int, BoatShare]  # boat -> its new path from where it is now (its own rest,
    # then the lanes it takes over, then home; a boat only routed round the failed hull: its
    # rest and home); boats whose way is unchanged are left out
    makespan_s: float  # from now, the last of the boats taking work over home
    delays: dict[int, float] = field(default_factory=dict)  # boat -> s to hold where it is
    # first (``start_delays`` over every boat's way from now: what the split could not avoid)


def reshare_failed(
    plan: Plan,
    share: FleetShare,
    failed: int,
    failed_xy: np.ndarray,
    progress: dict[int, tuple[np.ndarray, int]],
    drift: np.ndarray | None = None,
    keep: float = FAILED_KEEP_M,
    limits: SpeedLimits = FOLLOWER_LIMITS,
) -> Reshare:
    """Give boat ``failed``'s unswept lanes to the others by the share's own rule (the least
    makespan: contiguous runs, ``split_tour``), each taking its run after the rest of its own.

    ``failed_xy``: where the failed hull lies (m, map), ``drift`` (m) how far it may still
    drift (default none); every new path keeps ``keep`` m from that stretch (transits through
    free water without it, lanes detoured round it: the water there stays unswept), and a boat
    taking nothing over whose way passes it is routed round it too. ``progress``: boat ->
    (position (2,) m, the follower's waypoint on its own share's path) for every boat still
    able to sail (idle and finished boats too: waypoint past their lanes) and the failed one.
    A failed boat that had taken lanes over (a second failure) gives up the rest of its own
    and those alike. Of the split over all the others and each single one, the fastest whose
    planned tracks from now keep ``SEPARATION_M + SCHEDULE_MARGIN_M`` apart is taken."""
    hull = drift_hull(failed_xy, drift)
    ids = sorted(unfinished_lanes(share.boats[failed], progress[failed][1]))
    lanes = lane_items(plan)
    cells = tuple(sorted({lanes[i].cell_id for i in ids}))
    survivors = sorted(k for k in progress if k != failed)
    if not ids or not survivors:
        return Reshare(failed, tuple(ids), cells, {}, 0.0)
    homes = np.array([bs.home for bs in share.boats])
    transits = _Transits(plan, homes, SEPARATION_M + SCHEDULE_MARGIN_M, [(hull, keep)])
    rests = {k: rest_of_sweep(share.boats[k], progress[k][1], progress[k][0]) for k in survivors}
    own = {k: unfinished_lanes(share.boats[k], progress[k][1]) for k in survivors}
    # The DP's boats are the survivors: each starts from the end of its own rest, that late.
    sub = [lanes[i] for i in ids]
    groups = _groups(sub)
    tau = estimate_path_energy(plan.path, limits=limits).time_at_waypoint
    speed = limits.cruise_speed
    t_start, t_end = _tour_times(plan.path, sub, ids, tau, speed)
    t_first = t_start[[a for a, _ in groups]]
    t_last = t_end[[e for _, e in groups]]
    p_first = plan.path[[sub[a].start for a, _ in groups]]
    p_last = plan.path[[sub[e].end for _, e in groups]]
    start = np.array([rests[k][0][-1] for k in survivors])
    late = np.array(
        [estimate_path_energy(rests[k][0], limits=limits).duration_s for k in survivors]
    )
    sh = homes[survivors]
    go = late[:, None] + np.hypot(*(p_first[None] - start[:, None]).transpose(2, 0, 1)) / speed
    back = np.hypot(*(p_last[None] - sh[:, None]).transpose(2, 0, 1)) / speed
    true_go = np.zeros(go.shape, bool)
    true_back = np.zeros(back.shape, bool)

    def split(boats: list[int]) -> list[tuple[int, int, int]]:
        for _ in range(MAX_LAZY_ROUNDS):
            _, runs = split_tour(block_costs(go[boats], back[boats], t_first, t_last))
            runs = [(boats[j], a, e) for j, a, e in runs]
            stale = False
            for j, a, e in runs:
                k = survivors[j]
                if not true_go[j, a]:
                    go[j, a] = late[j] + transits.length(k, start[j], p_first[a]) / speed
                    true_go[j, a] = stale = True
                if not true_back[j, e - 1]:
                    back[j, e - 1] = transits.length(k, p_last[e - 1], homes[k]) / speed
                    true_back[j, e - 1] = stale = True
            if not stale:
                return runs
        return runs

    def taken_over(k: int, run_ids: list[int]) -> BoatShare:
        runs = lane_runs(run_ids)
        taken = _taken_over(plan, share.boats[k], rests[k], own[k], lanes, runs, transits, limits)
        return _detoured(taken, hull, keep, transits.space, limits)

    def build(runs) -> dict[int, BoatShare]:
        return {
            survivors[j]: taken_over(survivors[j], ids[groups[a][0] : groups[e - 1][1] + 1])
            for j, a, e in runs
        }

    # The least makespan over all the survivors, unless their planned tracks from now would
    # meet (two boats on neighbouring lanes at once): then the fastest single boat whose
    # track keeps clear of the others', then the fastest single boat (the rule's to resolve).
    ahead = {k: _rest_of_path(share.boats[k], *progress[k][::-1]) for k in survivors}
    rerouted = {}  # boats taking nothing over whose way still passes the failed hull
    for k in survivors:
        if len(ahead[k]) > 1 and LineString(_ahead(ahead[k], DETOUR_AHEAD_M)).distance(hull) < keep:
            rerouted[k] = taken_over(k, [])
            ahead[k] = rerouted[k].path
    options = [build(split(list(range(len(survivors)))))]
    options += sorted(
        (build(split([j])) for j in range(len(survivors))),
        key=lambda o: max(s.duration_s for s in o.values()),
    )
    chosen = None
    for option in options:
        paths = [option[k].path if k in option else ahead[k] for k in survivors]
        if _planned_gap(paths, limits) >= SEPARATION_M + SCHEDULE_MARGIN_M:  # the schedule's
            chosen = option
            break
    new = chosen if chosen is not None else options[1]
    new = {**{k: v for k, v in rerouted.items() if k not in new}, **new}
    ways = [
        new[k]
        if k in new
        else BoatShare(k, homes[k], ahead[k], [], (0, 0), (), _duration(ahead[k], limits), 0.0)
        for k in survivors
    ]
    delays, _, _ = start_delays(FleetShare(ways, 0.0, 0, True))
    held = {k: d for k, d in zip(survivors, delays, strict=True)}
    makespan = max((s.duration_s + held[k] for k, s in new.items()), default=0.0)
    return Reshare(failed, tuple(ids), cells, new, makespan, held)


def route_round(
    boat: BoatShare,
    waypoint: int,
    position: np.ndarray,
    hull,
    space: FreeSpace,
    trigger: float = REROUTE_AT_M,
    keep: float = FAILED_KEEP_M,
    limits: SpeedLimits = FOLLOWER_LIMITS,
    within: float = DETOUR_AHEAD_M,
) -> BoatShare | None:
    """``boat``'s way from ``position`` (on the leg from vertex ``waypoint``) to its home,
    detoured ``keep`` m round ``hull`` (``drift_hull``: a failed hull where it is now) if its
    next ``within`` m pass within ``trigger`` m of it; None if they do not (or it is home)."""
    position = np.asarray(position, float).reshape(2)
    w = max(int(waypoint), 0)
    if w >= len(boat.path) - 1:
        return None
    ahead = np.vstack([position[None], boat.path[w + 1 :]])
    if LineString(_ahead(ahead, within)).distance(hull) >= trigger:
        return None
    pts, segments = _rest(boat, w, position, len(boat.path) - 1)
    rest = _share(
        boat.index, boat.home, pts, segments, unfinished_lanes(boat, w), boat.cells, limits
    )
    return _detoured(rest, hull, keep, space, limits, within)


def waypoint_on(boat: BoatShare, segment: int, position: np.ndarray) -> int:
    """The vertex of ``boat.path`` that starts the leg the boat is on: the leg of its segment
    ``segment`` (the follower's ``segment_index``; out of range: the whole path) nearest to
    ``position`` (m, map). Not from the follower's arc length: it follows a path smoothed at
    the corners, shorter by up to tens of metres after many turns."""
    if 0 <= segment < len(boat.segments):
        lo, hi = boat.segments[segment].start, boat.segments[segment].end
    else:
        lo, hi = 0, len(boat.path) - 1
    if hi <= lo:
        return lo
    a, b = boat.path[lo:hi], boat.path[lo + 1 : hi + 1]
    d = b - a
    t = np.clip(np.einsum("ij,ij->i", position - a, d) / np.maximum((d * d).sum(1), 1e-12), 0, 1)
    return lo + int(np.argmin(np.hypot(*(a + t[:, None] * d - position).T)))


REVISIT_CLEAR_M = FAILED_KEEP_M + 1.0  # a lane piece skipped round a hull is swept once
# every failed hull (with the stretch it may drift along) is this far from it
REVISIT_MIN_M = 1.0  # shorter skipped pieces are not worth a way back
REVISIT_MAX = 2  # times a plan lane's skipped pieces are gone back for (a hull drifting to
# and fro over them must not keep a boat out forever)


class KeepClear:
    """The ways of the boats still sailing kept clear of failed hulls as they drift (pure; at
    the coordinator's rule rate): a failed hull is no boat that will move out of the way.

    A way routed round a hull leaves the lane stretches it cut unswept (``skipped``: boat ->
    [(plan lane, cell, points)]). A hull adrift moves on: once a boat has swept its own lanes
    and every failed hull is ``REVISIT_CLEAR_M`` from some of its skipped stretches, its way
    home goes by them (``revisits``: how many ways back were given)."""

    def __init__(
        self, plan: Plan, limits: SpeedLimits = FOLLOWER_LIMITS, homes: np.ndarray | None = None
    ) -> None:
        self.plan = plan
        self.limits = limits
        self._space: FreeSpace | None = None
        # The ways back keep the share's distance from the other boats' homes (a boat home
        # already waits there): the boats' homes (m, map), boat k's at row k.
        self._transits = (
            _Transits(plan, homes, SEPARATION_M + SCHEDULE_MARGIN_M) if homes is not None else None
        )
        self.skipped: dict[str, list[tuple[int, int, np.ndarray]]] = {}
        self.revisits = 0
        self._gone_back: dict[int, int] = {}  # plan lane -> times its pieces were gone back for
        self.went_back: set[str] = set()  # boats given a way back in the last ``reroutes``

    @property
    def space(self) -> FreeSpace:
        if self._space is None:
            self._space = free_space(self.plan.mission, self.plan.mission.safety_distance)
        return self._space

    def reroutes(
        self,
        boats: dict[str, tuple[BoatShare, int, np.ndarray]],
        hulls: list[tuple[np.ndarray, np.ndarray]],
        within: float = DETOUR_AHEAD_M,
        revisit: bool = True,
    ) -> dict[str, BoatShare]:
        """Boats whose way (boat -> (share, the follower's waypoint on it, position m)) passes
        within ``REROUTE_AT_M`` of a failed hull in its next ``DETOUR_AHEAD_M`` (``hulls``:
        (position m, velocity m/s), kept clear along the ``DRIFT_AHEAD_S`` it may drift) ->
        their new way from where they are, round it (``route_round``). Also for a boat let
        go past others that wait (``hulls``: where they hold station, ``within`` its way
        until it is past them; ``revisit`` False: ``hulls`` are not the failed ones). With
        ``revisit``, a boat done with its own lanes goes back for its skipped stretches that
        are clear of ``hulls`` (``revisits``)."""
        out = {}
        self.went_back = set()
        for name, (share, waypoint, position) in boats.items():
            base, w = share, waypoint
            back = self._revisit(name, share, waypoint, position, hulls) if revisit else None
            if back is not None:
                base, w = back, 0
                out[name] = back
                self.went_back.add(name)
            new = None
            for xy, velocity in hulls:
                hull = drift_hull(xy, np.asarray(velocity, float) * DRIFT_AHEAD_S)
                way, at = (new, 0) if new is not None else (base, w)
                routed = route_round(
                    way, at, position, hull, self.space, limits=self.limits, within=within
                )
                if routed is not None:
                    self._note_skipped(name, way, at, position, routed)
                    new = routed
            if new is not None:
                out[name] = new
        return out

    def _note_skipped(
        self, name: str, old: BoatShare, waypoint: int, position: np.ndarray, new: BoatShare
    ) -> None:
        """Record the stretches of ``old``'s lanes ahead that ``new`` no longer sweeps."""
        cover = LineString(new.path).buffer(0.25 * self.plan.lane_spacing)
        w = max(int(waypoint), 0)
        for lane, seg in zip(old.plan_lanes(), _lane_segments(old), strict=True):
            if seg.end <= w or self._gone_back.get(lane, 0) >= REVISIT_MAX:
                continue
            pts = old.path[max(seg.start, w) : seg.end + 1]
            if seg.start <= w:
                pts = np.vstack([np.asarray(position, float).reshape(1, 2), pts[1:]])
            if len(pts) < 2:
                continue
            left = LineString(pts).difference(cover)
            for part in getattr(left, "geoms", [left]):
                if part.geom_type == "LineString" and part.length >= REVISIT_MIN_M:
                    piece = (lane, seg.cell_id, np.asarray(part.coords, float))
                    self.skipped.setdefault(name, []).append(piece)

    def _revisit(
        self,
        name: str,
        share: BoatShare,
        waypoint: int,
        position: np.ndarray,
        hulls: list[tuple[np.ndarray, np.ndarray]],
    ) -> BoatShare | None:
        """``name``'s way from ``position`` by its skipped stretches clear of ``hulls``, then
        home, once it has swept its own lanes; None if it has not, or none is clear."""
        pieces = self.skipped.get(name)
        lanes = _lane_segments(share)
        if not pieces or (lanes and waypoint < lanes[-1].end):
            return None
        geoms = [drift_hull(xy, np.asarray(v, float) * DRIFT_AHEAD_S) for xy, v in hulls]
        clear = [
            p for p in pieces if all(LineString(p[2]).distance(g) >= REVISIT_CLEAR_M for g in geoms)
        ]
        if not clear:
            return None
        self.skipped[name] = [p for p in pieces if not any(p is c for c in clear)]
        at = np.asarray(position, float).reshape(2)
        steps: list[tuple[str, int, np.ndarray]] = []
        ids: list[int] = []
        while clear:  # the nearest piece next, from its nearer end
            k = min(
                range(len(clear)),
                key=lambda i: min(np.hypot(*(clear[i][2][[0, -1]] - at).T)),
            )
            lane, cell, pts = clear.pop(k)
            if np.hypot(*(pts[-1] - at)) < np.hypot(*(pts[0] - at)):
                pts = pts[::-1]
            steps += [("transit", -1, self._transit(share.index, at, pts[0])), ("lane", cell, pts)]
            ids.append(lane)
            self._gone_back[lane] = self._gone_back.get(lane, 0) + 1
            at = pts[-1]
        steps.append(("transit", -1, self._transit(share.index, at, np.asarray(share.home, float))))
        path, segments = _assemble(steps)
        self.revisits += 1
        return _share(share.index, share.home, path, segments, tuple(ids), share.cells, self.limits)

    def _transit(self, boat: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Boat ``boat``'s shortest way a -> b through free water, clear of the other homes
        where they are known (straight where there is no way)."""
        try:
            if self._transits is not None and boat < len(self._transits.homes):
                return self._transits.path(boat, np.asarray(a, float), np.asarray(b, float))
            a_in, _ = anchor_point(self.space, a)
            b_in, _ = anchor_point(self.space, b)
            middle = self.space.path_between(a_in, b_in)
        except ValueError:
            middle = np.zeros((0, 2))
        return _dedupe(np.vstack([np.asarray(a, float)[None], middle, np.asarray(b, float)[None]]))


def _duration(path: np.ndarray, limits: SpeedLimits) -> float:
    return estimate_path_energy(path, limits=limits).duration_s if len(path) > 1 else 0.0


def _rest_of_path(boat: BoatShare, waypoint: int, position: np.ndarray) -> np.ndarray:
    """What is left of ``boat``'s whole path (home included) from ``position``."""
    rest = boat.path[min(max(int(waypoint), 0) + 1, len(boat.path)) :]
    return np.vstack([np.asarray(position, float).reshape(1, 2), rest])


def _planned_gap(paths: list[np.ndarray], limits: SpeedLimits, dt: float = 1.0) -> float:
    """Least distance (m) between any two boats sailing ``paths`` from now at the follower's
    speed schedule (each holding its end once there)."""
    if len(paths) < 2:
        return math.inf
    taus = [
        estimate_path_energy(p, limits=limits).time_at_waypoint if len(p) > 1 else np.zeros(1)
        for p in paths
    ]
    times = np.arange(0.0, max(t[-1] for t in taus) + dt, dt)
    xy = [
        np.column_stack([np.interp(times, t, p[:, 0]), np.interp(times, t, p[:, 1])])
        if len(p) > 1
        else np.broadcast_to(p[0], (len(times), 2))
        for p, t in zip(paths, taus, strict=True)
    ]
    return min(float(np.min(np.hypot(*(a - b).T))) for a, b in itertools.combinations(xy, 2))


def _taken_over(plan, boat, rest, rest_lanes, lanes, runs, transits, limits) -> BoatShare:
    """Boat ``boat``'s new path: its rest (sweeping the plan's lanes ``rest_lanes``), then for
    each of ``runs`` ([first, last) of the plan's lanes) a transit to its first lane and the
    plan's path through it, and home (``runs`` empty: its rest and home)."""
    rest_pts, rest_segs = rest
    k = boat.index
    pieces = [(s.kind, s.cell_id, rest_pts[s.start : s.end + 1]) for s in rest_segs]
    if not pieces:
        pieces = [("transit", -1, rest_pts[:1])]
    end = rest_pts[-1]
    taken: list[int] = []
    for la, lb in runs:
        s0, s1 = lanes[la].start, lanes[lb - 1].end
        pieces.append(("transit", -1, transits.path(k, end, plan.path[s0])))
        pieces += [
            (s.kind, s.cell_id, plan.path[s.start : s.end + 1])
            for s in plan.segments
            if s.start >= s0 and s.end <= s1
        ]
        end = plan.path[s1]
        taken += range(la, lb)
    pieces.append(("transit", -1, transits.path(k, end, boat.home)))
    path, segments = _assemble(pieces)
    cells = tuple(sorted(set(boat.cells) | {lanes[i].cell_id for i in taken}))
    return _share(k, boat.home, path, segments, (*rest_lanes, *taken), cells, limits)
