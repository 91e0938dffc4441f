"""A cleaning mission among obstacles, in one process and without ROS: the simulator's cores
(hull, obstacles, lidar), the follower with its avoidance layer, the allocator, and the
re-cleaning of skipped stretches re-planned with the coverage planner.

What scripts/bench_obstacles.py and the tests run: the same cores as the nodes, fed with the
TRUE state (no EKF) on one schedule: physics every 0.01 s, control at 25 Hz, a scan at 10 Hz
(not cast while no obstacle is within the lidar's range: it would hold the mapped shore only,
which the avoidance layer drops; the layer is fed an empty scan then). The re-clean plans what
the track left unswept of the reachable area (:func:`missed_region`), clear of the still
objects the layer has seen (:func:`still_keep_clear`), in rounds: what one misses goes to the
next (:func:`reclean_round`); each round's time limit is the one a path of its length gets.
Scoring (:func:`hull_clearance`): the hull is its 0.80 m x 0.64 m rectangle, an obstacle its
circle; clearance = the distance between them (negative = overlap = a collision).
"""

from __future__ import annotations

import dataclasses
import math
import types

import numpy as np
import shapely
import shapely.errors
from shapely.geometry import LineString, MultiPolygon, Point, Polygon

from usv_common.frames import map_to_body
from usv_common.vehicle import DEFAULT_VEHICLE
from usv_common.water import WaterMap
from usv_control.allocation import ThrustAllocator
from usv_control.avoidance import Avoidance, AvoidanceConfig, scan_points
from usv_control.follower import PathFollower
from usv_control.gains import FollowerGains
from usv_planner.api import (
    SWEPT_QUAD_SEGS,
    Plan,
    overlap_area,
    plan_mission,
    reachable_area,
    swept_area,
    swept_fraction,
)
from usv_planner.sweep_cells import polygons_of
from usv_sim.dynamics import HullSimulator
from usv_sim.environment import EnvironmentConfig
from usv_sim.lidar import LidarConfig, LidarModel
from usv_sim.obstacles import START_CLEARANCE, Obstacle, ObstacleField

DT = 0.01
CONTROL_EVERY = 4  # steps: 25 Hz, config/follower.yaml rate_hz
SCORE_EVERY = 5  # steps: 20 Hz, the ground truth's rate
SCAN_EVERY = 10  # steps: 10 Hz, config/sim.yaml lidar.rate_hz
NO_RETURNS = np.zeros((0, 2))
#: m a re-clean plan keeps beyond the avoidance's keep-out from a still object (no brushing).
REPLAN_MARGIN = 0.4
#: m: a missed region thinner than twice this is a sliver along a swath's edge, not re-cleaned
#: (the obstacle-free paper-lake mission leaves 6.2 m^2 unswept, none of it thicker than 0.6 m)
MISSED_OPENING = 0.3
#: lane spacings squared: a missed piece smaller than this is not re-cleaned
MIN_MISSED = 0.25
#: re-clean rounds at most: what one round misses (its own detours and skips) goes to the next
RECLEAN_ROUNDS = 3
#: a round is planned only while the missed area shrinks to under this share of the last one
RECLEAN_PROGRESS = 0.9


def hull_clearance(
    x: float, y: float, yaw: float, centres: np.ndarray, radii: np.ndarray
) -> np.ndarray:
    """(K,) distance (m) from the hull rectangle at pose (x, y, yaw) to each obstacle circle."""
    if len(centres) == 0:
        return np.zeros(0)
    d = centres - np.array([x, y])
    forward, left = map_to_body(yaw, d[:, 0], d[:, 1])
    qx, qy = np.abs(forward), np.abs(left)
    ex = np.maximum(qx - DEFAULT_VEHICLE.length / 2.0, 0.0)
    ey = np.maximum(qy - DEFAULT_VEHICLE.beam / 2.0, 0.0)
    return np.hypot(ex, ey) - radii


def missed_region(mission, track: np.ndarray, width: float) -> list[Polygon]:
    """Polygons (map m) of the reachable cleanable area of ``mission`` that the driven
    ``track`` (N, 2) left unswept (its ``width`` swath): skipped stretches, detours round
    obstacles and the rejoins after them, wherever they are. Slivers thinner than
    2 x ``MISSED_OPENING`` along a swath's edge (a lane followed a little off, a corner) are
    left, and so are pieces under ``MIN_MISSED`` lane spacings squared: the obstacle-free
    mission leaves none of either (nothing to re-clean)."""
    region = reachable_area(mission, width)
    track = np.asarray(track, float).reshape(-1, 2)
    track = track[np.all(np.isfinite(track), axis=1)]
    if region.is_empty or len(track) < 2:
        return polygons_of(region) if len(track) < 2 else []
    swept = LineString(track).buffer(0.5 * width, quad_segs=16)
    miss = _robust("difference", region, swept)
    opened = _robust("intersection", miss.buffer(-MISSED_OPENING).buffer(MISSED_OPENING), region)
    return [g for g in polygons_of(opened) if g.area >= MIN_MISSED * width * width]


def _robust(op: str, a, b):
    """``a.<op>(b)`` (shapely); on a GEOS robustness failure (a ring that nearly touches
    itself: "side location conflict"), again after make_valid, then on a 1 um grid."""
    try:
        return getattr(a, op)(b)
    except shapely.errors.GEOSException:
        pass
    a, b = shapely.make_valid(a), shapely.make_valid(b)
    try:
        return getattr(a, op)(b)
    except shapely.errors.GEOSException:
        grid = 1e-6
        return getattr(shapely.set_precision(a, grid), op)(shapely.set_precision(b, grid))


def keep_clear(mission, circles: np.ndarray, start_xy: np.ndarray | None = None):
    """``mission`` with each of ``circles`` (K, 3) [x m, y m, R m] kept clear: a disc the
    boat's centre stays R m from the centre of, as a dead zone R - safety_distance in radius
    (the planner keeps the safety distance from dead zones), out of the cleanable area too.
    A disc over ``start_xy`` or home is left out (the boat is there: nothing to keep it from).
    """
    circles = np.asarray(circles, float).reshape(-1, 3)
    if len(circles) == 0:
        return mission
    s = mission.safety_distance
    where = [np.asarray(mission.home, float)] + ([] if start_xy is None else [start_xy])
    discs = [
        Point(x, y).buffer(max(r - s, 0.05), quad_segs=16)
        for x, y, r in circles
        if all(math.hypot(x - p[0], y - p[1]) > r + 0.5 for p in where)
    ]
    if not discs:
        return mission
    cleanable = _robust("difference", mission.cleanable, shapely.union_all(discs))
    return dataclasses.replace(
        mission,
        dead_zones=tuple(mission.dead_zones) + tuple(discs),
        dead_zone_names=tuple(mission.dead_zone_names)
        + tuple(f"keep_clear_{i}" for i in range(len(discs))),
        cleanable=cleanable,
        extra={},
    )


def reclean_plan(
    plan: Plan, pieces: list[np.ndarray], start_xy: np.ndarray, circles: np.ndarray | None = None
) -> Plan | None:
    """The coverage planner's plan for the cleanable area the skipped ``pieces`` (polylines,
    map m) would have swept, from ``start_xy``; None when nothing is left to clean there.
    ``circles`` (K, 3) [x m, y m, R m]: still objects the plan keeps its lanes and transits R m
    from (:func:`keep_clear`), so that the boat does not meet them again."""
    w = plan.lane_spacing
    mission = _round(plan.mission, circles, start_xy)
    swept = shapely.union_all([LineString(p).buffer(0.5 * w) for p in pieces if len(p) >= 2])
    region = _robust("intersection", swept, mission.cleanable)
    polys = [g for g in polygons_of(region) if g.area > MIN_MISSED * w * w]
    return plan_region(mission, polys, start_xy, w)


def plan_region(mission, polys: list[Polygon], start_xy: np.ndarray, width: float) -> Plan | None:
    """The coverage planner's plan (lane spacing ``width`` m) of the cleanable pieces
    ``polys`` of ``mission``, from ``start_xy`` (map m); None without pieces."""
    if not polys:
        return None
    region = MultiPolygon(polys) if len(polys) > 1 else polys[0]
    sub = dataclasses.replace(
        mission,
        targets=tuple(polys),
        target_names=tuple(f"skipped_{i}" for i in range(len(polys))),
        cleanable=region,
        extra={},
    )
    return plan_mission(
        sub, width, start_xy=np.asarray(start_xy, float), safety_distance=mission.safety_distance
    )


def _round(mission, circles: np.ndarray | None, start_xy: np.ndarray):
    """``mission`` with the still objects ``circles`` kept clear (none: as it is)."""
    if circles is None or not len(circles):
        return mission
    return keep_clear(mission, circles, np.asarray(start_xy, float))


def reclean_after(
    plan: Plan,
    track: np.ndarray,
    position: np.ndarray,
    lane_spacing: float | None = None,
    circles: np.ndarray | None = None,
) -> Plan | None:
    """The re-cleaning plan once the mission's path (or a re-clean before) is done: what the
    driven ``track`` (map m) left unswept of the reachable cleanable area round the still
    objects ``circles`` (:func:`missed_region`: skipped and detoured stretches alike),
    re-planned from ``position`` with the coverage planner; None when nothing is left. What
    both the in-process run and the mission runner (usv_bringup.reclean_runner) hand the
    follower."""
    return reclean_round(plan, track, position, lane_spacing, circles)[0]


def reclean_round(
    plan: Plan,
    track: np.ndarray,
    position: np.ndarray,
    lane_spacing: float | None = None,
    circles: np.ndarray | None = None,
    last_missed: float = math.inf,
) -> tuple[Plan | None, float]:
    """(:func:`reclean_after`'s plan, the missed area it is planned for, m^2); no plan unless
    that area shrank to under ``RECLEAN_PROGRESS`` of ``last_missed`` (the last round's): a
    round that recovered nothing is not repeated."""
    w = lane_spacing or plan.lane_spacing
    mission = _round(plan.mission, circles, position)
    polys = missed_region(mission, track, w)
    area = float(sum(g.area for g in polys))
    if area <= 0.0 or area >= RECLEAN_PROGRESS * last_missed:
        return None, area
    again = plan_region(mission, polys, position, w)
    return (again if again is not None and len(again.path) >= 2 else None), area


def still_keep_clear(still: np.ndarray, config: AvoidanceConfig | None = None) -> np.ndarray:
    """(K, 3) [x m, y m, R m]: the still objects ``still`` (K, 3) [x, y, radius] an avoidance
    layer has seen (Avoidance.still_objects), each with the distance a re-plan keeps the boat's
    centre from it: its radius + the layer's keep-out for a still object + ``REPLAN_MARGIN``
    (the lanes stay outside the layer's check)."""
    out = np.array(still, float).reshape(-1, 3)
    out[:, 2] += (config or AvoidanceConfig()).still_keep_out + REPLAN_MARGIN
    return out


def reachable_swept(
    mission, track: np.ndarray, field: ObstacleField, clearance: float, width: float | None = None
) -> float:
    """The swept fraction (cleaning width ``width``, default the lane spacing) against what
    the clearance rule leaves reachable round the static obstacles (ground truth, scoring):
    :func:`clearance_reachable` with each static obstacle's (never moving: a buoy)
    :func:`forbidden_radius`. Only what the rule forbids is taken out: the layer's planning
    margins and its hull-corner keep-out (which keep it further off) are not."""
    static = [
        (o.x, o.y, forbidden_radius(o.radius, clearance))
        for o in field.obstacles
        if o.vx == 0.0 and o.vy == 0.0 and o.walk == 0.0
    ]
    w = mission.lane_spacing if width is None else float(width)
    region = clearance_reachable(mission, np.array(static).reshape(-1, 3), w)
    if region.is_empty or region.area <= 0.0:
        return 1.0
    track = np.asarray(track, float).reshape(-1, 2)
    track = track[np.all(np.isfinite(track), axis=1)]
    if len(track) == 0:
        return 0.0
    return float(min(1.0, overlap_area(swept_area(track, 0.5 * w), region) / region.area))


def forbidden_radius(radius: float, clearance: float) -> float:
    """m from an obstacle's centre that the boat's centre may not come within while its hull
    keeps ``clearance`` m from the obstacle's circle (``radius`` m): radius + clearance + half
    the beam. The hull's nearest point is never nearer its centre than half the beam (the
    0.80 m x 0.64 m rectangle passing with the obstacle abeam), so any nearer centre breaks
    the clearance, and a centre this far off with the hull abeam keeps it exactly."""
    return radius + clearance + 0.5 * DEFAULT_VEHICLE.beam


def clearance_reachable(mission, circles: np.ndarray, width: float):
    """The reachable cleanable area of ``mission`` (usv_planner.api.reachable_area: within
    ``width`` / 2 of where the boat's centre may go, i.e. the cleanable area eroded by the
    safety distance and connected to home through free water so eroded) with the centre also
    kept out of each disc of ``circles`` (K, 3) [x m, y m, R m] (map): nothing else is taken
    out (the swath still reaches ``width`` / 2 into a disc)."""
    circles = np.asarray(circles, float).reshape(-1, 3)
    if len(circles) == 0:
        return reachable_area(mission, width)
    s, q = mission.safety_distance, SWEPT_QUAD_SEGS
    discs = shapely.union_all([Point(x, y).buffer(r, quad_segs=q) for x, y, r in circles])
    centres = _robust("difference", mission.cleanable.buffer(-s, quad_segs=q), discs)
    space = polygons_of(_robust("difference", mission.free_water.buffer(-s, quad_segs=q), discs))
    if space:  # the centre's water connected to home
        home = Point(mission.home)
        comp = min(space, key=home.distance).buffer(1e-6)
        centres = [g for g in polygons_of(centres) if comp.covers(g.representative_point())]
        centres = shapely.union_all(centres) if centres else Polygon()
    if centres.is_empty:
        return Polygon()
    return _robust("intersection", centres.buffer(0.5 * width, quad_segs=q), mission.cleanable)


def run_mission(
    plan: Plan,
    water: WaterMap,
    obstacles: list[Obstacle],
    *,
    seed: int = 0,
    avoidance: AvoidanceConfig | None = None,
    lidar: LidarConfig | None = None,
    environment: EnvironmentConfig | None = None,
    gains: FollowerGains | None = None,
    reclean: bool = True,
    time_limit: float | None = None,
    score_sweep: bool = True,
    lidar_always: bool = False,
) -> dict:
    """One mission; returns the summary figures (see the module) and the tracks.

    Without obstacles the lidar and the avoidance layer are left out unless ``lidar_always``
    (then the scan sees the shore only: the mission must be the same as without them); with
    ``lidar_always`` every scan is cast, even with no obstacle in range.
    ``swept_reachable_fraction``: the swept fraction against the area the clearance leaves
    reachable round the static obstacles (:func:`reachable_swept`)."""
    gains = gains or FollowerGains()
    home = np.asarray(plan.mission.home, float)
    hull = HullSimulator(environment=environment or EnvironmentConfig(), dt=DT, seed=seed,
                         x=home[0], y=home[1], yaw=0.0)  # fmt: skip
    field = ObstacleField(obstacles, water, seed)
    with_lidar = len(field) > 0 or lidar_always
    scanner = LidarModel(lidar or LidarConfig(), water, seed + 7) if with_lidar else None
    av = Avoidance(avoidance or AvoidanceConfig(), water) if scanner else None
    allocator = ThrustAllocator(DEFAULT_VEHICLE)
    follower = PathFollower(plan.path, gains)
    follower.avoidance = av
    limit = time_limit or _time_allowed(follower.length, gains)
    track, obstacle_tracks = [], []
    min_clear = math.inf
    worst: dict = {}
    contact = np.zeros(len(field), bool)
    collisions = 0
    cte_sq, cte_n = 0.0, 0  # cross-track error of the mission's path (not the re-clean's)
    skipped: list[tuple[float, float]] = []
    recleaned_m = 0.0
    reclean_error = ""  # the re-clean plan's failure, if it failed
    kept_clear = np.zeros((0, 3))  # the still objects the re-clean plan kept clear of
    phase = "clean"
    rounds = 0  # re-clean rounds planned
    missed = math.inf  # m^2 the last re-clean round was planned for
    done_at = None
    forces = np.zeros(DEFAULT_VEHICLE.thruster_count)
    steps = 0
    cfg_scan = scanner.config if scanner else None
    while hull.time < limit:
        st = hull.state
        if scanner is not None and steps % SCAN_EVERY == 0:
            field.advance(hull.time - field.time)
            pts = NO_RETURNS
            if lidar_always or _any_in_range(st.x, st.y, field, cfg_scan.range_max):
                ranges = scanner.scan(st.x, st.y, st.yaw, field.position, field.radius)
                pts = scan_points(ranges, cfg_scan.angle_min, cfg_scan.angle_increment,
                                  cfg_scan.range_min, cfg_scan.range_max)  # fmt: skip
            av.observe(hull.time, pts, (st.x, st.y, st.yaw))
        if steps % SCORE_EVERY == 0:
            track.append((st.x, st.y))
            if len(field):
                obstacle_tracks.append(field.position.copy())
                clear = hull_clearance(st.x, st.y, st.yaw, field.position, field.radius)
                if clear.min() < min_clear:
                    i = int(np.argmin(clear))
                    worst = {
                        "t": round(hull.time, 2),
                        "obstacle": field.names[i],
                        "clearance_m": round(float(clear[i]), 3),
                        "avoiding": bool(av.active),
                    }
                min_clear = min(min_clear, float(clear.min()))
                now = clear < 0.0
                collisions += int(np.count_nonzero(now & ~contact))
                contact = now
        if steps % CONTROL_EVERY == 0:
            vel = st.velocity_map
            out = follower.update(hull.time, st.x, st.y, st.yaw, vel[0], vel[1], st.r)
            forces = allocator.allocate(out.wrench).forces
            if phase == "clean" and not out.done:
                cte_sq += out.cross_track_error**2
                cte_n += 1
            if out.done:
                skipped += list(follower.skipped)  # a re-clean's skips go to the next round
                again = None
                if reclean and av is not None and rounds < RECLEAN_ROUNDS:
                    # What the track missed: the skipped stretches, any detour's lane.
                    kept_clear = still_keep_clear(av.still_objects(), av.config)
                    try:
                        again, missed = reclean_round(plan, np.array(track), np.array(
                            [st.x, st.y]), circles=kept_clear, last_missed=missed)  # fmt: skip
                    except Exception as exc:  # noqa: BLE001 - reported, the run goes on
                        reclean_error = f"{type(exc).__name__}: {exc}"
                if again is None:
                    done_at = hull.time
                    break
                phase, rounds = "reclean", rounds + 1
                recleaned_m += float(again.stats["length_m"])
                follower = PathFollower(again.path, gains)
                follower.avoidance = av
                # The re-clean gets the time a path of its length is given.
                limit = max(limit, hull.time + _time_allowed(follower.length, gains))
        hull.step(forces)
        steps += 1
    if done_at is None:  # out of time: what was skipped so far
        skipped += list(follower.skipped)
    track_xy = np.array(track)
    clearance = (avoidance or AvoidanceConfig()).clearance
    return {
        "completed": done_at is not None,
        "mission_s": done_at if done_at is not None else math.nan,
        "sim_s": hull.time,  # simulated, finished or not
        "swept_fraction": float(swept_fraction(plan.mission, track_xy)) if score_sweep else None,
        "swept_reachable_fraction": (
            reachable_swept(plan.mission, track_xy, field, clearance) if score_sweep else None
        ),
        "rmse_m": math.sqrt(cte_sq / cte_n) if cte_n else math.nan,
        "min_obstacle_clearance_m": min_clear if len(field) else None,
        "collisions": collisions,
        "closest_approach": worst,
        "avoidance_events": av.events if av else 0,
        "skipped_m": float(sum(b - a for a, b in skipped)),
        "recleaned_m": recleaned_m,
        "reclean_error": reclean_error,
        "kept_clear": [[round(float(v), 2) for v in row] for row in kept_clear],
        "track": track_xy,
        "obstacle_tracks": np.array(obstacle_tracks),
    }


def _time_allowed(length: float, gains: FollowerGains) -> float:
    """Sim s a run gives a path of ``length`` m: three times its cruise time + 10 min."""
    return 3.0 * length / gains.eta + 600.0


def _any_in_range(x: float, y: float, field: ObstacleField, range_max: float) -> bool:
    """Whether any obstacle's circle comes within the lidar's range of (x, y) (map m). When
    none does the scan holds the mapped shore only, whose returns the avoidance layer drops
    (map_tolerance): casting it would change nothing but the noise draws, so it is skipped."""
    if len(field) == 0:
        return False
    d = np.hypot(field.position[:, 0] - x, field.position[:, 1] - y) - field.radius
    return bool(np.min(d) <= range_max)


#: The kinds of :func:`encounter_scene`, one per seed in turn.
ENCOUNTERS = (
    "buoy", "swimmer", "head_on", "crossing", "overtaking", "shore", "mixed", "log", "channel",
)  # fmt: skip


@dataclasses.dataclass(frozen=True)
class Encounter:
    """One cheap closed-loop scene: a straight lane ``path`` (map m) in ``water``."""

    seed: int
    kind: str
    water: WaterMap
    path: np.ndarray
    obstacles: list[Obstacle]


def encounter_scene(seed: int, cruise: float = 0.5) -> Encounter:
    """A seeded encounter on a 90 m lane along +x from (0, 0) (the boat cruises at ``cruise``
    m/s): a static buoy on or near the lane; a swimmer (0.3-1 m/s random walk) or a rowing
    boat (1-2 m/s) timed to meet the boat head-on, crossing or overtaking it; a buoy with the
    shore 3-5 m off the lane on either side; a mix of 2-4 of those; a drifting log (0.3-1.5 m,
    0.02-0.15 m/s) on the lane; or, in a narrow channel (shore 5-7 m either side of the lane),
    a buoy, a swimmer or a boat head-on. The obstacles do not see the boat. Kind =
    ``ENCOUNTERS[seed % 9]``; everything else is drawn from ``seed``."""
    rng = np.random.default_rng(seed)
    kind = ENCOUNTERS[seed % len(ENCOUNTERS)]
    south, north = -30.0, 30.0
    if kind == "shore":
        gap = rng.uniform(3.0, 5.0)
        if rng.random() < 0.5:
            north = gap
        else:
            south = -gap
    if kind == "channel":
        south, north = -rng.uniform(5.0, 7.0), rng.uniform(5.0, 7.0)
    water = WaterMap(np.array([[-30.0, south], [160.0, south], [160.0, north], [-30.0, north]]))
    path = np.array([[0.0, 0.0], [90.0, 0.0]])
    picks = {
        "mixed": list(
            rng.choice(
                ["buoy", "swimmer", "head_on", "crossing", "overtaking"], int(rng.integers(2, 5))
            )
        ),  # fmt: skip
        "shore": ["buoy"],
        "channel": [str(rng.choice(["buoy", "swimmer", "head_on"]))],
    }.get(kind, [kind])
    obstacles: list[Obstacle] = []
    for i, what in enumerate(picks):
        meet = rng.uniform(20.0, 70.0)  # m along the lane
        t_meet = meet / cruise
        lateral = rng.uniform(-1.5, 1.5)
        name = f"{what}_{i}"
        if what == "buoy":
            obstacles.append(Obstacle(name, "buoy", rng.uniform(0.3, 0.6), meet, lateral))
            continue
        if what == "log":  # drifting: slow, a small random walk
            speed, radius = rng.uniform(0.02, 0.15), rng.uniform(0.3, 1.5)
            heading = rng.uniform(-math.pi, math.pi)
        elif what == "swimmer":
            speed, radius = rng.uniform(0.3, 1.0), 0.4
            heading = rng.uniform(-math.pi, math.pi)
            t_meet = min(t_meet, 15.0)  # a random walk strays: start it near the meeting
        else:
            speed, radius = rng.uniform(1.0, 2.0), rng.uniform(1.0, 1.5)
            heading = {
                "head_on": math.pi + rng.uniform(-0.15, 0.15),
                "crossing": rng.choice([-1.0, 1.0]) * (0.5 * math.pi + rng.uniform(-0.5, 0.5)),
                "overtaking": rng.uniform(-0.1, 0.1),
            }[what]
        v = speed * np.array([math.cos(heading), math.sin(heading)])
        start = np.array([meet, lateral]) - v * t_meet
        if what == "overtaking":
            start = np.array([-rng.uniform(15.0, 25.0), lateral])
        walk = {"swimmer": 0.15, "log": 0.02}.get(what, 0.0)
        start[1] = float(np.clip(start[1], south + radius + 1.5, north - radius - 1.5))
        start[0] = float(np.clip(start[0], -30.0 + radius + 1.5, 160.0 - radius - 1.5))
        if what == "log" and math.hypot(*start) < START_CLEARANCE:  # drifted near the start
            start = start * START_CLEARANCE / max(math.hypot(*start), 1e-6)
        elif what != "overtaking" and math.hypot(*start) < START_CLEARANCE:
            start = start + (START_CLEARANCE - math.hypot(*start)) * v / speed
        obstacles.append(Obstacle(name, what if what in ("swimmer", "log") else "boat", radius,
                                  *map(float, start), *map(float, v), walk,
                                  speed if walk else 0.0))  # fmt: skip
    return Encounter(seed, kind, water, path, obstacles)


def run_encounter(seed: int, avoidance: AvoidanceConfig | None = None, **kw) -> dict:
    """:func:`run_mission` on :func:`encounter_scene` ``seed`` (no planner, no sweep score)."""
    scene = encounter_scene(seed)
    mission = types.SimpleNamespace(home=scene.path[0].copy())
    plan = types.SimpleNamespace(path=scene.path, mission=mission, lane_spacing=2.0)
    kw.setdefault("time_limit", 400.0)
    r = run_mission(plan, scene.water, scene.obstacles, seed=seed, avoidance=avoidance,
                    reclean=False, score_sweep=False, **kw)  # fmt: skip
    r["kind"] = scene.kind
    r["in_water"] = bool(scene.water.free(r["track"], 0.5).all())
    return r
