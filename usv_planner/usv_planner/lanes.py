"""Boustrophedon lanes of one cell: parallel lanes at spacing <= w, alternating, joined by turns.

Frames: everything in ``map`` (m). A cell's sweep angle theta (rad, [0, pi)) is the lane
direction from +x, counter-clockwise. In the cell's *sweep frame* (the map rotated by -theta)
lanes are horizontal lines y' = const; the cell's altitude is its y' extent d.

Lane placement: the cell lies in the area the boat's centre may reach, so the first and last
lanes run on the cell's boundary (inset by ``EDGE_INSET`` so a lane on an edge is not a
degenerate intersection) and the cleaning width then sweeps w/2 beyond it. With
n = ceil(d / w) + 1 lanes the spacing d / (n - 1) is <= w, so the swept bands overlap.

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
from shapely.geometry import LineString, Polygon

CORNERS = (0, 1, 2, 3)
EDGE_INSET = 1e-3  # m, first/last lane inside the cell's extreme edge or vertex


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


def lane_count(altitude: float, spacing: float) -> int:
    """Lanes needed to cover an altitude (m) at spacing <= w (m): ceil(d / w) + 1, at least 1."""
    span = altitude - 2.0 * EDGE_INSET
    if span <= 1e-9:
        return 1
    return int(math.ceil(span / spacing - 1e-9)) + 1


def _rot(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


def sweep_lanes(polygon: Polygon, sweep_angle: float, spacing: float) -> list[np.ndarray]:
    """The lanes of a cell in the sweep frame, bottom to top: list of (2, 2) [[x0, y], [x1, y]].

    Raises NotMonotoneError when a lane line meets the cell in more than one segment.
    """
    r = _rot(-sweep_angle)
    ring = np.asarray(polygon.exterior.coords) @ r.T
    local = Polygon(ring)
    ymin, ymax = ring[:, 1].min(), ring[:, 1].max()
    n = lane_count(ymax - ymin, spacing)
    if n == 1:
        ys = np.array([0.5 * (ymin + ymax)])
    else:
        ys = np.linspace(ymin + EDGE_INSET, ymax - EDGE_INSET, n)
    xmin, xmax = ring[:, 0].min() - 1.0, ring[:, 0].max() + 1.0
    lines = shapely.linestrings(
        np.stack(
            [np.column_stack([np.full(n, xmin), ys]), np.column_stack([np.full(n, xmax), ys])], 1
        )
    )
    cuts = shapely.intersection(lines, local)
    lanes = []
    for y, cut in zip(ys, cuts, strict=True):
        parts = [g for g in getattr(cut, "geoms", [cut]) if g.length > 1e-9]
        if not parts:
            # The line only touches a vertex: a zero-length lane at that point.
            pt = shapely.get_coordinates(cut) if not cut.is_empty else np.empty((0, 2))
            x = float(pt[0, 0]) if len(pt) else float(ring[np.argmin(np.abs(ring[:, 1] - y)), 0])
            lanes.append(np.array([[x, y], [x, y]]))
            continue
        if len(parts) > 1:
            raise NotMonotoneError(f"lane at y'={y:.3f} m crosses the cell in {len(parts)} pieces")
        xs = shapely.get_coordinates(parts[0])[:, 0]
        lanes.append(np.array([[xs.min(), y], [xs.max(), y]]))
    return lanes


def _boundary_arc(ring: np.ndarray, cum: np.ndarray, a: float, b: float) -> np.ndarray:
    """Vertices of the closed ring strictly between arc positions a and b, along the shorter way."""
    perimeter = cum[-1]
    fwd = (b - a) % perimeter
    s = cum[:-1]
    if fwd <= perimeter - fwd:
        rel = (s - a) % perimeter
        keep = (rel > 1e-9) & (rel < fwd - 1e-9)
        order = np.argsort(rel[keep])
    else:
        rel = (a - s) % perimeter
        keep = (rel > 1e-9) & (rel < perimeter - fwd - 1e-9)
        order = np.argsort(rel[keep])
    return ring[:-1][keep][order]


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
    seg = np.diff(ring, axis=0)
    cum = np.concatenate([[0.0], np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))])
    boundary = LineString(ring)
    order = lanes[::-1] if corner & 1 else lanes
    forward = not (corner & 2)
    points: list[np.ndarray] = []
    pieces: list[tuple[str, int, int]] = []
    lane_len = turn_len = 0.0
    for k, lane in enumerate(order):
        run = lane if forward else lane[::-1]
        if k > 0:
            prev_end = points[-1]
            a = boundary.project(shapely.Point(prev_end))
            b = boundary.project(shapely.Point(run[0]))
            arc = _boundary_arc(ring, cum, a, b)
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
        points.append(run[1])
        lane_len += float(np.hypot(*(run[1] - run[0])))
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
