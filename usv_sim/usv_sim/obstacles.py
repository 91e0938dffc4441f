"""Obstacles on the simulated lake: circles that float still, drift or move (no ROS here).

Each obstacle is a circle (radius m) with a start position and a velocity in ``map`` (m, m/s);
it moves at constant velocity, or as a random walk of its velocity (``walk``: std of the
velocity change, m/s per sqrt(s), speed capped at ``max_speed``). Nothing leaves the water: an
obstacle whose next position would come within its radius of the shore or an island bounces
(its velocity reverses). Obstacles do not see the boat: a swimmer or a rowing boat that has not
noticed it is the case that matters.

Sources (``obstacle_source``): a GeoJSON file (format in ``config/missions/README.md``,
"Obstacle files") or ``random:K`` (K seeded obstacles drawn by :func:`random_obstacles`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from usv_common.mission_header import (
    MissionFileError,
    MissionHeader,
    fail,
    is_number,
    parse_document,
    position,
    read_text,
    to_map,
)
from usv_common.water import WaterMap, distance_to_segments

#: Largest obstacle radius a file may give (m): a circle larger than a ship is a map feature.
MAX_RADIUS = 50.0
#: Fastest a file's obstacle may move (m/s).
MAX_SPEED = 20.0
#: Random obstacles start at least this far from home (m): the boat must get going first.
START_CLEARANCE = 15.0


class ObstacleFileError(MissionFileError):
    """An obstacle file or ``random:K`` spec is unusable; the message is one line."""


@dataclass(frozen=True)
class Obstacle:
    """One obstacle at the start: ``x``, ``y`` (m, map), ``vx``, ``vy`` (m/s, map)."""

    name: str
    kind: str
    radius: float
    x: float
    y: float
    vx: float = 0.0
    vy: float = 0.0
    walk: float = 0.0
    max_speed: float = 0.0


class ObstacleField:
    """The obstacles' states over time; ``advance(dt)`` moves them, the arrays are the state."""

    def __init__(self, obstacles: list[Obstacle], water: WaterMap | None, seed: int = 0) -> None:
        self.obstacles = list(obstacles)
        self.water = water
        self.names = [o.name for o in obstacles]
        self.kinds = [o.kind for o in obstacles]
        self.radius = np.array([o.radius for o in obstacles], float)
        self.position = np.array([[o.x, o.y] for o in obstacles], float).reshape(-1, 2)
        self.velocity = np.array([[o.vx, o.vy] for o in obstacles], float).reshape(-1, 2)
        self.walk = np.array([o.walk for o in obstacles], float)
        cap = [o.max_speed or max(math.hypot(o.vx, o.vy), 0.3) * 1.5 for o in obstacles]
        self.max_speed = np.array(cap, float)
        self.time = 0.0
        self._rng = np.random.default_rng(seed)

    def __len__(self) -> int:
        return len(self.obstacles)

    def advance(self, dt: float) -> None:
        """Move every obstacle by ``dt`` s (random walks drawn, bounces off land)."""
        self.time += dt
        if len(self) == 0 or dt <= 0.0:
            return
        walking = self.walk > 0.0
        if walking.any():
            kick = self._rng.normal(0.0, 1.0, (len(self), 2)) * (self.walk * math.sqrt(dt))[:, None]
            self.velocity[walking] += kick[walking]
            speed = np.hypot(self.velocity[:, 0], self.velocity[:, 1])
            over = speed > self.max_speed
            self.velocity[over] *= (self.max_speed[over] / speed[over])[:, None]
        moving = np.any(self.velocity != 0.0, axis=1)
        if not moving.any():
            return
        proposed = self.position + self.velocity * dt
        ok = np.ones(len(self), bool)
        if self.water is not None:
            idx = np.flatnonzero(moving)
            p = proposed[idx]
            segs = self.water.land_segments
            # Only the shore within reach of one of them can make it bounce (cheap to sort out).
            near = segs[_boxes_near(p, segs, float(np.max(self.radius[idx])))]
            clear = self.water.in_water(p) & (distance_to_segments(p, near) > self.radius[idx])
            ok[idx] = clear
        self.position[ok] = proposed[ok]
        self.velocity[~ok] *= -1.0  # bounce: back the way it came

    def truth(self) -> list[dict]:
        """The states now: name, kind, radius m, x, y m, vx, vy m/s (map)."""
        return [
            {
                "id": self.names[i],
                "kind": self.kinds[i],
                "radius": float(self.radius[i]),
                "x": float(self.position[i, 0]),
                "y": float(self.position[i, 1]),
                "vx": float(self.velocity[i, 0]),
                "vy": float(self.velocity[i, 1]),
            }
            for i in range(len(self))
        ]


def _boxes_near(points: np.ndarray, segments: np.ndarray, reach: float) -> np.ndarray:
    """(M,) bool: segments whose bounding box comes within ``reach`` (m) of one of ``points``
    (P, 2): the only ones that can lie within ``reach`` of it."""
    seg_lo = np.minimum(segments[:, :2], segments[:, 2:])[None, :, :]
    seg_hi = np.maximum(segments[:, :2], segments[:, 2:])[None, :, :]
    p = points[:, None, :]
    return np.any(np.all((seg_hi >= p - reach) & (seg_lo <= p + reach), axis=2), axis=0)


def _number(label: str, where: str, props: dict, key: str, default=None) -> float:
    value = props.get(key, default)
    if not is_number(value) or not math.isfinite(value):
        raise fail(label, f"{where}: {key} must be a finite number, got {value!r}")
    return float(value)


def parse_obstacles(
    text: str, label: str, header: MissionHeader, water: WaterMap | None
) -> list[Obstacle]:
    """Obstacle GeoJSON ``text`` -> obstacles in ``map``; ObstacleFileError (one line) when a
    position, radius or velocity is missing, not finite, out of range, or not in the water."""
    try:
        doc = parse_document(text, label)
    except MissionFileError as exc:
        raise ObstacleFileError(str(exc)) from None
    features = doc.get("features")
    if not isinstance(features, list):
        raise ObstacleFileError(f"{label}: 'features' is not a list")
    out: list[Obstacle] = []
    try:
        for i, feature in enumerate(features):
            geom = feature.get("geometry") if isinstance(feature, dict) else None
            props = feature.get("properties") if isinstance(feature, dict) else None
            props = props if isinstance(props, dict) else {}
            name = props.get("name") if isinstance(props.get("name"), str) else f"obstacle_{i}"
            where = f"feature {i} ({name})"
            if not isinstance(geom, dict) or geom.get("type") != "Point":
                raise fail(label, f"{where}: geometry is not a Point")
            lonlat = np.array([position(label, geom.get("coordinates"), where)], float)
            x, y = to_map(header.frame, f"{label}: {where}", lonlat)[0]
            radius = _number(label, where, props, "radius_m")
            if not 0.0 < radius <= MAX_RADIUS:
                raise fail(
                    label, f"{where}: radius_m must be > 0 and <= {MAX_RADIUS:g}, got {radius:g}"
                )
            vel = props.get("velocity_mps", [0.0, 0.0])
            if (
                not isinstance(vel, list)
                or len(vel) != 2
                or not all(is_number(v) and math.isfinite(v) for v in vel)
            ):
                raise fail(
                    label, f"{where}: velocity_mps must be [east, north] finite m/s, got {vel!r}"
                )
            vx, vy = float(vel[0]), float(vel[1])
            walk = _number(label, where, props, "random_walk_mps", 0.0)
            cap = _number(label, where, props, "max_speed_mps", 0.0)
            if (
                math.hypot(vx, vy) > MAX_SPEED
                or not 0.0 <= walk <= MAX_SPEED
                or not 0.0 <= cap <= MAX_SPEED
            ):
                raise fail(label, f"{where}: speeds must be within 0-{MAX_SPEED:g} m/s")
            if water is not None and not water.in_water(np.array([[x, y]]))[0]:
                raise fail(label, f"{where}: at ({x:.1f}, {y:.1f}) m, not in the lake's water")
            kind = props.get("kind") if isinstance(props.get("kind"), str) else "obstacle"
            out.append(Obstacle(name, kind, radius, float(x), float(y), vx, vy, walk, cap))
    except MissionFileError as exc:
        raise ObstacleFileError(str(exc)) from None
    return out


def load_obstacles(path: str, header: MissionHeader, water: WaterMap | None) -> list[Obstacle]:
    try:
        text, label = read_text(path)
    except MissionFileError as exc:
        raise ObstacleFileError(str(exc)) from None
    return parse_obstacles(text, label, header, water)


def random_obstacles(count: int, water: WaterMap, home: np.ndarray, seed: int) -> list[Obstacle]:
    """``count`` obstacles drawn with ``seed``: static buoys (r 0.3-0.6 m), swimmers (r 0.4 m,
    0.3-1 m/s random walk), rowing boats (r 1-1.5 m, 1-2 m/s straight on, bouncing off the
    shore) and drifting logs (r 0.3-1 m, 0.02-0.15 m/s); each starts in the water, clear of
    land by its radius + 1 m and at least START_CLEARANCE from ``home``."""
    rng = np.random.default_rng(seed)
    lo, hi = water.shore.min(axis=0), water.shore.max(axis=0)
    out: list[Obstacle] = []
    attempts = 0
    while len(out) < count:
        attempts += 1
        if attempts > 20000 * max(count, 1):
            raise ObstacleFileError(f"random:{count}: no room for {count} obstacles in the water")
        kind = ("buoy", "swimmer", "boat", "log")[int(rng.integers(4))]
        radius = {
            "buoy": rng.uniform(0.3, 0.6),
            "swimmer": 0.4,
            "boat": rng.uniform(1.0, 1.5),
            "log": rng.uniform(0.3, 1.0),
        }[kind]
        p = rng.uniform(lo, hi)
        if math.hypot(*(p - home)) < START_CLEARANCE or not water.in_water(p[None])[0]:
            continue
        if distance_to_segments(p[None], water.land_segments)[0] < radius + 1.0:
            continue
        if any(math.hypot(o.x - p[0], o.y - p[1]) < o.radius + radius + 1.0 for o in out):
            continue
        heading = rng.uniform(-math.pi, math.pi)
        speed, walk = {
            "buoy": (0.0, 0.0),
            "swimmer": (rng.uniform(0.3, 1.0), 0.15),
            "boat": (rng.uniform(1.0, 2.0), 0.0),
            "log": (rng.uniform(0.02, 0.15), 0.02),
        }[kind]
        vx, vy = speed * math.cos(heading), speed * math.sin(heading)
        cap = max(speed, 0.05) if walk > 0.0 else 0.0
        out.append(
            Obstacle(f"{kind}_{len(out)}", kind, float(radius), *map(float, p), vx, vy, walk, cap)
        )
    return out


def obstacle_source(spec: str, header: MissionHeader, water: WaterMap, seed: int) -> list[Obstacle]:
    """The obstacles of ``spec``: '' (none), ``random:K`` or a GeoJSON file path."""
    spec = spec.strip()
    if not spec:
        return []
    if spec.startswith("random:"):
        tail = spec.split(":", 1)[1]
        if not tail.isdigit() or not 0 <= int(tail) <= 200:
            raise ObstacleFileError(f"obstacles '{spec}': random:K needs an integer K in 0-200")
        return random_obstacles(int(tail), water, np.asarray(header.home, float), seed)
    return load_obstacles(spec, header, water)
