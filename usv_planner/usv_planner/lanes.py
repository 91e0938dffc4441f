"""Boustrophedon lanes of one cell: parallel lanes at spacing <= w, alternating, joined by turns.

Frames: everything in ``map`` (m). A cell's sweep angle theta (rad, [0, pi)) is the lane
direction from +x, counter-clockwise. In the cell's *sweep frame* (the map rotated by -theta)
lanes are horizontal lines y' = const; the cell's altitude is its y' extent d.

Lane placement (``sweep_lanes``): the cell lies in the area the boat's centre may reach, so
lanes span it from its lowest to its highest point at spacing <= w, and the first and last
lanes follow the cell boundary over the caps at its extremes (the width then also sweeps w/2
beyond the cell there).

Entry corners (the four ways to run a cell): bit 0 = start at the last lane (highest y')
instead of the first; bit 1 = the first lane run goes towards -x' instead of +x'. The exit
corner follows from the lane count. A lane-to-lane turn follows the cell boundary between the
two lane ends: it stays inside the cell (safe even where a merged cell is not convex) and sweeps
the boundary band.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
import shapely.affinity
from shapely.geometry import LineString, Polygon

CORNERS = (0, 1, 2, 3)
EDGE_INSET = 1e-3  # m, a lane beside a step edge runs this far from it
SPAN_TOLERANCE = 1e-3  # m, see lane_count
#: An extreme is exposed when more than this many w^2 of band lie within w/2 of it: a corner
#: that just touches the band is not worth a lane (measured: 1.0 keeps every scenario >= 0.99).
EXPOSED_MIN_AREA = 1.0


class NotMonotoneError(ValueError):
    """A lane crosses the cell in more than one segment (the cell is not sweep-monotone)."""


@dataclass(frozen=True)
class CellRoute:
    """The path that covers one cell for one entry corner (map frame, m).

    ``points`` (M, 2): the route from entry to exit; ``pieces``: (kind, start, end) with
    kind "lane" or "turn" and inclusive indices into ``points``.
    """

    points: np.ndarray
    pieces: tuple[tuple[str, int, int], ...]
    lane_count: int
    lane_length: float
    turn_length: float

    @property
    def entry(self) -> np.ndarray:
        return self.points[0]

    @property
    def exit(self) -> np.ndarray:
        return self.points[-1]

    @property
    def length(self) -> float:
        return self.lane_length + self.turn_length


def lane_count(span: float, spacing: float) -> int:
    """Lanes needed over a span (m) between the first and last lane at spacing <= w (m).

    A span longer than a whole number of spacings by under ``SPAN_TOLERANCE`` (rounding of the
    map projection) does not cost a lane: the spacing then exceeds w by under a millimetre.
    """
    if span <= 1e-9:
        return 1
    return int(math.ceil(max(span - SPAN_TOLERANCE, 0.0) / spacing - 1e-9)) + 1


def _rot(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


def _cut(local: Polygon, ys: np.ndarray, xmin: float, xmax: float) -> list:
    lines = shapely.linestrings(
        np.stack(
            [
                np.column_stack([np.full(len(ys), xmin), ys]),
                np.column_stack([np.full(len(ys), xmax), ys]),
            ],
            1,
        )
    )
    return list(shapely.intersection(lines, local))


def _lane_of(cut, y: float, ring: np.ndarray) -> np.ndarray:
    parts = [g for g in getattr(cut, "geoms", [cut]) if g.length > 1e-9]
    if not parts:
        # The line only touches a vertex: a zero-length lane at that point.
        pt = shapely.get_coordinates(cut) if not cut.is_empty else np.empty((0, 2))
        x = float(pt[0, 0]) if len(pt) else float(ring[np.argmin(np.abs(ring[:, 1] - y)), 0])
        return np.array([[x, y], [x, y]])
    if len(parts) > 1:
        raise NotMonotoneError(f"lane at y'={y:.3f} m crosses the cell in {len(parts)} pieces")
    xs = shapely.get_coordinates(parts[0])[:, 0]
    return np.array([[xs.min(), y], [xs.max(), y]])


def sweep_lanes(
    polygon: Polygon, sweep_angle: float, spacing: float, exposed=None, lane_heights=None
) -> list[np.ndarray]:
    """The lanes of a cell in the sweep frame, bottom to top: polylines (k, 2), left to right.

    Each extreme of the cell (lowest and highest point, altitude d apart) is *exposed* when
    ``exposed`` (map-frame geometry: area the width must sweep outside the lane region, i.e.
    the band next to land and dead zones) lies within w/2 of it; ``exposed=None`` treats
    both extremes as exposed. At an exposed extreme the first lane position is the extreme
    itself, and the lane is realised as a cap: it follows the cell boundary below half the
    spacing (from one side to the other), so the width sweeps w/2 beyond the cell. At a
    free extreme (open water, or another cell) a straight lane w/2 inside it sweeps the cell
    up to its edge, one lane fewer. Between the first and last positions lanes are evenly
    spaced at <= w, with a lane beside every step of a merged cell. ``lane_heights``
    (sweep-frame y, m) instead puts straight lanes at those heights only (a grid shared by the
    cells of one single-angle sweep). Raises NotMonotoneError when a lane line meets the cell in
    more than one segment.
    """
    r = _rot(-sweep_angle)
    ring = np.asarray(polygon.exterior.coords) @ r.T
    local = Polygon(ring)
    ymin, ymax = ring[:, 1].min(), ring[:, 1].max()
    xmin, xmax = ring[:, 0].min() - 1.0, ring[:, 0].max() + 1.0
    half = 0.5 * spacing
    if lane_heights is not None:
        # straight lanes on a grid shared with the neighbouring cells (one single-angle sweep)
        grid = np.asarray(lane_heights, dtype=float)
        ys = grid[(grid > ymin + EDGE_INSET) & (grid < ymax - EDGE_INSET)]
        if len(ys) == 0:
            ys = np.array([0.5 * (ymin + ymax)])
        cuts = _cut(local, ys, xmin, xmax)
        return [_lane_of(cut, float(y), ring) for y, cut in zip(ys, cuts, strict=True)]
    cap_lo = cap_hi = True
    if exposed is not None and not exposed.is_empty:
        cap_lo = _is_exposed(local, exposed, sweep_angle, ymin, ymin + half, half)
        cap_hi = _is_exposed(local, exposed, sweep_angle, ymax - half, ymax, half)
    elif exposed is not None:
        cap_lo = cap_hi = False
    lo = ymin if cap_lo else ymin + half
    hi = ymax if cap_hi else ymax - half
    if hi - lo <= EDGE_INSET or ymax - ymin <= 2.0 * EDGE_INSET:
        if (cap_lo or cap_hi) and ymax - ymin > 2.0 * EDGE_INSET:
            ys = np.full(2, 0.5 * (ymin + ymax))  # two caps meeting in the middle
        else:
            ys = np.array([0.5 * (ymin + ymax)])
    else:
        breaks = [
            lo,
            *[h for h in _step_heights(local, ring, spacing, xmin, xmax) if lo < h < hi],
            hi,
        ]
        parts = []
        for a, b in zip(breaks[:-1], breaks[1:], strict=True):
            k = lane_count(b - a, spacing)
            parts.append(np.linspace(a, b, k) if k > 1 else np.array([a, b]))
        ys = np.unique(np.round(np.concatenate(parts), 9))
        # exposed extremes are realised as caps cut at half the spacing
        if len(ys) >= 2 and cap_lo:
            ys[0] = ymin + 0.5 * (ys[1] - ys[0])
        if len(ys) >= 2 and cap_hi:
            ys[-1] = ymax - 0.5 * (ys[-1] - ys[-2])
    cuts = _cut(local, ys, xmin, xmax)
    lanes = [_lane_of(cut, float(y), ring) for y, cut in zip(ys, cuts, strict=True)]
    if len(lanes) >= 2:
        boundary = LineString(ring)
        if cap_lo:
            lanes[0] = _cap_lane(lanes[0], ring, boundary, below=True)
        if cap_hi:
            lanes[-1] = _cap_lane(lanes[-1], ring, boundary, below=False)
    return lanes


def _is_exposed(local: Polygon, exposed, angle: float, y0: float, y1: float, half: float) -> bool:
    """Whether ``exposed`` (map frame) lies within w/2 of the cell's part between heights y0
    and y1 (sweep frame): then the extreme there must be swept beyond the cell."""
    minx, _, maxx, _ = local.bounds
    zone = local.intersection(shapely.box(minx - 1.0, y0, maxx + 1.0, y1))
    if zone.is_empty:
        return False
    near = shapely.affinity.rotate(
        zone.buffer(half, quad_segs=2), angle, origin=(0, 0), use_radians=True
    )
    return near.intersection(exposed).area > EXPOSED_MIN_AREA * (2.0 * half) ** 2


def _step_heights(
    local: Polygon, ring: np.ndarray, spacing: float, xmin: float, xmax: float
) -> list[float]:
    """Heights of edges parallel to the lanes strictly inside the cell's span, where the
    cross-section jumps (a merged cell's step): a lane runs just on the wide side of each, or
    a strip along the step would lie beyond the reach of the lanes around it."""
    ymin, ymax = ring[:, 1].min(), ring[:, 1].max()
    d = np.diff(ring, axis=0)
    length = np.hypot(d[:, 0], d[:, 1])
    flat = (np.abs(d[:, 1]) <= 1e-6 * np.maximum(length, 1e-12)) & (length > 0.1 * spacing)
    out = []
    for y in np.unique(np.round(ring[:-1][flat, 1], 6)):
        if y - ymin < EDGE_INSET * 10 or ymax - y < EDGE_INSET * 10:
            continue
        lo, hi = _cut(local, np.array([y - EDGE_INSET, y + EDGE_INSET]), xmin, xmax)
        out.append(float(y + EDGE_INSET if hi.length >= lo.length else y - EDGE_INSET))
    return sorted(out)


def _ring_arcs(ring: np.ndarray, a: float, b: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertices of the closed ring strictly between arc positions a and b: (forward, backward)."""
    seg = np.diff(ring, axis=0)
    cum = np.concatenate([[0.0], np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))])
    perimeter, s = cum[-1], cum[:-1]
    fwd_len = (b - a) % perimeter
    rel = (s - a) % perimeter
    keep = (rel > 1e-9) & (rel < fwd_len - 1e-9)
    fwd = ring[:-1][keep][np.argsort(rel[keep])]
    rel_b = (a - s) % perimeter
    keep_b = (rel_b > 1e-9) & (rel_b < perimeter - fwd_len - 1e-9)
    bwd = ring[:-1][keep_b][np.argsort(rel_b[keep_b])]
    return fwd, bwd


def _cap_lane(lane: np.ndarray, ring: np.ndarray, boundary: LineString, below: bool) -> np.ndarray:
    """The extreme lane following the cell boundary beyond it: from the lane's left end over
    the cap (the boundary part below the lane if ``below``, else above) to its right end."""
    a = boundary.project(shapely.Point(lane[0]))
    b = boundary.project(shapely.Point(lane[1]))
    y = lane[0, 1]
    best = None
    for arc in _ring_arcs(ring, a, b):
        if len(arc) == 0:
            continue
        side = arc[:, 1] - y
        ok = np.all(side <= 1e-9) if below else np.all(side >= -1e-9)
        if ok and (best is None or len(arc) > len(best)):
            best = arc
    if best is None:
        return lane
    return np.vstack([lane[0], best, lane[1]])


def _polyline_length(pts: np.ndarray) -> float:
    return float(np.hypot(*np.diff(pts, axis=0).T).sum()) if len(pts) > 1 else 0.0


def _turn(ring: np.ndarray, boundary: LineString, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Boundary vertices from lane end p to the next lane's start q, the shorter way round."""
    a = boundary.project(shapely.Point(p))
    b = boundary.project(shapely.Point(q))
    arcs = _ring_arcs(ring, a, b)
    lengths = [_polyline_length(np.vstack([p, arc, q])) for arc in arcs]
    return arcs[int(np.argmin(lengths))]


def cell_route(polygon: Polygon, sweep_angle: float, spacing: float, corner: int) -> CellRoute:
    """The boustrophedon route through a cell entered at ``corner`` (0..3, see module doc)."""
    lanes = sweep_lanes(polygon, sweep_angle, spacing)
    return route_from_lanes(polygon, sweep_angle, lanes, corner)


def route_from_lanes(
    polygon: Polygon, sweep_angle: float, lanes: list[np.ndarray], corner: int
) -> CellRoute:
    """Order precomputed sweep-frame ``lanes`` for ``corner`` and join them by boundary turns."""
    if corner not in CORNERS:
        raise ValueError(f"corner must be 0..3, got {corner}")
    r = _rot(-sweep_angle)
    ring = np.asarray(polygon.exterior.coords) @ r.T
    boundary = LineString(ring)
    order = lanes[::-1] if corner & 1 else lanes
    forward = not (corner & 2)
    points: list[np.ndarray] = []
    pieces: list[tuple[str, int, int]] = []
    lane_len = turn_len = 0.0
    for k, lane in enumerate(order):
        run = lane if forward else lane[::-1]
        if k > 0:
            arc = _turn(ring, boundary, points[-1], run[0])
            start = len(points) - 1
            points.extend(arc)
            points.append(run[0])
            turn = np.asarray(points[start:])
            turn_len += float(np.hypot(*np.diff(turn, axis=0).T).sum())
            pieces.append(("turn", start, len(points) - 1))
            start = len(points) - 1
        else:
            points.append(run[0])
            start = 0
        points.extend(run[1:])
        lane_len += float(np.hypot(*np.diff(run, axis=0).T).sum())
        pieces.append(("lane", start, len(points) - 1))
        forward = not forward
    local = np.asarray(points)
    return CellRoute(
        points=local @ _rot(sweep_angle).T,
        pieces=tuple(pieces),
        lane_count=len(order),
        lane_length=lane_len,
        turn_length=turn_len,
    )
