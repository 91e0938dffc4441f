"""Where the water is, for nodes that are not the planner: the shore, islands and dead zones of a
mission file as rings in ``map``, with vectorised (numpy) geometry on them.

The simulator's lidar casts rays against the shore and islands, the simulator keeps obstacles
in the water, and the avoidance layer keeps the boat out of land and dead zones while it leaves
the path. The planner validates the whole mission file (``usv_planner.mission``, shapely); this
reader only takes the rings it needs, with the same header (``usv_common.mission_header``) and
the same one-line errors (:class:`MissionFileError`). No shapely here: the lidar's hot loop is
a handful of numpy array operations over beams x segments.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from usv_common.mission_header import (
    MissionFileError,
    MissionHeader,
    fail,
    header_of,
    parse_document,
    position,
    read_text,
    to_map,
)


def ring_segments(rings: tuple[np.ndarray, ...]) -> np.ndarray:
    """(M, 4) segments [x0, y0, x1, y1] (m) of closed rings given as (N, 2) vertex arrays."""
    parts = [np.hstack([r, np.roll(r, -1, axis=0)]) for r in rings if len(r) >= 3]
    return np.vstack(parts) if parts else np.zeros((0, 4))


def inside_rings(points: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """(P,) bool: even-odd rule of ``points`` (P, 2) against the rings' ``segments`` (M, 4)."""
    p = np.asarray(points, float).reshape(-1, 2)
    if len(segments) == 0:
        return np.zeros(len(p), bool)
    px, py = p[:, :1], p[:, 1:]
    x0, y0, x1, y1 = (segments[:, i] for i in range(4))
    straddle = (y0 > py) != (y1 > py)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = x0 + (py - y0) * (x1 - x0) / (y1 - y0)
    return (np.count_nonzero(straddle & (px < x_cross), axis=1) % 2) == 1


def distance_to_segments(points: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """(P,) distance (m) from each of ``points`` (P, 2) to the nearest of ``segments`` (M, 4);
    inf when there are none."""
    p = np.asarray(points, float).reshape(-1, 2)
    if len(segments) == 0:
        return np.full(len(p), np.inf)
    a, e = segments[:, :2], segments[:, 2:] - segments[:, :2]
    d = p[:, None, :] - a[None, :, :]
    e2 = np.maximum(np.einsum("ij,ij->i", e, e), 1e-18)
    t = np.clip(np.einsum("pmj,mj->pm", d, e) / e2, 0.0, 1.0)
    nearest = d - t[:, :, None] * e[None, :, :]
    return np.sqrt(np.min(np.einsum("pmj,pmj->pm", nearest, nearest), axis=1))


def cast_segments(
    origin: np.ndarray, directions: np.ndarray, segments: np.ndarray, max_range: float
) -> np.ndarray:
    """(K,) distance (m) along each unit ray ``directions`` (K, 2) from ``origin`` (2,) to the
    first of ``segments`` (M, 4) it meets; inf for none within ``max_range``."""
    k = len(directions)
    if len(segments) == 0:
        return np.full(k, np.inf)
    o = np.asarray(origin, float)
    segs = segments[segments_near(o, segments, max_range)]  # skip what is out of range: cheap
    if len(segs) == 0:
        return np.full(k, np.inf)
    a = segs[:, :2] - o
    e = segs[:, 2:] - segs[:, :2]
    dx, dy = directions[:, :1], directions[:, 1:]
    denom = dx * e[:, 1] - dy * e[:, 0]  # cross(d, e), (K, M)
    cross_ae = a[:, 0] * e[:, 1] - a[:, 1] * e[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = cross_ae / denom
        u = (a[:, 0] * dy - a[:, 1] * dx) / denom
    hit = (np.abs(denom) > 1e-12) & (t >= 0.0) & (u >= 0.0) & (u <= 1.0) & (t <= max_range)
    return np.min(np.where(hit, t, np.inf), axis=1)


def segments_near(origin: np.ndarray, segments: np.ndarray, reach: float) -> np.ndarray:
    """(M,) bool: segments whose bounding box comes within ``reach`` of ``origin``."""
    lo = np.minimum(segments[:, :2], segments[:, 2:]) - reach
    hi = np.maximum(segments[:, :2], segments[:, 2:]) + reach
    return np.all((origin >= lo) & (origin <= hi), axis=1)


def cast_circles(
    origin: np.ndarray, directions: np.ndarray, centers: np.ndarray, radii: np.ndarray
) -> np.ndarray:
    """(K,) distance (m) along each unit ray (K, 2) from ``origin`` to the first circle
    (``centers`` (C, 2), ``radii`` (C,)) it meets; 0 from inside a circle; inf for none."""
    if len(centers) == 0:
        return np.full(len(directions), np.inf)
    p = np.asarray(centers, float) - np.asarray(origin, float)
    along = directions @ p.T  # (K, C)
    miss2 = np.einsum("cj,cj->c", p, p) - along**2
    r2 = np.asarray(radii, float) ** 2
    half = np.sqrt(np.maximum(r2 - miss2, 0.0))
    t = np.where(np.einsum("cj,cj->c", p, p) <= r2, 0.0, along - half)
    hit = (miss2 <= r2) & (along + half >= 0.0)
    return np.min(np.where(hit, t, np.inf), axis=1)


@dataclass(frozen=True, eq=False)
class WaterMap:
    """The water body in ``map`` (m): ``shore`` the exterior ring, ``islands`` and
    ``dead_zones`` rings (each (N, 2), not repeating the first vertex)."""

    shore: np.ndarray
    islands: tuple[np.ndarray, ...] = ()
    dead_zones: tuple[np.ndarray, ...] = ()

    @cached_property
    def land_segments(self) -> np.ndarray:
        """(M, 4) shore and island edges: what a lidar sees and what floats cannot cross."""
        return ring_segments((self.shore, *self.islands))

    @cached_property
    def dead_zone_segments(self) -> np.ndarray:
        return ring_segments(self.dead_zones)

    @cached_property
    def blocked_segments(self) -> np.ndarray:
        """Land and dead-zone edges: the boundary of where the boat may go."""
        return np.vstack([self.land_segments, self.dead_zone_segments])

    def in_water(self, points: np.ndarray) -> np.ndarray:
        """(P,) bool: inside the shore and outside every island."""
        return inside_rings(points, self.land_segments)

    def in_dead_zone(self, points: np.ndarray) -> np.ndarray:
        p = np.asarray(points, float).reshape(-1, 2)
        out = np.zeros(len(p), bool)
        for ring in self.dead_zones:
            out |= inside_rings(p, ring_segments((ring,)))
        return out

    def free(self, points: np.ndarray, margin: float) -> np.ndarray:
        """(P,) bool: in the water, outside the dead zones and ``margin`` (m) from both."""
        p = np.asarray(points, float).reshape(-1, 2)
        ok = self.in_water(p) & ~self.in_dead_zone(p)
        if margin > 0.0 and ok.any():
            ok[ok] = distance_to_segments(p[ok], self.blocked_segments) >= margin
        return ok


def _ring(label: str, where: str, coords, header: MissionHeader) -> np.ndarray:
    if not isinstance(coords, list) or len(coords) < 4:
        raise fail(label, f"{where}: a ring needs at least 4 positions")
    lonlat = np.array([position(label, c, where) for c in coords], float)
    return to_map(header.frame, f"{label}: {where}", lonlat)[:-1]


def water_of(doc: dict, label: str) -> tuple[MissionHeader, WaterMap]:
    """The header and the water of a parsed mission document (see :func:`read_water`)."""
    header = header_of(doc, label)
    features = doc.get("features")
    if not isinstance(features, list):
        raise fail(label, "'features' is not a list")
    shores, islands, dead = [], [], []
    for i, feature in enumerate(features):
        props = feature.get("properties") if isinstance(feature, dict) else None
        role = props.get("role") if isinstance(props, dict) else None
        if role not in ("shoreline", "dead_zone"):
            continue
        geom = feature.get("geometry")
        if not isinstance(geom, dict) or geom.get("type") != "Polygon":
            raise fail(label, f"feature {i} ({role}): geometry is not a Polygon")
        rings = geom.get("coordinates")
        if not isinstance(rings, list) or not rings:
            raise fail(label, f"feature {i} ({role}): no rings")
        parsed = [
            _ring(label, f"feature {i} ({role}) ring {j}", r, header) for j, r in enumerate(rings)
        ]
        if role == "shoreline":
            shores.append(parsed[0])
            islands.extend(parsed[1:])
        else:
            dead.append(parsed[0])  # a dead zone's holes are still no place to go
    if len(shores) != 1:
        raise fail(label, f"{len(shores)} shoreline features (need exactly 1)")
    return header, WaterMap(shores[0], tuple(islands), tuple(dead))


def read_water(path: str | os.PathLike) -> tuple[MissionHeader, WaterMap]:
    """The header and the water of the mission file at ``path``; MissionFileError (one line)."""
    text, label = read_text(path)
    return water_of(parse_document(text, label), label)


__all__ = [
    "MissionFileError",
    "WaterMap",
    "cast_circles",
    "cast_segments",
    "distance_to_segments",
    "inside_rings",
    "read_water",
    "ring_segments",
    "segments_near",
    "water_of",
]
