"""A cleaning mission among obstacles, in one process and without ROS: the simulator's cores
(hull, obstacles, lidar), the follower with its avoidance layer, the allocator, and the
re-cleaning of skipped stretches re-planned with the coverage planner.

What scripts/bench_obstacles.py and the tests run: the same cores as the nodes, fed with the
TRUE state (no EKF) on one schedule: physics every 0.01 s, control at 25 Hz, a scan at 10 Hz.
Scoring (:func:`hull_clearance`): the hull is its 0.80 m x 0.64 m rectangle, an obstacle its
circle; clearance = the distance between them (negative = overlap = a collision).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import shapely
from shapely.geometry import LineString, MultiPolygon, Polygon

from usv_common.frames import map_to_body
from usv_common.vehicle import DEFAULT_VEHICLE
from usv_common.water import WaterMap
from usv_control.allocation import ThrustAllocator
from usv_control.avoidance import Avoidance, AvoidanceConfig, scan_points
from usv_control.follower import PathFollower
from usv_control.gains import FollowerGains
from usv_planner.api import Plan, plan_mission, swept_fraction
from usv_sim.dynamics import HullSimulator
from usv_sim.environment import EnvironmentConfig
from usv_sim.lidar import LidarConfig, LidarModel
from usv_sim.obstacles import Obstacle, ObstacleField

DT = 0.01
CONTROL_EVERY = 4  # steps: 25 Hz, config/follower.yaml rate_hz
SCORE_EVERY = 5  # steps: 20 Hz, the ground truth's rate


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


def stretch_points(follower: PathFollower, a: float, b: float) -> np.ndarray:
    s = np.linspace(a, b, max(2, int(math.ceil((b - a) / 0.5)) + 1))
    return np.array([follower.path.point_at(v) for v in s])


def reclean_plan(plan: Plan, pieces: list[np.ndarray], start_xy: np.ndarray) -> Plan | None:
    """The coverage planner's plan for the cleanable area the skipped ``pieces`` (polylines,
    map m) would have swept, from ``start_xy``; None when nothing is left to clean there."""
    mission = plan.mission
    w = plan.lane_spacing
    swept = shapely.union_all([LineString(p).buffer(0.5 * w) for p in pieces if len(p) >= 2])
    region = swept.intersection(mission.cleanable)
    polys = [
        g
        for g in getattr(region, "geoms", [region])
        if isinstance(g, Polygon) and g.area > 0.05 * w * w
    ]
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
        sub, w, start_xy=np.asarray(start_xy, float), safety_distance=mission.safety_distance
    )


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
) -> dict:
    """One mission; returns the summary figures (see the module) and the tracks."""
    gains = gains or FollowerGains()
    home = np.asarray(plan.mission.home, float)
    hull = HullSimulator(environment=environment or EnvironmentConfig(), dt=DT, seed=seed,
                         x=home[0], y=home[1], yaw=0.0)  # fmt: skip
    field = ObstacleField(obstacles, water, seed)
    scanner = LidarModel(lidar or LidarConfig(), water, seed + 7) if len(field) else None
    av = Avoidance(avoidance or AvoidanceConfig(), water) if scanner else None
    allocator = ThrustAllocator(DEFAULT_VEHICLE)
    follower = PathFollower(plan.path, gains)
    follower.avoidance = av
    limit = time_limit or 3.0 * follower.length / gains.eta + 600.0
    track, obstacle_tracks = [], []
    min_clear = math.inf
    worst: dict = {}
    contact = np.zeros(len(field), bool)
    collisions = 0
    skipped: list[tuple[float, float]] = []
    recleaned_m = 0.0
    phase = "clean"
    done_at = None
    forces = np.zeros(DEFAULT_VEHICLE.thruster_count)
    steps = 0
    cfg_scan = scanner.config if scanner else None
    while hull.time < limit:
        st = hull.state
        if scanner is not None and steps % 10 == 0:
            field.advance(hull.time - field.time)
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
            if out.done:
                if phase == "clean":
                    skipped = list(follower.skipped)
                    pieces = [stretch_points(follower, a, b) for a, b in skipped]
                    again = (
                        reclean_plan(plan, pieces, np.array([st.x, st.y]))
                        if (reclean and pieces)
                        else None
                    )
                    if again is not None and len(again.path) >= 2:
                        phase = "reclean"
                        recleaned_m = float(again.stats["length_m"])
                        follower = PathFollower(again.path, gains)
                        follower.avoidance = av
                    else:
                        phase = "done"
                elif phase == "reclean":
                    skipped += [(a, b) for a, b in follower.skipped]  # skipped again: lost
                    phase = "done"
                if phase == "done":
                    done_at = hull.time
                    break
        hull.step(forces)
        steps += 1
    if phase == "clean":  # out of time: what was skipped so far
        skipped = list(follower.skipped)
    track_xy = np.array(track)
    return {
        "completed": done_at is not None,
        "mission_s": done_at if done_at is not None else math.nan,
        "swept_fraction": float(swept_fraction(plan.mission, track_xy)),
        "min_obstacle_clearance_m": min_clear if len(field) else None,
        "collisions": collisions,
        "closest_approach": worst,
        "avoidance_events": av.events if av else 0,
        "skipped_m": float(sum(b - a for a, b in skipped)),
        "recleaned_m": recleaned_m,
        "track": track_xy,
        "obstacle_tracks": np.array(obstacle_tracks),
    }
