"""Reactive obstacle avoidance from a 2-D lidar scan (no ROS here).

Pipeline, every scan (``observe``) and every control cycle (``step``):

1. **Returns**: the scan's finite ranges within [range_min, range_max] become points in
   ``base_link`` (the sensor's mounting pose applied) and then in ``map``; NaN, +inf and -inf
   are "no return" (REP-117), never an obstacle at 0 m. Returns within ``map_tolerance`` of
   the mapped shore, islands or dead-zone edges are the map itself, not obstacles: the map
   keeps the boat off them (the planner's safety distance), the lidar watches the rest.
2. **Clusters**: consecutive beams closer than ``cluster_gap`` form one object, a circle round
   its points (centroid, farthest point).
3. **Tracks**: nearest-neighbour association within ``track_gate`` and an alpha-beta filter
   give each object a velocity; an unseen track coasts for ``track_timeout`` s (occlusion).
4. **Velocity choice** (velocity obstacles over a horizon): the follower's desired velocity Psi
   stands unless some track would come closer than ``R = r + hull_radius + clearance + margin``
   within ``horizon`` s at constant velocities. Then every candidate (headings every
   ``heading_step_deg``, a few speeds, and stopping) is scored: how far it is from Psi, how
   deep and how soon it enters any R, whether its straight run for ``map_lookahead`` s stays in
   the water and out of dead zones (``map_margin`` from both: the mission's free space), and,
   when a vessel comes head-on, turning to port is penalised (COLREG rule 14: both turn to
   starboard). The cheapest wins; with the way clear again Psi stands, and the vector field
   leads the boat back onto the path.
5. **Blocked**: avoiding for ``blocked_time`` s without ``blocked_progress`` m of progress along
   the path (brief clear spells within one episode do not restart the clock: a boat dithering
   before a passage too narrow for it is blocked too), the layer asks the follower to skip
   ahead to the first path point past the obstacles (``skip_target``); the follower records
   the skipped stretch for re-cleaning.

Frames: ``map`` ENU (m, m/s), ``base_link`` FLU; angles rad counter-clockwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from usv_common.frames import body_to_map
from usv_common.vehicle import DEFAULT_VEHICLE
from usv_common.water import WaterMap, distance_to_segments, segments_near

#: Hull's far corner from base_link (m): the clearance is counted from the hull, not the centre.
HULL_RADIUS = math.hypot(DEFAULT_VEHICLE.length / 2.0, DEFAULT_VEHICLE.beam / 2.0)
#: Scans (10 Hz) a track must have been seen in, still, to count as a still object (a buoy).
STILL_SCANS = 30
#: m: two sides that both lack room for the keep-out and differ by less are both closed
ROOM_TIE = 0.5


@dataclass(frozen=True)
class AvoidanceConfig:
    """The follower's ``avoidance.*`` parameters."""

    enabled: bool = field(default=True, metadata={"doc": "avoid what the scan shows"})
    clearance: float = field(
        default=2.0, metadata={"doc": "least distance between the hull and any return, m"}
    )
    margin: float = field(
        default=0.6,
        metadata={"doc": "planning margin on the clearance (tracking, object size), m"},
    )
    still_margin: float = field(
        default=0.6,
        metadata={
            "doc": "the planning margin for an object seen still in STILL_SCANS scans in a row "
            "(a buoy: its place and size are known by then; at most margin), m"
        },
    )
    hull_radius: float = field(
        default=HULL_RADIUS, metadata={"doc": "hull's far corner from base_link, m"}
    )
    horizon: float = field(default=12.0, metadata={"doc": "look-ahead of the velocity check, s"})
    still_horizon: float = field(
        default=3.0,
        metadata={
            "doc": "a still object: Psi's straight run checked this long, the path itself "
            "over the horizon, s"
        },
    )
    heading_step_deg: float = field(default=7.5, metadata={"doc": "candidate headings, deg"})
    max_speed: float = field(default=0.8, metadata={"doc": "fastest avoidance speed, m/s"})
    map_tolerance: float = field(
        default=0.75, metadata={"doc": "returns this close to the mapped shore are the map, m"}
    )
    map_margin: float = field(
        default=0.8,
        metadata={"doc": "boat centre from land and dead zones while avoiding, m"},
    )
    map_lookahead: float = field(
        default=5.0, metadata={"doc": "a candidate's straight run checked in free space, s"}
    )
    cluster_gap: float = field(default=1.0, metadata={"doc": "returns closer = one object, m"})
    track_gate: float = field(default=2.5, metadata={"doc": "association distance, m"})
    track_timeout: float = field(default=2.0, metadata={"doc": "an unseen track coasts, s"})
    head_on_angle_deg: float = field(
        default=30.0, metadata={"doc": "a vessel within this of reciprocal course is head-on, deg"}
    )
    head_on_speed: float = field(
        default=0.5, metadata={"doc": "slower than this is not a vessel under way, m/s"}
    )
    blocked_time: float = field(
        default=40.0, metadata={"doc": "avoiding this long without progress: skip ahead, s"}
    )
    blocked_progress: float = field(
        default=2.0, metadata={"doc": "progress along the path that is not blocked, m"}
    )
    event_gap: float = field(
        default=5.0,
        metadata={"doc": "avoiding again after less than this clear is the same event, s"},
    )
    scan_timeout: float = field(
        default=1.0, metadata={"doc": "tracks older than this without any scan are dropped, s"}
    )
    laser_frame: str = field(
        default="", metadata={"doc": "the scan's frame when not base_link ('' = base_link only)"}
    )
    laser_pose: list[float] = field(
        default_factory=lambda: [0.0, 0.0, 0.0],
        metadata={"doc": "laser_frame in base_link [x m, y m, yaw rad] (a static transform)"},
    )

    def __post_init__(self) -> None:
        for name in ("clearance", "margin", "still_margin", "hull_radius", "map_tolerance",
                     "map_margin"):  # fmt: skip
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"avoidance.{name} must be finite and >= 0, got {v}")
        for name in ("horizon", "still_horizon", "heading_step_deg", "max_speed",
                     "map_lookahead", "cluster_gap",
                     "track_gate", "track_timeout", "blocked_time", "event_gap",
                     "scan_timeout"):  # fmt: skip
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"avoidance.{name} must be finite and > 0, got {v}")
        if len(self.laser_pose) != 3 or not all(math.isfinite(v) for v in self.laser_pose):
            raise ValueError("avoidance.laser_pose must be [x, y, yaw], finite")

    @property
    def keep_out(self) -> float:
        """What the boat's centre keeps from an object's edge when planning (m)."""
        return self.hull_radius + self.clearance + self.margin

    @property
    def still_keep_out(self) -> float:
        """... from a still object's edge (m): with ``still_margin`` for ``margin``."""
        return self.hull_radius + self.clearance + min(self.still_margin, self.margin)


def scan_points(
    ranges: np.ndarray,
    angle_min: float,
    angle_increment: float,
    range_min: float,
    range_max: float,
    sensor_pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> np.ndarray:
    """(P, 2) returns in base_link (m) of a LaserScan; NaN / inf / out-of-range beams dropped.

    Beam order is kept (clustering relies on it). ``sensor_pose`` = the scan frame in
    base_link (x m, y m, yaw rad).
    """
    r = np.asarray(ranges, float).ravel()
    angles = angle_min + angle_increment * np.arange(r.size) + sensor_pose[2]
    ok = np.isfinite(r) & (r >= max(range_min, 0.0)) & (r <= range_max)
    r, a = r[ok], angles[ok]
    return np.column_stack([sensor_pose[0] + r * np.cos(a), sensor_pose[1] + r * np.sin(a)])


def clusters(
    points: np.ndarray, gap: float, origin: np.ndarray | None = None
) -> list[tuple[np.ndarray, float]]:
    """Objects (centre (2,) m, radius m) from returns in beam order: a jump > ``gap`` splits;
    the last cluster joins the first when the scan closes round. A lidar sees the near side of
    a round object: with the sensor's ``origin`` the centre is put one radius behind the
    nearest return, along its bearing (the centroid of the visible arc lies short of it)."""
    if len(points) == 0:
        return []
    jumps = np.hypot(*np.diff(points, axis=0).T) > gap
    groups = np.split(points, np.flatnonzero(jumps) + 1)
    if len(groups) > 1 and np.hypot(*(groups[0][0] - groups[-1][-1])) <= gap:
        groups[0] = np.vstack([groups.pop(), groups[0]])
    out = []
    for g in groups:
        c = g.mean(axis=0)
        radius = max(float(np.max(np.hypot(*(g - c).T))), 0.1)
        fit = _circle_fit(g, radius) if origin is not None else None
        if fit is not None:
            out.append(fit)
            continue
        if origin is not None:
            rel = g - origin
            dist = np.hypot(*rel.T)
            k = int(np.argmin(dist))
            c = g[k] + radius * rel[k] / max(float(dist[k]), 1e-6)
        out.append((c, radius))
    return out


def _circle_fit(points: np.ndarray, half_chord: float) -> tuple[np.ndarray, float] | None:
    """Least-squares circle (Kasa) through an arc of >= 8 returns, if it is plausible (radius
    between the arc's half chord and 3 times it): a large object's visible arc is shorter than
    its diameter, so the half chord alone would shrink it."""
    if len(points) < 8:
        return None
    a = np.column_stack([points, np.ones(len(points))])
    b = np.einsum("ij,ij->i", points, points)
    sol, *_ = np.linalg.lstsq(a, b, rcond=None)
    centre = 0.5 * sol[:2]
    r2 = sol[2] + centre @ centre
    if not r2 > 0.0:
        return None
    radius = math.sqrt(r2)
    if not half_chord <= radius <= 3.0 * half_chord:
        return None
    return centre, radius


@dataclass
class Track:
    """One object: position (2,) m and velocity (2,) m/s in map at ``time`` s, radius m."""

    position: np.ndarray
    velocity: np.ndarray
    radius: float
    time: float
    seen: int = 1
    still_scans: int = 0  # consecutive updates with a speed under ObstacleTracker.STILL

    def at(self, t: float) -> np.ndarray:
        return self.position + self.moving_velocity * (t - self.time)

    @property
    def moving_velocity(self) -> np.ndarray:
        speed = float(np.hypot(*self.velocity))
        return self.velocity if speed >= ObstacleTracker.STILL else np.zeros(2)


class ObstacleTracker:
    """Nearest-neighbour tracks with an alpha-beta filter (velocity from successive scans)."""

    ALPHA, BETA = 0.5, 0.06
    STILL = 0.15  # m/s: slower is noise on a still object (a buoy stays put)

    def __init__(self, gate: float, timeout: float) -> None:
        self.gate, self.timeout = gate, timeout
        self.tracks: list[Track] = []
        self.last_update = -math.inf  # s, the latest update's time

    def update(self, t: float, objects: list[tuple[np.ndarray, float]]) -> list[Track]:
        self.last_update = t
        free = list(range(len(self.tracks)))
        fresh: list[Track] = []
        for centre, radius in objects:
            best, best_d = None, self.gate
            for i in free:
                tr = self.tracks[i]
                d = float(np.hypot(*(tr.at(t) - centre))) - 0.5 * abs(tr.radius - radius)
                if d < best_d:
                    best, best_d = i, d
            if best is None:
                fresh.append(Track(centre.copy(), np.zeros(2), radius, t))
                continue
            free.remove(best)
            tr = self.tracks[best]
            dt = max(t - tr.time, 1e-3)
            predicted = tr.at(t)
            residual = centre - predicted
            tr.position = predicted + self.ALPHA * residual
            tr.velocity = tr.velocity + (self.BETA / dt) * residual
            speed = float(np.hypot(*tr.velocity))
            if speed > 5.0:  # nothing on a lake moves this fast: a bad association
                tr.velocity *= 5.0 / speed
            tr.radius = max(0.7 * tr.radius + 0.3 * radius, radius)
            tr.time = t
            tr.seen += 1
        self.tracks = [
            tr for i, tr in enumerate(self.tracks) if i not in free or t - tr.time <= self.timeout
        ] + fresh
        return self.tracks


@dataclass(frozen=True)
class AvoidanceResult:
    """One cycle: the velocity (2,) m/s map and yaw rad to track; ``active`` when changed."""

    velocity: np.ndarray
    yaw: float
    active: bool
    message: str = ""
    nearest: float = math.inf  # m, hull to the nearest tracked object's edge
    skip: bool = False  # blocked: the follower should skip ahead


class Avoidance:
    """The avoidance layer of one boat: feed scans with ``observe``, filter with ``step``."""

    def __init__(self, config: AvoidanceConfig | None = None, water: WaterMap | None = None):
        self.config = config or AvoidanceConfig()
        self.water = water
        self.tracker = ObstacleTracker(self.config.track_gate, self.config.track_timeout)
        self.last_scan = -math.inf
        self.events = 0
        self.active = False
        self.head_on = False
        self._blocked_since: tuple[float, float] | None = None  # (t s, along-track s m)
        self._previous: np.ndarray | None = None  # the velocity chosen last cycle
        self._side = 0.0  # +1: the nearest object passed on our left... -1 on our right
        self._last_active = -math.inf  # s: the last cycle that avoided (events debounced)
        self._path_key: object = None  # the path the blocked clock counts progress along
        #: Still objects seen (buoys, moored boats): [x m, y m, radius m] in map, one row each,
        #: the latest sighting. What a re-plan keeps clear of (``still_objects``).
        self._still = np.zeros((0, 3))

    # -- perception --------------------------------------------------------------------------
    def observe(self, t: float, points_body: np.ndarray, pose: tuple[float, float, float]):
        """A scan's returns (base_link, m) seen at time ``t`` s from ``pose`` (map x, y, yaw)."""
        x, y, yaw = pose
        pts = np.asarray(points_body, float).reshape(-1, 2)
        east, north = body_to_map(yaw, pts[:, 0], pts[:, 1])
        world = np.column_stack([x + east, y + north])
        if self.water is not None and len(world):
            segs = self.water.blocked_segments
            reach = float(np.max(np.hypot(*pts.T))) + self.config.map_tolerance
            segs = segs[segments_near(np.array([x, y]), segs, reach)]
            if len(segs):
                world = world[distance_to_segments(world, segs) > self.config.map_tolerance]
        objects = clusters(world, self.config.cluster_gap, np.array([x, y]))
        self._remember_still(self.tracker.update(t, objects))
        self.last_scan = t

    def _remember_still(self, tracks: list[Track]) -> None:
        """Keep every track seen still in ``STILL_SCANS`` scans in a row (a buoy; not a
        swimmer pausing, nor a boat turning back off the shore), the latest sighting replacing
        an older one within the gate."""
        for tr in tracks:
            if tr.time != self.tracker.last_update:
                continue  # coasting: not seen in this scan
            still = float(np.hypot(*tr.velocity)) < ObstacleTracker.STILL
            tr.still_scans = tr.still_scans + 1 if still else 0
            if tr.still_scans < STILL_SCANS:
                continue
            row = np.array([tr.position[0], tr.position[1], tr.radius])
            if len(self._still):
                d = np.hypot(*(self._still[:, :2] - tr.position).T)
                self._still = self._still[d > self.config.track_gate]
            self._still = np.vstack([self._still, row])

    def still_objects(self) -> np.ndarray:
        """(K, 3) [x m, y m, radius m] in map: the still objects seen so far (latest sighting
        each). A re-plan round them (usv_bringup.obstacle_run.reclean_after) keeps its lanes
        out of their keep-out instead of meeting them again."""
        return self._still.copy()

    def follow_path(self, key: object) -> None:
        """The follower's path is ``key`` (any identity): a new path restarts the blocked
        clock, whose progress is measured along one path (a new path starts at 0 m)."""
        if key is not self._path_key:
            self._path_key = key
            self._blocked_since = None

    def tracks(self, t: float) -> list[Track]:
        if t - self.last_scan > self.config.scan_timeout:
            return []
        return self.tracker.tracks

    # -- decision ----------------------------------------------------------------------------
    def step(
        self,
        t: float,
        position: np.ndarray,
        velocity: np.ndarray,
        desired: np.ndarray,
        desired_yaw: float,
        along_track: float,
        path_ahead: np.ndarray | None = None,
    ) -> AvoidanceResult:
        """Filter the follower's desired velocity (map m/s) at time ``t`` s; see the module.

        ``path_ahead`` (P, 2) map m: the path the follower will follow over the horizon (from
        its progress on). With it, Psi stands for a still object while the path keeps out of
        its keep-out and Psi's straight run does for ``still_horizon`` s: the field follows
        the path round a buoy the plan already keeps clear of (its straight run over the whole
        horizon would cut the curve)."""
        cfg = self.config
        tracks = self.tracks(t) if cfg.enabled else []
        desired = np.asarray(desired, float)
        if not tracks:
            return self._inactive(desired, desired_yaw)
        centres = np.array([tr.at(t) for tr in tracks]) - position
        vels = np.array([tr.moving_velocity for tr in tracks])
        # A moving object gets room for its tracked velocity's error: 0.5 s of its speed; one
        # seen still for STILL_SCANS scans (a buoy) the still margin.
        settled = np.array([tr.still_scans >= STILL_SCANS for tr in tracks])
        radii = np.array([tr.radius for tr in tracks])
        keep_out = (
            radii + np.where(settled, cfg.still_keep_out, cfg.keep_out) + 0.5 * np.hypot(*vels.T)
        )
        nearest = float(np.min(np.hypot(*centres.T) - radii - cfg.hull_radius
                               - 0.5 * np.hypot(*vels.T)))  # fmt: skip
        # Hysteresis: while avoiding, Psi must clear a wider circle before it stands again.
        wider = keep_out + (0.5 if self.active else 0.0)
        danger_now = self._psi_danger(desired, centres, vels, wider, position, path_ahead,
                                      keep_out)  # fmt: skip
        if danger_now <= 0.0:
            return self._inactive(desired, desired_yaw, nearest, t)
        candidates = self._candidates(desired)
        cost = np.sum((candidates - desired) ** 2, axis=1) / max(float(desired @ desired), 0.04)
        cost[-1] += 2.0  # stopping is the last resort: going round is cheaper than waiting
        if self.active and self._previous is not None:  # keep to the side chosen: no dithering
            cost += np.sum((candidates - self._previous) ** 2, axis=1) / max(
                float(desired @ desired), 0.04
            )
        danger = self._danger(candidates, centres, vels, keep_out)
        cost += 100.0 * (danger > 0.0) + 100.0 * danger  # a hard constraint, graded when all fail
        cost += 1000.0 * ~self._in_free_space(position, candidates)
        # One episode lasts until the way has been clear for event_gap s: its side and its
        # head-on call hold through brief clear spells (no dithering, one event).
        episode = t - self._last_active <= cfg.event_gap
        if not episode:
            self._side, self.head_on = 0.0, False
        self.head_on = self.head_on or self._head_on(centres, vels, desired)
        # Starboard breaks ties. With a vessel head-on, passing it port to port (it on our
        # left: we turned to starboard) is all but required (COLREG rule 14).
        cost += 0.1 * self._port_of(candidates, desired)
        # Keep to the side of the nearest object chosen when this episode began.
        k = int(np.argmin(np.hypot(*centres.T) - keep_out))
        side = self._pass_side(candidates, centres[k], vels[k], desired)
        # A side with no water to pass on (the shore or a dead zone within the keep-out) is
        # ruled out, even when the episode chose it: it would be a dead end.
        # A still object's sides are those of the path's course past it, not of the field's
        # velocity, which leans toward the lane while the boat is off it (a channel's shore
        # then seemed to close both sides of a buoy). A moving one's stay the velocity's (the
        # path's course squeezed a boat drifting across a channel, 0.63 m: not understood).
        still_k = not np.any(vels[k] != 0.0)
        course = self._course(desired, path_ahead if still_k else None, position + centres[k])
        closed = self._closed_sides(position, centres[k], vels[k], course, float(keep_out[k]))
        for s_closed in closed:
            cost += 50.0 * (side == s_closed)
        port_only = False
        if self.head_on:
            closing = -np.einsum("kj,kj->k", centres, vels) / np.maximum(np.hypot(*centres.T), 1e-6)
            v = int(np.argmax(closing))
            # No water to starboard of it (a narrow channel, the vessel on our side of it):
            # the rule cannot be kept, and waiting in its way is worse than passing to port
            # early, while there is room (the vessel does not see us).
            port_only = v == k and 1.0 in closed and len(closed) < 2
            if not port_only:
                port_pass = candidates[:, 0] * centres[v, 1] - candidates[:, 1] * centres[v, 0] < 0
                cost += 20.0 * port_pass
        if self._side in closed and len(closed) < 2:
            self._side = -self._side
        if self._side:
            cost += 5.0 * (side == -self._side)
        best_i = int(np.argmin(cost))
        best = candidates[best_i]
        if not self._side:
            self._side = float(side[best_i]) or 1.0
        if not episode:
            self.events += 1
        speed = float(np.hypot(*best))
        yaw = math.atan2(best[1], best[0]) if speed > 0.1 else desired_yaw
        self._last_active = t
        self.active = True
        self._previous = best
        skip = self._blocked(t, along_track)
        kind = (
            ("head-on vessel, no room to starboard: passing it to port" if port_only
             else "head-on vessel: giving way to starboard")
            if self.head_on else "avoiding"
        )  # fmt: skip
        message = (
            f"{kind} (event {self.events}): {len(tracks)} object(s), "
            f"nearest {nearest:.1f} m from the hull; "
            f"{speed:.2f} m/s at {math.degrees(yaw):.0f} deg"
        )
        return AvoidanceResult(best, yaw, True, message, nearest, skip)

    def _inactive(self, desired, desired_yaw, nearest=math.inf, t=math.inf) -> AvoidanceResult:
        self.active = False
        if t - self._last_active > self.config.event_gap:
            # The episode is over. Within one, brief clear spells (a boat dithering before a
            # passage it cannot take) do not restart the blocked clock.
            self._blocked_since = None
        self._previous = None
        return AvoidanceResult(desired, desired_yaw, False, "", nearest)

    def _blocked(self, t: float, along: float) -> bool:
        if (
            self._blocked_since is None
            or along - self._blocked_since[1] >= self.config.blocked_progress
        ):
            self._blocked_since = (t, along)
            return False
        if t - self._blocked_since[0] >= self.config.blocked_time:
            self._blocked_since = (t, along)
            return True
        return False

    def _candidates(self, desired: np.ndarray) -> np.ndarray:
        cfg = self.config
        base = math.atan2(desired[1], desired[0])
        cruise = min(cfg.max_speed, max(float(np.hypot(*desired)), 0.3))
        headings = base + np.radians(np.arange(-180.0, 180.0, cfg.heading_step_deg))
        speeds = np.array([1.0, 0.6, 0.3]) * cruise
        if cfg.max_speed > cruise:
            speeds = np.append(speeds, cfg.max_speed)
        v = speeds[:, None, None] * np.stack([np.cos(headings), np.sin(headings)], axis=1)[None]
        return np.vstack([desired[None, :], v.reshape(-1, 2), np.zeros((1, 2))])

    def _psi_danger(
        self, desired, centres, vels, keep_out, position, path_ahead, path_keep_out
    ) -> float:
        """How deep and soon the follower's velocity Psi enters a keep-out (0 = never): a
        moving object by the velocity check over the horizon; a still one, given the path
        ahead, by the path itself (against ``path_keep_out``: no hysteresis, the path does not
        dither) and Psi's straight run for ``still_horizon`` s."""
        still = ~np.any(vels != 0.0, axis=1)
        if path_ahead is None or len(path_ahead) == 0 or not still.any():
            return float(self._danger(desired[None, :], centres, vels, keep_out)[0])
        move = ~still
        danger = 0.0
        if move.any():
            danger += float(self._danger(desired[None, :], centres[move], vels[move],
                                         keep_out[move])[0])  # fmt: skip
        danger += float(self._danger(desired[None, :], centres[still], vels[still],
                                     keep_out[still], self.config.still_horizon)[0])  # fmt: skip
        rel = np.asarray(path_ahead, float) - position
        gap = np.hypot(rel[:, None, 0] - centres[None, still, 0],
                       rel[:, None, 1] - centres[None, still, 1]).min(axis=0)  # fmt: skip
        depth = np.maximum(path_keep_out[still] - gap, 0.0) / path_keep_out[still]
        return danger + float(np.sum(depth))

    def _danger(
        self, cand: np.ndarray, centres, vels, keep_out, horizon: float | None = None
    ) -> np.ndarray:
        """(N,) how deep and how soon each candidate velocity enters any keep-out circle within
        ``horizon`` s (default the config's) at constant velocities (0 = never)."""
        T = self.config.horizon if horizon is None else horizon
        w = vels[None, :, :] - cand[:, None, :]  # object velocity relative to the boat (N, K, 2)
        p = centres[None, :, :]
        ww = np.maximum(np.einsum("nkj,nkj->nk", w, w), 1e-9)
        t_min = np.clip(-np.einsum("nkj,nkj->nk", p, w) / ww, 0.0, T)
        closest = np.hypot(*(p + w * t_min[:, :, None]).transpose(2, 0, 1))
        depth = np.maximum(keep_out[None, :] - closest, 0.0) / keep_out[None, :]
        # Soonest entry: smallest t >= 0 with |p + w t| = R.
        pw = np.einsum("nkj,nkj->nk", p, w)
        pp = np.einsum("kj,kj->k", centres, centres)[None, :]
        disc = pw**2 - ww * (pp - keep_out[None, :] ** 2)
        t_in = np.where(
            pp <= keep_out[None, :] ** 2, 0.0, (-pw - np.sqrt(np.maximum(disc, 0.0))) / ww
        )
        urgency = 1.0 + (T - np.clip(t_in, 0.0, T)) / T
        return np.sum(np.where(depth > 0.0, depth * urgency, 0.0), axis=1)

    @staticmethod
    def _pass_side(
        cand: np.ndarray, centre: np.ndarray, vel: np.ndarray, desired: np.ndarray
    ) -> np.ndarray:
        """(N,) +1 where candidate velocity ``cand`` passes the object (``centre`` relative to
        the boat, m; ``vel`` m/s) with it on our left, -1 on our right, 0 for stopping. An
        object ahead (or abeam): the side of the candidate's heading it is on now. One astern
        (overtaking): the side of the desired course it is on at the closest approach, i.e.
        the side it will pass on (now it may lie on the other side of a turn away from it)."""
        now = np.sign(cand[:, 0] * centre[1] - cand[:, 1] * centre[0])
        if float(centre @ desired) >= 0.0:
            return now
        u = desired / max(float(np.hypot(*desired)), 1e-6)
        w = vel[None, :] - cand
        ww = np.maximum(np.einsum("nj,nj->n", w, w), 1e-9)
        t = np.maximum(-(w @ centre) / ww, 0.0)
        rel = centre[None, :] + w * t[:, None]
        later = np.sign(rel[:, 1] * u[0] - rel[:, 0] * u[1])
        # A candidate whose closest approach is now (it opens the distance from here on)
        # passes the object on no side: keeping the episode's side must not make moving away
        # dearer than stopping (a boat past a buoy stood still beside it for good).
        return np.where(np.any(cand != 0.0, axis=1) & (t > 0.0), later, 0.0)

    @staticmethod
    def _course(desired: np.ndarray, path_ahead: np.ndarray | None, obj: np.ndarray):
        """(2,) the direction (map) the boat passes the object at ``obj`` (map m) on: the
        path's tangent at its point nearest the object, given the path ahead (P, 2) m; else
        ``desired`` (m/s) itself."""
        if path_ahead is None or len(path_ahead) < 2:
            return desired
        pts = np.asarray(path_ahead, float)
        i = int(np.argmin(np.hypot(*(pts - obj).T)))
        tangent = pts[min(i + 1, len(pts) - 1)] - pts[max(i - 1, 0)]
        norm = float(np.hypot(*tangent))
        return tangent / norm * float(np.hypot(*desired)) if norm > 1e-6 else desired

    def _closed_sides(
        self, position: np.ndarray, centre: np.ndarray, vel: np.ndarray, desired: np.ndarray,
        keep_out: float,
    ) -> list:  # fmt: skip
        """The sides (+1: object on our left, -1: on our right) on which the boat at
        ``position`` (map m), heading along ``desired``, cannot pass the object ``centre`` m
        from it (moving at ``vel`` m/s) ``keep_out`` m off, for want of free water abeam of
        it and a keep-out before and after, where it will be when abeam (within the
        horizon). When neither side has that room, the one with less (by over ``ROOM_TIE``):
        the other is the better of two tight passages, not a dead end like it."""
        room = self._room(position, centre, vel, desired, keep_out)
        out = [s for s in (1.0, -1.0) if room[s] < keep_out]
        if len(out) == 2 and abs(room[1.0] - room[-1.0]) > ROOM_TIE:
            out = [min(out, key=room.get)]
        return out

    def _room(
        self, position: np.ndarray, centre: np.ndarray, vel: np.ndarray, desired: np.ndarray,
        keep_out: float,
    ) -> dict:  # fmt: skip
        """{side: m} the widest offset up to ``keep_out`` (in 0.25 m steps, 0 = none) at which
        the boat can pass the object on that side (see :meth:`_closed_sides`); both
        ``keep_out`` without a water map."""
        if self.water is None:
            return {1.0: keep_out, -1.0: keep_out}
        u = desired / max(float(np.hypot(*desired)), 1e-6)
        left = np.array([-u[1], u[0]])
        along, closing = float(centre @ u), float((vel - desired) @ u)
        t = -along / closing if along * closing < 0.0 else 0.0  # it comes abeam then
        obj = position + centre + vel * min(t, self.config.horizon)
        offsets = np.append(np.arange(keep_out, 0.0, -0.25), 0.0)  # widest first
        room = {}
        for s, normal in ((1.0, -left), (-1.0, left)):
            abeam = obj[None, :] + offsets[:, None] * normal[None, :]
            pts = np.stack([abeam, abeam - offsets[:, None] * u, abeam + offsets[:, None] * u], 1)
            free = self.water.free(pts.reshape(-1, 2), self.config.map_margin)
            ok = free.reshape(len(offsets), 3).all(axis=1)
            room[s] = float(offsets[int(np.argmax(ok))]) if ok.any() else 0.0
        return room

    def _in_free_space(self, position: np.ndarray, cand: np.ndarray) -> np.ndarray:
        """(N,) bool: the candidate's straight run for map_lookahead s stays in free space."""
        if self.water is None:
            return np.ones(len(cand), bool)
        cfg = self.config
        times = np.linspace(0.5, cfg.map_lookahead, 5)
        pts = position[None, None, :] + cand[:, None, :] * times[None, :, None]
        ok = self.water.free(pts.reshape(-1, 2), cfg.map_margin).reshape(len(cand), len(times))
        return ok.all(axis=1)

    def _head_on(self, centres, vels, desired) -> bool:
        """A vessel under way ahead on a near-reciprocal course."""
        cfg = self.config
        d = desired / max(float(np.hypot(*desired)), 1e-6)
        speed = np.hypot(*vels.T)
        cos_limit = math.cos(math.radians(cfg.head_on_angle_deg))
        reciprocal = -(vels @ d) >= cos_limit * np.maximum(speed, 1e-9)
        dist = np.maximum(np.hypot(*centres.T), 1e-6)
        ahead = (centres @ d) >= math.cos(math.radians(2.0 * cfg.head_on_angle_deg)) * dist
        return bool(np.any((speed >= cfg.head_on_speed) & reciprocal & ahead))

    @staticmethod
    def _port_of(cand: np.ndarray, desired: np.ndarray) -> np.ndarray:
        """(N,) 1 for candidates turned to port (left) of the desired course by over 5 deg."""
        cross = desired[0] * cand[:, 1] - desired[1] * cand[:, 0]
        dot = cand @ desired
        turn = np.arctan2(cross, dot)
        return (turn > math.radians(5.0)).astype(float)


def skip_target(
    points: np.ndarray, s: np.ndarray, along: float, tracks: list[Track], t: float, keep_out: float
) -> float | None:
    """The arc length (m) to rejoin a path sampled at ``points`` (N, 2) / ``s`` (N,) past every
    object near it ahead of ``along``; None when nothing ahead is near the path."""
    ahead = s > along
    if not tracks or not ahead.any():
        return None
    pts, ss = points[ahead], s[ahead]
    centres = np.array([tr.at(t) for tr in tracks])
    reach = np.array([tr.radius for tr in tracks]) + keep_out + 1.0
    d = np.hypot(pts[:, None, 0] - centres[None, :, 0], pts[:, None, 1] - centres[None, :, 1])
    near = np.any(d < reach[None, :], axis=1)
    if not near.any():
        return None
    first = int(np.argmax(near))
    clear = np.flatnonzero(~near[first:])
    return float(ss[first + clear[0]]) if clear.size else None
