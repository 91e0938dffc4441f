"""Sweep geometry of one cell: altitude, minimum-altitude direction, monotonicity.

Frames and units: polygons are in ``map`` (x east, y north, metres). A *sweep angle* theta
(rad, in [0, pi)) is the direction of the coverage lanes, measured from +x counter-clockwise.
The lane normal is n(theta) = (-sin theta, cos theta); the *altitude* d(theta) (m) is the extent
of the polygon along n, i.e. the distance between the first and the last lane line that touch it
(thesis Definition 2, eq. 2.1). For boustrophedon coverage the number of lane-to-lane turns
grows with d(theta), so a cell is swept in the direction of least altitude.

Algorithm 1 of the thesis: d(theta) is the width of the convex hull in direction n; it is
piecewise sinusoidal and concave between the directions of hull edges, so its minimum lies at a
sweep angle parallel to a hull edge. ``min_altitude_direction`` evaluates exactly those
candidates (vectorised).

Monotonicity: a polygon is *sweep-monotone* for theta when every line parallel to the lanes
meets it in one segment (possibly a point or empty), i.e. it is monotone with respect to n.
For a simple polygon this holds iff its boundary splits, at its lowest and highest vertex along
n, into two chains along which n.p never decreases (resp. never increases). Floating point and
collinear vertices are handled by a tolerance ``tol`` (m): a chain may step back along n by at
most ``tol`` (default ``MONOTONE_RTOL`` x the polygon's diameter), so collinear or repeated
vertices and rounding noise never make a convex polygon "non-monotone", while a real notch
deeper than ``tol`` always does.
"""

from __future__ import annotations

import math

import numpy as np
from shapely.geometry import Polygon

MONOTONE_RTOL = 1e-9
"""Default monotonicity tolerance relative to the polygon's diameter (dimensionless)."""

LANE_RTOL = 1e-9
"""Relative slack when counting lanes: an altitude of k * w (+ rounding noise) needs k turns."""


def exterior_xy(polygon: Polygon) -> np.ndarray:
    """Exterior ring vertices (K, 2) without the closing repeat, in the ring's own order (m)."""
    xy = np.asarray(polygon.exterior.coords, dtype=float)[:, :2]
    if len(xy) > 1 and np.array_equal(xy[0], xy[-1]):
        xy = xy[:-1]
    return xy


def lane_normal(sweep_angle: float | np.ndarray) -> np.ndarray:
    """Unit normal(s) of lanes with the given sweep angle(s): (-sin, cos), shape (..., 2)."""
    a = np.asarray(sweep_angle, dtype=float)
    return np.stack([-np.sin(a), np.cos(a)], axis=-1)


def altitudes(xy: np.ndarray, sweep_angles: np.ndarray) -> np.ndarray:
    """Altitudes d(theta) (m) of the point set ``xy`` (K, 2) for each sweep angle (rad), (A,)."""
    proj = np.asarray(xy, dtype=float) @ lane_normal(np.atleast_1d(sweep_angles)).T  # (K, A)
    return proj.max(axis=0) - proj.min(axis=0)


def altitude(polygon: Polygon | np.ndarray, sweep_angle: float) -> float:
    """Altitude d(theta) (m): extent of ``polygon`` perpendicular to lanes of angle theta (rad)."""
    xy = exterior_xy(polygon) if isinstance(polygon, Polygon) else np.asarray(polygon, float)
    return float(altitudes(xy, np.array([sweep_angle]))[0])


def edge_directions(xy: np.ndarray) -> np.ndarray:
    """Directions (rad, [0, pi)) of the non-degenerate edges of the closed ring ``xy`` (K, 2)."""
    xy = np.asarray(xy, dtype=float)
    d = np.concatenate([xy[1:], xy[:1]]) - xy
    length = np.hypot(d[:, 0], d[:, 1])
    d = d[length > 0.0]
    return np.mod(np.arctan2(d[:, 1], d[:, 0]), math.pi)


def _canonical_angle(theta: float) -> float:
    """Angle folded into [0, pi) (float rounding can give exactly pi after the modulo)."""
    theta = math.fmod(theta, math.pi)
    if theta < 0.0:
        theta += math.pi
    return 0.0 if theta >= math.pi else theta


def min_altitude_direction(polygon: Polygon) -> tuple[float, float]:
    """Algorithm 1: the sweep angle (rad, [0, pi)) of least altitude and that altitude (m).

    Candidates are the directions of the edges of the polygon's convex hull (the minimum of
    d(theta) is always at one of them); ties go to the first hull edge.
    """
    hull = polygon.convex_hull
    if not isinstance(hull, Polygon) or hull.is_empty:
        raise ValueError("min_altitude_direction: degenerate polygon (no area)")
    xy = exterior_xy(hull)
    thetas = edge_directions(xy)
    d = altitudes(xy, thetas)
    best = int(np.argmin(d))
    return _canonical_angle(float(thetas[best])), float(d[best])


def _default_tol(xy: np.ndarray) -> float:
    span = np.ptp(xy, axis=0)
    return MONOTONE_RTOL * float(np.hypot(span[0], span[1]))


def monotone_mask(xy: np.ndarray, sweep_angles: np.ndarray, tol: float | None = None) -> np.ndarray:
    """For each sweep angle (rad), whether the simple ring ``xy`` (K, 2) is sweep-monotone.

    Vectorised over angles. ``tol`` (m): allowed backtrack along the lane normal (see module).
    """
    xy = np.asarray(xy, dtype=float)
    thetas = np.atleast_1d(np.asarray(sweep_angles, dtype=float))
    k = len(xy)
    if k < 3:
        return np.zeros(len(thetas), dtype=bool)
    if tol is None:
        tol = _default_tol(xy)
    proj = xy @ lane_normal(thetas).T  # (K, A): position of each vertex along the lane normal
    cols = np.arange(len(thetas))
    start = np.argmin(proj, axis=0)
    order = (start[None, :] + np.arange(k)[:, None]) % k
    y = proj[order, cols[None, :]]  # each column rotated to begin at its lowest vertex
    top = np.argmax(y, axis=0)
    rising = np.arange(k)[:, None] <= top[None, :]
    # Rising chain (lowest -> highest vertex): never below its running maximum by more than tol.
    run_max = np.maximum.accumulate(np.where(rising, y, -np.inf), axis=0)
    up_ok = np.all(~rising | (run_max - y <= tol), axis=0)
    # Falling chain (highest -> back to lowest): never above its running minimum by more than tol.
    run_min = np.minimum.accumulate(np.where(rising, np.inf, y), axis=0)
    down_ok = np.all(rising | (y - run_min <= tol), axis=0)
    return up_ok & down_ok


def is_monotone(polygon: Polygon, sweep_angle: float, tol: float | None = None) -> bool:
    """Whether every lane line of angle ``sweep_angle`` (rad) meets ``polygon`` in one segment.

    A polygon with holes is never monotone (a lane through a hole meets it twice).
    ``tol`` (m): allowed backtrack along the lane normal; default ``MONOTONE_RTOL`` x diameter.
    """
    if polygon.is_empty or len(polygon.interiors) > 0:
        return False
    return bool(monotone_mask(exterior_xy(polygon), np.array([sweep_angle]), tol)[0])


def best_monotone_direction(
    xy: np.ndarray, tol: float | None = None, max_altitude: float = math.inf
) -> tuple[float, float] | None:
    """Least-altitude sweep angle (rad) among those for which the ring ``xy`` is monotone.

    Candidates: the directions of the ring's edges. The monotone directions form closed
    intervals whose ends are parallel to edges at reflex vertices, and inside an interval
    d(theta) is concave between the directions of hull edges; a hull edge that is no polygon
    edge bridges a pocket, and lanes parallel to it cross the pocket's two sides, so it is never
    monotone. Hence the minimum over monotone directions is at an edge direction.
    ``max_altitude`` (m): directions of larger altitude are not examined.
    Returns (sweep_angle, altitude m), or None when no candidate qualifies.
    """
    xy = np.asarray(xy, dtype=float)
    if len(xy) < 3:
        return None
    cand = np.unique(edge_directions(xy))
    d = altitudes(xy, cand)
    keep = d <= max_altitude
    if not keep.any():
        return None
    cand, d = cand[keep], d[keep]
    ok = monotone_mask(xy, cand, tol)
    if not ok.any():
        return None
    cand, d = cand[ok], d[ok]
    best = int(np.argmin(d))
    return _canonical_angle(float(cand[best])), float(d[best])


def turn_count(altitude_m: float, lane_spacing: float) -> int:
    """Turns charged for sweeping a cell of this altitude (m) at spacing <= ``lane_spacing`` (m).

    The merging cost model: ceil(d / w), the turns of n = ceil(d / w) + 1 lanes with the first
    and last lane on the cell's extremes (what ``usv_planner.lanes`` does when both extremes
    border land or dead zones). The lane generator may use one lane fewer at an extreme that
    borders open water and adds a lane beside each step of a merged cell; the model ignores
    both (the first does not depend on the merge, the second is rare).
    """
    if lane_spacing <= 0.0:
        raise ValueError(f"lane_spacing must be > 0 m, got {lane_spacing}")
    return max(0, math.ceil(altitude_m / lane_spacing * (1.0 - LANE_RTOL) - LANE_RTOL))
