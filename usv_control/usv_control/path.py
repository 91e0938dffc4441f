"""Reference paths for the follower: lines and circular fillets, arc length, nearest point.

A plan's path is a polyline in ``map`` (m) with sharp corners (lanes 2 m apart joined by short
turn segments). The follower tracks a *reference path* built from it: the same polyline with
every corner replaced by a circular arc of radius ``corner_radius`` tangent to both legs. The
rounding is bounded and documented:

* a corner with deflection ``phi`` is cut where the arc meets its legs, at the tangent length
  ``t = min(r tan(phi / 2), r, half of each adjacent leg)`` from the vertex: fillets never
  overlap, the path's end points stay where they are, and a sharp turn (phi > 90 deg) gets a
  tighter arc (radius ``t / tan(phi / 2)`` < r) rather than a longer cut;
* so the rounded path leaves the polyline at most ``t <= r`` before each corner and passes
  within ``t tan(phi / 4) <= r`` of the vertex (0.41 r at 90 deg): ``corner_deviation`` is the
  largest such distance of the path;
* a corner too tight to fillet (a reversal, phi near pi) stays sharp; the speed profile then
  brings the boat almost to rest there.

Nearest point (the vector field's ``s(t)``): adjacent lanes are only w apart, so the global
nearest point may jump lanes. ``ReferencePath.project`` searches only the arc-length window
``[s_hint - back, s_hint + ahead]`` around the current progress; called every control cycle
with the previous result as the hint, it follows the local minimum of the distance and never
jumps to a piece of path that is more than ``ahead`` metres further along (the lane-to-lane
turn alone is about w long). Two rules make it well defined at corners left sharp: the search
does not look past a sharp corner until the progress is within ``SHARP_CORNER_REACH`` of it (so
the boat drives into a dead-end spur's tip instead of turning early), and equally near points on
two pieces (a path that doubles back on itself) resolve to the later one (so the boat, once at
the tip, follows the way back instead of being pulled forward again).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

#: Points closer than this (m) are one point; legs shorter than this are dropped.
POINT_TOLERANCE = 1e-6
#: Corners whose fillet radius would be below this (m) stay sharp.
MIN_FILLET_RADIUS = 1e-3
#: The nearest-point search passes a sharp corner only once the progress is this close (m).
SHARP_CORNER_REACH = 0.05
#: Nearest points on different pieces closer in distance than this (m) tie: the later wins.
TIE_TOLERANCE = 1e-6

LINE = 0
ARC = 1


class PathError(ValueError):
    """A path that cannot be followed; the message says why, in one line."""


def clean_waypoints(points: object) -> np.ndarray:
    """Validate a path's points and drop consecutive repeats (see ``clean_waypoints_indexed``)."""
    return clean_waypoints_indexed(points)[0]


def clean_waypoints_indexed(points: object) -> tuple[np.ndarray, np.ndarray]:
    """Validate a path's points and drop consecutive repeats; also return the kept indices.

    Parameters
    ----------
    points : array-like (N, 2) of map coordinates (m).

    Returns
    -------
    (np.ndarray (M, 2), M >= 2, no two consecutive points closer than ``POINT_TOLERANCE``;
     np.ndarray (M,) of their indices in ``points``)

    Raises
    ------
    PathError : not an (N, 2) array of finite numbers, or fewer than 2 distinct points.
    """
    try:
        pts = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise PathError("path points are not numbers") from None
    if pts.size == 0:
        raise PathError("path is empty")
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise PathError(f"path points must have shape (N, 2), got {pts.shape}")
    if not np.all(np.isfinite(pts)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(pts), axis=1))[0])
        raise PathError(f"path point {bad} is not finite")
    step = np.hypot(*np.diff(pts, axis=0).T)
    keep = np.concatenate(([True], step > POINT_TOLERANCE))
    if np.count_nonzero(keep) < 2:
        raise PathError(
            "path has 1 point" if keep.size == 1 else "path has fewer than 2 distinct points"
        )
    return pts[keep], np.flatnonzero(keep)


@dataclass(frozen=True)
class Projection:
    """Nearest point of a path to a position, within a search window.

    s : arc length of the nearest point (m from the path start).
    point : the nearest point (map, m).
    tangent : unit tangent T at s (map).
    curvature : signed curvature kappa at s (1/m, positive turning left).
    offset : signed cross-track error e = (x - point) . N, N = left normal (m, + left of path).
    distance : |x - point| (m); equals |offset| unless the point is a sharp corner or an end.
    interior : True when the nearest point is inside a piece (x - point is normal to T).
    element : index of the piece (line or arc) holding the nearest point.
    waypoint : index i of the original waypoint leg [i, i + 1] the point belongs to.
    """

    s: float
    point: np.ndarray
    tangent: np.ndarray
    curvature: float
    offset: float
    distance: float
    interior: bool
    element: int
    waypoint: int


class ReferencePath:
    """A planar path of line segments and circular arcs, parameterised by arc length (m, map).

    Build one with ``ReferencePath.from_waypoints(points, corner_radius)``; ``corner_radius=0``
    gives the polyline itself (sharp corners).
    """

    def __init__(
        self,
        waypoints: np.ndarray,
        kind: np.ndarray,
        s0: np.ndarray,
        length: np.ndarray,
        start: np.ndarray,
        direction: np.ndarray,
        center: np.ndarray,
        radius: np.ndarray,
        turn: np.ndarray,
        leg: np.ndarray,
        deviation: float,
        source_index: np.ndarray | None = None,
    ) -> None:
        self.waypoints = waypoints
        #: index in the caller's point list of each waypoint (repeats were dropped)
        self.source_index = (
            np.arange(len(waypoints)) if source_index is None else np.asarray(source_index)
        )
        self.kind = kind
        self.s0 = s0
        self.element_length = length
        self.start = start
        self.direction = direction  # lines: unit direction; arcs: unit tangent at the start
        self.center = center
        self.radius = radius
        self.turn = turn  # arcs: +1 counter-clockwise (left), -1 clockwise
        self.leg = leg  # original waypoint leg of each piece (arcs: the incoming leg)
        self.length = float(s0[-1] + length[-1])
        self.corner_deviation = deviation
        # Start angle of each arc's first point about its centre.
        rel = start - center
        self.theta0 = np.arctan2(rel[:, 1], rel[:, 0])
        self._s0_list = s0.tolist()
        # Arc lengths of the joints where the tangent jumps (corners left sharp).
        gates = []
        for k in range(len(kind) - 1):
            end_dir = self._eval(k, float(length[k]))[2:4]
            next_dir = self._eval(k + 1, 0.0)[2:4]
            if end_dir[0] * next_dir[0] + end_dir[1] * next_dir[1] < 1.0 - 1e-9:
                gates.append(float(s0[k + 1]))
        self._gates = gates

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_waypoints(cls, points: object, corner_radius: float = 0.0) -> ReferencePath:
        """The reference path through ``points`` (m, map) with corners filleted.

        Raises PathError for an unusable point list (see ``clean_waypoints``).
        """
        if not (math.isfinite(corner_radius) and corner_radius >= 0.0):
            raise ValueError(f"corner_radius must be >= 0 m, got {corner_radius}")
        wp, source_index = clean_waypoints_indexed(points)
        legs = np.diff(wp, axis=0)
        leg_len = np.hypot(legs[:, 0], legs[:, 1])
        leg_dir = legs / leg_len[:, None]
        n_legs = len(legs)
        # Tangent length and radius of each interior corner.
        cut = np.zeros(n_legs + 1)  # tangent length used at waypoint i
        corners: list[tuple[int, float, float]] = []  # (waypoint, radius, deflection)
        deviation = 0.0
        for i in range(1, n_legs):
            d_in, d_out = leg_dir[i - 1], leg_dir[i]
            phi = math.atan2(d_in[0] * d_out[1] - d_in[1] * d_out[0], float(d_in @ d_out))
            if corner_radius <= 0.0 or abs(phi) < 1e-9:
                continue
            half = 0.5 * abs(phi)
            tan_half = math.tan(half) if half < 0.5 * math.pi - 1e-9 else math.inf
            t = min(corner_radius * tan_half, corner_radius, 0.5 * leg_len[i - 1], 0.5 * leg_len[i])
            r = t / tan_half if math.isfinite(tan_half) else 0.0
            if r < MIN_FILLET_RADIUS:
                continue
            cut[i] = t
            corners.append((i, r, phi))
            deviation = max(deviation, t * math.tan(0.5 * half))  # vertex to arc midpoint
        corner_at = {i: (r, phi) for i, r, phi in corners}

        kinds, starts, dirs, lens, centers, radii, turns, leg_of = [], [], [], [], [], [], [], []

        def add_line(p: np.ndarray, d: np.ndarray, length: float, leg: int) -> None:
            if length > POINT_TOLERANCE:
                kinds.append(LINE)
                starts.append(p)
                dirs.append(d)
                lens.append(length)
                centers.append(np.zeros(2))
                radii.append(0.0)
                turns.append(0.0)
                leg_of.append(leg)

        for i in range(n_legs):
            p_start = wp[i] + cut[i] * leg_dir[i]
            add_line(p_start, leg_dir[i], leg_len[i] - cut[i] - cut[i + 1], i)
            if i + 1 in corner_at:
                r, phi = corner_at[i + 1]
                sign = 1.0 if phi > 0 else -1.0
                a = wp[i + 1] - cut[i + 1] * leg_dir[i]
                normal = np.array([-leg_dir[i][1], leg_dir[i][0]]) * sign
                kinds.append(ARC)
                starts.append(a)
                dirs.append(leg_dir[i])
                lens.append(r * abs(phi))
                centers.append(a + r * normal)
                radii.append(r)
                turns.append(sign)
                leg_of.append(i)
        length = np.array(lens)
        s0 = np.concatenate(([0.0], np.cumsum(length)[:-1]))
        return cls(
            waypoints=wp,
            kind=np.array(kinds, dtype=int),
            s0=s0,
            length=length,
            start=np.array(starts),
            direction=np.array(dirs),
            center=np.array(centers),
            radius=np.array(radii),
            turn=np.array(turns),
            leg=np.array(leg_of, dtype=int),
            deviation=deviation,
            source_index=source_index,
        )

    # ------------------------------------------------------------------ evaluation
    @property
    def end_point(self) -> np.ndarray:
        return self.waypoints[-1].copy()

    @property
    def end_tangent(self) -> np.ndarray:
        return self.tangent_at(self.length)

    @property
    def sharp_corners(self) -> tuple[float, ...]:
        """Arc lengths (m, ascending) of the joints where the tangent jumps (corners left sharp,
        e.g. reversals)."""
        return tuple(self._gates)

    def element_at(self, s: float) -> int:
        """Index of the piece holding arc length ``s`` (a joint belongs to the next piece)."""
        k = bisect.bisect_right(self._s0_list, s) - 1
        return min(max(k, 0), len(self._s0_list) - 1)

    def _eval(self, k: int, sigma: float) -> tuple[float, float, float, float, float]:
        """(px, py, tx, ty, kappa) at local arc length ``sigma`` of piece ``k``."""
        if self.kind[k] == LINE:
            d = self.direction[k]
            p = self.start[k]
            return p[0] + sigma * d[0], p[1] + sigma * d[1], d[0], d[1], 0.0
        r = self.radius[k]
        turn = self.turn[k]
        ang = self.theta0[k] + turn * sigma / r
        c = self.center[k]
        ca, sa = math.cos(ang), math.sin(ang)
        # Tangent of a circle traversed with sign ``turn``: turn * (-sin, cos).
        return c[0] + r * ca, c[1] + r * sa, -turn * sa, turn * ca, turn / r

    def point_at(self, s: float) -> np.ndarray:
        """Point (map, m) at arc length ``s`` (clamped to [0, length])."""
        s = min(max(s, 0.0), self.length)
        k = self.element_at(s)
        px, py, _, _, _ = self._eval(k, s - self.s0[k])
        return np.array([px, py])

    def tangent_at(self, s: float) -> np.ndarray:
        """Unit tangent (map) at arc length ``s`` (clamped)."""
        s = min(max(s, 0.0), self.length)
        k = self.element_at(s)
        _, _, tx, ty, _ = self._eval(k, min(s - self.s0[k], self.element_length[k]))
        return np.array([tx, ty])

    def curvature_at(self, s: float) -> float:
        s = min(max(s, 0.0), self.length)
        k = self.element_at(s)
        return float(self._eval(k, s - self.s0[k])[4])

    def sample(self, spacing: float) -> np.ndarray:
        """Points (M, 2) every ``spacing`` m of arc length, both ends included."""
        n = max(2, int(math.ceil(self.length / spacing)) + 1)
        return np.array([self.point_at(s) for s in np.linspace(0.0, self.length, n)])

    def waypoint_index(self, s: float) -> int:
        """Index i of the original leg [waypoint i, waypoint i + 1] at arc length ``s``."""
        k = self.element_at(min(max(s, 0.0), self.length))
        if self.kind[k] == ARC and s - self.s0[k] > 0.5 * self.element_length[k]:
            return int(self.leg[k]) + 1
        return int(self.leg[k])

    # ------------------------------------------------------------------ nearest point
    def project(
        self,
        position: np.ndarray,
        s_hint: float,
        back: float = 0.5,
        ahead: float = 1.0,
        stop_at_sharp_corners: bool = True,
    ) -> Projection:
        """Nearest point to ``position`` (map, m), arc length in [s_hint - back, s_hint + ahead].

        ``back`` and ``ahead`` are metres of arc length. Call it every cycle with the previous
        ``Projection.s`` as ``s_hint`` so that the search follows the boat along the path.
        ``stop_at_sharp_corners``: do not search past a sharp corner the progress has not reached
        (for steering; a distance measurement turns it off).
        """
        px, py = float(position[0]), float(position[1])
        lo = max(0.0, s_hint - back)
        hi = min(self.length, s_hint + ahead)
        g = bisect.bisect_right(self._gates, s_hint + SHARP_CORNER_REACH)
        if stop_at_sharp_corners and g < len(self._gates):
            hi = min(hi, self._gates[g])  # not past a sharp corner the boat has not reached
        if hi < lo:  # hint beyond the end: look at the end
            lo = hi
        k0, k1 = self.element_at(lo), self.element_at(hi)
        best = None
        best_d2 = math.inf
        best_d = math.inf
        for k in range(k0, k1 + 1):
            s0 = self.s0[k]
            a = max(0.0, lo - s0)
            b = min(self.element_length[k], hi - s0)
            if b < a:
                continue
            if self.kind[k] == LINE:
                st, d = self.start[k], self.direction[k]
                sigma = (px - st[0]) * d[0] + (py - st[1]) * d[1]
                sig = min(max(sigma, a), b)
                interior = a <= sigma <= b
                candidates = ((sig, interior),)
            else:
                c, r, turn = self.center[k], self.radius[k], self.turn[k]
                ang = math.atan2(py - c[1], px - c[0])
                rel = turn * (ang - self.theta0[k])
                rel = (rel + math.pi) % (2.0 * math.pi) - math.pi  # arcs turn less than pi
                sigma = rel * r
                if a <= sigma <= b:
                    candidates = ((sigma, True),)
                else:  # outside the arc's span: one of the window's ends is nearest
                    candidates = ((a, False), (b, False))
            for sig, interior in candidates:
                qx, qy, tx, ty, kap = self._eval(k, sig)
                d2 = (px - qx) ** 2 + (py - qy) ** 2
                d = math.sqrt(d2)
                tie_to_later = best is not None and best[0] < k and d <= best_d + TIE_TOLERANCE
                if d2 < best_d2 - 1e-18 or tie_to_later:
                    best_d2, best_d = d2, d
                    best = (k, sig, qx, qy, tx, ty, kap, interior)
        assert best is not None  # the window always holds at least one piece
        k, sig, qx, qy, tx, ty, kap, interior = best
        s = float(self.s0[k] + sig)
        # At a sharp joint the tangent of the piece ahead steers (the next leg's direction).
        if not interior and sig >= self.element_length[k] - 1e-12 and k + 1 < len(self.kind):
            _, _, tx, ty, kap = self._eval(k + 1, 0.0)
            k += 1
        dx, dy = px - qx, py - qy
        offset = -dx * ty + dy * tx  # (x - s) . N with N = (-ty, tx)
        leg = int(self.leg[k])
        if self.kind[k] == ARC and s - self.s0[k] > 0.5 * self.element_length[k]:
            leg += 1
        return Projection(
            s=s,
            point=np.array([qx, qy]),
            tangent=np.array([tx, ty]),
            curvature=float(kap),
            offset=float(offset),
            distance=math.sqrt(best_d2),
            interior=bool(interior),
            element=int(k),
            waypoint=leg,
        )


def polyline_cross_track(
    waypoints: np.ndarray,
    track_xy: np.ndarray,
    back: float = 1.0,
    ahead: float = 3.0,
    reacquire: float = 1.0,
) -> np.ndarray:
    """Distance (m) of each point of a driven track to a polyline, progress-aware.

    The track (K, 2), sampled densely (successive points less than ``ahead`` m apart along the
    path), is walked in order, each point projected near the previous one's progress, as the
    follower does; used to measure cross-track error against the *planned* polyline. Where the
    windowed distance exceeds ``reacquire`` m and the nearest point of the whole polyline is
    closer by more than half of that, the walk re-acquires there (after an excursion the
    window would otherwise stay behind the boat for ever).
    """
    path = ReferencePath.from_waypoints(waypoints, 0.0)
    wp = clean_waypoints(waypoints)
    a, ab = wp[:-1], np.diff(wp, axis=0)
    ab2 = np.maximum(np.sum(ab * ab, axis=1), 1e-18)
    s_start = np.concatenate(([0.0], np.cumsum(np.sqrt(ab2))[:-1]))
    out = np.empty(len(track_xy))
    s = 0.0
    for i, p in enumerate(np.asarray(track_xy, dtype=float)):
        proj = path.project(p, s, back, ahead, stop_at_sharp_corners=False)
        s, d = proj.s, proj.distance
        if d > reacquire:
            t = np.clip(np.sum((p - a) * ab, axis=1) / ab2, 0.0, 1.0)
            dist = np.hypot(*(p - (a + t[:, None] * ab)).T)
            k = int(np.argmin(dist))
            if dist[k] < d - 0.5 * reacquire:
                s, d = float(s_start[k] + t[k] * np.sqrt(ab2[k])), float(dist[k])
        out[i] = d
    return out


def leg_cross_track(waypoints: np.ndarray, track_xy: np.ndarray, legs: np.ndarray) -> np.ndarray:
    """Distance (m) of each track point to the planned legs around a known leg index.

    ``legs[i]`` is the leg [waypoint j, waypoint j + 1] the follower steered along at sample i
    (``FollowerOutput.waypoint``, indices into ``clean_waypoints(waypoints)``); the distance is
    to that leg and its two neighbours, so a path that doubles back on itself or passes near
    itself is measured against the pass being driven. Vectorised over the track.
    """
    wp = clean_waypoints(waypoints)
    p = np.asarray(track_xy, dtype=float).reshape(-1, 2)
    legs = np.asarray(legs, dtype=int).reshape(-1)
    best = np.full(len(p), np.inf)
    for offset in (-1, 0, 1):
        i = np.clip(legs + offset, 0, len(wp) - 2)
        a, b = wp[i], wp[i + 1]
        ab = b - a
        t = np.clip(np.sum((p - a) * ab, axis=1) / np.sum(ab * ab, axis=1), 0.0, 1.0)
        d = np.hypot(*(p - (a + t[:, None] * ab)).T)
        np.minimum(best, d, out=best)
    return best
