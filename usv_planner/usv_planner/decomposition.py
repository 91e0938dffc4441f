"""Convex decomposition of a cleanable region into sweep cells.

First version: vertex clean-up, then a Hertel-Mehlhorn decomposition (constrained Delaunay
triangulation, diagonals removed greedily while both neighbours stay convex; at most 4x the
minimum piece count). The exact Keil dynamic programme and MSA merging replace it next.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

from usv_planner.sweep import exterior_xy, min_altitude_direction

CLEAN_RTOL = 1e-9
"""Clean-up tolerance relative to the region's diameter: vertices closer than this to their
neighbour, or to the line through their two neighbours, are dropped."""


@dataclass(frozen=True)
class Cell:
    """One sweep cell (map frame): convex, or a sweep-monotone merge of convex pieces.

    ``sweep_angle``: lane direction (rad, [0, pi), from +x CCW); ``altitude``: the cell's
    extent perpendicular to the lanes (m).
    """

    polygon: Polygon
    sweep_angle: float
    altitude: float


def _clean_ring(xy: np.ndarray, tol: float) -> np.ndarray:
    """Drop duplicate and collinear vertices of a closed ring (within ``tol`` m)."""
    pts = [tuple(p) for p in xy]
    changed = True
    while changed and len(pts) > 3:
        changed = False
        out: list[tuple[float, float]] = []
        n = len(pts)
        for i in range(n):
            a = out[-1] if out else pts[i - 1]
            b = pts[i]
            c = pts[(i + 1) % n]
            ab = math.hypot(b[0] - a[0], b[1] - a[1])
            ac = math.hypot(c[0] - a[0], c[1] - a[1])
            cross = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
            if ab <= tol or (ac > tol and abs(cross) / ac <= tol):
                changed = True
                continue
            out.append(b)
        if len(out) < 3:
            break
        pts = out
    return np.asarray(pts, dtype=float)


def clean_polygon(polygon: Polygon, tol: float | None = None) -> Polygon:
    """The polygon with CCW shell, CW holes, and no duplicate or collinear vertices (``tol`` m)."""
    if tol is None:
        span = np.ptp(exterior_xy(polygon), axis=0)
        tol = CLEAN_RTOL * float(np.hypot(span[0], span[1]))
    shell = _clean_ring(exterior_xy(polygon), tol)
    holes = []
    for ring in polygon.interiors:
        h = np.asarray(ring.coords, dtype=float)[:-1, :2]
        holes.append(_clean_ring(h, tol))
    return orient(Polygon(shell, holes), sign=1.0)


def _hertel_mehlhorn(polygon: Polygon) -> list[Polygon]:
    """Convex pieces by greedy diagonal removal from a constrained Delaunay triangulation."""
    tris = shapely.constrained_delaunay_triangles(polygon).geoms
    index: dict[tuple[float, float], int] = {}
    pieces: list[list[int] | None] = []
    for t in tris:
        xy = exterior_xy(orient(t, sign=1.0))
        pieces.append([index.setdefault((float(x), float(y)), len(index)) for x, y in xy])
    coords = np.zeros((len(index), 2))
    for (x, y), i in index.items():
        coords[i] = (x, y)

    def convex_at(prev: int, at: int, nxt: int) -> bool:
        a, b, c = coords[prev], coords[at], coords[nxt]
        return (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]) >= -1e-12

    changed = True
    while changed:
        changed = False
        owner: dict[tuple[int, int], int] = {}
        for pi, cyc in enumerate(pieces):
            if cyc is None:
                continue
            for k in range(len(cyc)):
                owner[(cyc[k], cyc[(k + 1) % len(cyc)])] = pi
        for (u, v), pa in owner.items():
            pb = owner.get((v, u))
            if pb is None or pb == pa or pieces[pa] is None or pieces[pb] is None:
                continue
            a, b = pieces[pa], pieces[pb]
            ia, ib = a.index(u), b.index(v)
            # a: ... u v ...; b: ... v u ...; merged ring: a from v round to u, b after u to before v.
            ring_a = a[ia + 1 :] + a[: ia + 1]  # starts at v, ends at u
            ring_b = b[ib + 1 :] + b[: ib + 1]  # starts at u, ends at v
            merged = ring_a + ring_b[1:-1]
            m = len(merged)
            iu, iv = merged.index(u), merged.index(v)
            if convex_at(merged[iu - 1], u, merged[(iu + 1) % m]) and convex_at(
                merged[iv - 1], v, merged[(iv + 1) % m]
            ):
                pieces[pa], pieces[pb] = merged, None
                changed = True
                break
    return [Polygon(coords[c]) for c in pieces if c is not None]


def decompose_region(region: Polygon, lane_spacing: float) -> list[Cell]:
    """Cells that tile ``region`` (map frame, may have holes), each with its sweep angle.

    ``lane_spacing`` (m) is the cleaning width w (used by the merging cost).
    """
    if lane_spacing <= 0.0 or not math.isfinite(lane_spacing):
        raise ValueError(f"lane_spacing must be a finite number > 0 m, got {lane_spacing}")
    if region.is_empty or region.area <= 0.0:
        return []
    clean = clean_polygon(region)
    cells = []
    for piece in _hertel_mehlhorn(clean):
        theta, d = min_altitude_direction(piece)
        cells.append(Cell(piece, theta, d))
    return cells
