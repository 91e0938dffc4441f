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


#: An excursion is made where the boundary beyond a lane end reaches farther than this many
#: lane spacings from it. Measured on the scenarios: 0.5 (just outside the end's w/2 disc)
#: sweeps 0.998-1.0 of every plan but lengthens paths by 4-8 %; 1.0 keeps the same turns,
#: >= 0.997 swept and about half that extra length; without excursions 08_big_lake and
#: paper_lake each need a turn more (their single-grid candidates sweep < 0.993).
EXCURSION_REACH = 1.0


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
        cap_lo = is_exposed(local, exposed, sweep_angle, ymin, ymin + half, half)
        cap_hi = is_exposed(local, exposed, sweep_angle, ymax - half, ymax, half)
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


def is_exposed(local: Polygon, exposed, angle: float, y0: float, y1: float, half: float) -> bool:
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


def _outward_reach(chain: np.ndarray, out: float, reach: float) -> np.ndarray:
    """The excursion along ``chain`` (sweep frame; chain[0] a lane end on the side ``out``,
    -1 left / +1 right): its points up to the last one beyond the lane end in the lane
    direction, or none when every such point lies within ``reach`` (m) of the lane end (the
    lane end's disc and its neighbours' bands sweep them, up to small crescents)."""
    beyond = (chain[1:, 0] - chain[0, 0]) * out > 1e-6
    if not np.any(beyond):
        return chain[:0]
    last = int(np.flatnonzero(beyond)[-1]) + 1
    near = np.hypot(*(chain[1 : last + 1] - chain[0]).T) <= reach
    return chain[:0] if np.all(near) else chain[1 : last + 1]


def _side_chain(ring: np.ndarray, boundary: LineString, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """The boundary from lane end p to lane end q (sweep frame) that stays between their heights
    (the cell's side between two consecutive lanes): [p, vertices..., q]; empty if no arc
    does."""
    lo, hi = min(p[1], q[1]) - 1e-6, max(p[1], q[1]) + 1e-6
    fwd, bwd = _ring_arcs(
        ring, boundary.project(shapely.Point(p)), boundary.project(shapely.Point(q))
    )
    best = None
    for arc in (fwd, bwd):
        if len(arc) == 0 or bool(np.all((arc[:, 1] >= lo) & (arc[:, 1] <= hi))):
            chain = np.vstack([p, arc.reshape(-1, 2), q])
            if best is None or _polyline_length(chain) < _polyline_length(best):
                best = chain
    return best if best is not None else np.empty((0, 2))


def _cut_at_height(chain: np.ndarray, y: float) -> np.ndarray:
    """The part of ``chain`` (y monotone from chain[0]) from its start to height y."""
    ys = chain[:, 1]
    sign = 1.0 if ys[-1] >= ys[0] else -1.0
    for k in range(1, len(chain)):
        if (ys[k] - y) * sign >= 0.0:
            a, b = chain[k - 1], chain[k]
            t = 0.0 if b[1] == a[1] else (y - a[1]) / (b[1] - a[1])
            return np.vstack([chain[:k], a + min(max(t, 0.0), 1.0) * (b - a)])
    return chain


def _cap_chain(
    ring: np.ndarray,
    end: np.ndarray,
    other: np.ndarray,
    below: bool,
    boundary: LineString | None = None,
) -> np.ndarray:
    """The boundary beyond an extreme straight lane from its end ``end`` towards its other end:
    the arc below (``below``) or above the lane, [end, vertices...] (sweep frame);
    ``boundary``: the ring as a LineString, if already made."""
    boundary = LineString(ring) if boundary is None else boundary
    y = end[1]
    a, b = boundary.project(shapely.Point(end)), boundary.project(shapely.Point(other))
    for arc in _ring_arcs(ring, a, b):
        side = arc[:, 1] - y if len(arc) else np.zeros(0)
        if len(arc) and (np.all(side <= 1e-9) if below else np.all(side >= -1e-9)):
            return np.vstack([end, arc])
    return end[None]


def _gap_excursions(
    ring: np.ndarray,
    boundary: LineString,
    lane: np.ndarray,
    above: np.ndarray,
    side: int,
    reach: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The excursions (``lane_end_excursions``) from the ends on ``side`` of two consecutive
    lanes into the gap between them: (from ``lane``'s end, from ``above``'s end), each empty
    where none is made."""
    sign = -1.0 if side == 0 else 1.0
    p, q = (lane[0], above[0]) if side == 0 else (lane[-1], above[-1])
    chain = _side_chain(ring, boundary, p, q)
    if len(chain) < 2:
        return np.empty((0, 2)), np.empty((0, 2))
    mid = 0.5 * (p[1] + q[1])
    lower = _outward_reach(_cut_at_height(chain, mid), sign, reach)
    upper = _outward_reach(_cut_at_height(chain[::-1], mid), sign, reach)
    return lower, upper


def lane_end_excursions(
    ring: np.ndarray,
    lanes: list[np.ndarray],
    gap_side: list[int],
    spacing: float,
    memo: dict | None = None,
) -> list[list[list[np.ndarray]]]:
    """Where a cell's side is oblique to the lanes, the boundary between the ends of two
    consecutive lanes on the side where no turn joins them bulges beyond both ends: the
    crescent there lies farther than w/2 from either lane. An *excursion* sweeps it: from the
    lane end along the cell boundary to the height half-way to the next lane (and, beyond a
    straight extreme lane, along the cap), ending at the last point beyond the lane end; made
    where that boundary reaches farther than ``EXCURSION_REACH`` x w from the lane end.

    ``ring``: the cell boundary, ``lanes``: its lanes bottom to top (sweep frame);
    ``gap_side[i]``: 0 (left) or 1 (right), the side where lanes i and i+1 are not joined.
    Returns ``out[i][side]``: the excursions (point arrays from the lane end outwards,
    excluding it) at that end of lane i. ``spacing`` w is the cleaning width. ``memo``: a
    dict shared by the calls on one cell's lanes (the four entry corners): each gap's
    excursions on each side are found once.
    """
    n = len(lanes)
    out: list[list[list[np.ndarray]]] = [[[], []] for _ in range(n)]
    if n == 0:
        return out
    boundary = LineString(ring)
    reach = EXCURSION_REACH * spacing
    memo = {} if memo is None else memo
    for i in range(n - 1):
        side = gap_side[i]
        if (i, side) not in memo:
            memo[i, side] = _gap_excursions(ring, boundary, lanes[i], lanes[i + 1], side, reach)
        lower, upper = memo[i, side]
        if len(lower):
            out[i][side].append(lower)
        if len(upper):
            out[i + 1][side].append(upper)
    for k, below in ((0, True), (n - 1, False)):
        lane = lanes[k]
        if len(lane) != 2 or np.allclose(lane[0], lane[1]):
            continue  # a cap lane already follows the boundary beyond it
        for side, sign in ((0, -1.0), (1, 1.0)):
            key = ("cap", k, below, side)  # one lane is both extremes of a one-lane cell
            if key not in memo:
                end, other = (lane[0], lane[-1]) if side == 0 else (lane[-1], lane[0])
                chain = _cap_chain(ring, end, other, below, boundary)
                memo[key] = _outward_reach(chain, sign, reach)
            leg = memo[key]
            if len(leg):
                out[k][side].append(leg)
    return out


def cell_route(polygon: Polygon, sweep_angle: float, spacing: float, corner: int) -> CellRoute:
    """The boustrophedon route through a cell entered at ``corner`` (0..3, see module doc)."""
    lanes = sweep_lanes(polygon, sweep_angle, spacing)
    return route_from_lanes(polygon, sweep_angle, lanes, corner, spacing)


def _out_and_back(end: np.ndarray, legs: list[np.ndarray]) -> list[np.ndarray]:
    """Points of excursions from ``end`` and back to it (end itself excluded)."""
    pts: list[np.ndarray] = []
    for leg in legs:
        pts.extend(leg)
        pts.extend(leg[-2::-1])
        pts.append(end)
    return pts


def route_from_lanes(
    polygon: Polygon,
    sweep_angle: float,
    lanes: list[np.ndarray],
    corner: int,
    spacing: float | None = None,
    memo: dict | None = None,
) -> CellRoute:
    """Order precomputed sweep-frame ``lanes`` for ``corner`` and join them by boundary turns.

    With the cleaning width ``spacing`` (m), lane ends on sides oblique to the lanes get
    their excursions (``lane_end_excursions``): out and back along the boundary within a turn
    (the turn's reversal moves to the excursion's tip), one way at the route's entry and exit.
    ``memo``: one dict per cell and lanes, shared by its corners (``lane_end_excursions``).
    """
    if corner not in CORNERS:
        raise ValueError(f"corner must be 0..3, got {corner}")
    r = _rot(-sweep_angle)
    ring = np.asarray(polygon.exterior.coords) @ r.T
    boundary = LineString(ring)
    n = len(lanes)
    idx = list(range(n))[::-1] if corner & 1 else list(range(n))
    forward0 = not (corner & 2)
    # the run of visit k goes left to right iff forward; the turn after it is on its exit side
    exit_side = {idx[k]: (1 if (forward0 ^ (k % 2 == 1)) else 0) for k in range(n)}
    if spacing is not None and n:
        gap_side = []
        for i in range(n - 1):
            # lanes i, i+1 are consecutive visits; the turn between them is on the side where
            # the earlier visit exits, the gap on the other
            first = i + 1 if corner & 1 else i
            gap_side.append(1 - exit_side[first])
        excursions = lane_end_excursions(ring, lanes, gap_side, spacing, memo)
    else:
        excursions = [[[], []] for _ in range(n)]
    points: list[np.ndarray] = []
    pieces: list[tuple[str, int, int]] = []
    lane_len = turn_len = 0.0
    for k, i in enumerate(idx):
        lane = lanes[i]
        out_side = exit_side[i]
        in_side = 1 - out_side
        run = lane if out_side == 1 else lane[::-1]
        ex_in = excursions[i][in_side]
        if k > 0:
            prev = idx[k - 1]
            start = len(points) - 1
            points.extend(_out_and_back(points[-1], excursions[prev][exit_side[prev]]))
            points.extend(_turn(ring, boundary, points[-1], run[0]))
            points.append(run[0])
            points.extend(_out_and_back(run[0], ex_in))
            turn = np.asarray(points[start:])
            turn_len += float(np.hypot(*np.diff(turn, axis=0).T).sum())
            pieces.append(("turn", start, len(points) - 1))
            start = len(points) - 1
        else:
            # the route starts at the tip of the entry excursion, one way
            if ex_in:
                points.extend(ex_in[0][::-1])
                points.append(run[0])
                points.extend(_out_and_back(run[0], ex_in[1:]))
            else:
                points.append(run[0])
            start = 0
        points.extend(run[1:])
        if k == n - 1 and excursions[i][out_side]:
            legs = excursions[i][out_side]
            points.extend(_out_and_back(run[-1], legs[:-1]))
            points.extend(legs[-1])
        seg = np.asarray(points[start:])
        lane_len += float(np.hypot(*np.diff(seg, axis=0).T).sum())
        pieces.append(("lane", start, len(points) - 1))
    local = np.asarray(points)
    return CellRoute(
        points=local @ _rot(sweep_angle).T,
        pieces=tuple(pieces),
        lane_count=n,
        lane_length=lane_len,
        turn_length=turn_len,
    )
