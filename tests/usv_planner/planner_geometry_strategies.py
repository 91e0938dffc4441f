"""Random simple polygons (hypothesis strategies) and independent oracles for the geometry tests.

Shared by test_planner_sweep.py, test_planner_decomposition.py and test_planner_merging.py.
The oracles use shapely and brute force only, never the code under test.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from hypothesis import assume
from hypothesis import strategies as st
from shapely.geometry import LineString, MultiPoint, Polygon
from shapely.geometry.polygon import orient


def ccw_xy(polygon: Polygon) -> np.ndarray:
    xy = np.asarray(orient(polygon, sign=1.0).exterior.coords, dtype=float)[:-1]
    return xy


def general_position(xy: np.ndarray, min_sine: float = 1e-3) -> bool:
    """No three vertices (nearly) collinear: reflex/convex and diagonal validity are clear-cut.

    For every triple the smallest angle of their triangle has a sine above ``min_sine``.
    """
    n = len(xy)
    i, j, k = np.array(
        [(i, j, k) for i in range(n) for j in range(i + 1, n) for k in range(j + 1, n)]
    ).T
    a, b, c = xy[i], xy[j], xy[k]
    area2 = np.abs(
        (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    )
    la, lb, lc = np.hypot(*(b - c).T), np.hypot(*(c - a).T), np.hypot(*(a - b).T)
    longest = np.maximum(np.maximum(la, lb), lc)
    # sine of the smallest angle = 2 * area / (product of the two sides beside it) >= this
    return bool(np.all(area2 / (longest * longest) > min_sine))


@st.composite
def star_polygons(draw, min_n: int = 3, max_n: int = 10, spiky: bool = False) -> Polygon:
    """Star-shaped polygons: sorted angles, random radii (always simple).

    ``spiky``: radii alternate between outer (6-10) and inner (1-5), so about half the
    vertices are reflex.
    """
    n = draw(st.integers(min_n, max_n))
    gaps = np.array(draw(st.lists(st.floats(0.2, 1.0), min_size=n, max_size=n)))
    radii = np.array(draw(st.lists(st.floats(1.0, 10.0), min_size=n, max_size=n)))
    if spiky:
        radii = np.where(np.arange(n) % 2 == 0, 6.0 + 0.4 * radii, 0.5 * radii)
    ang = np.cumsum(gaps) / gaps.sum() * 2 * math.pi
    xy = np.c_[radii * np.cos(ang), radii * np.sin(ang)]
    poly = Polygon(xy)
    assume(poly.is_valid and general_position(ccw_xy(poly)))
    return orient(poly, sign=1.0)


@st.composite
def hull_polygons(draw, max_n: int = 10) -> Polygon:
    """Concave hulls of random points: simple polygons that need not be star-shaped."""
    k = draw(st.integers(5, max_n))
    pts = draw(
        st.lists(st.tuples(st.floats(0.0, 20.0), st.floats(0.0, 20.0)), min_size=k, max_size=k)
    )
    ratio = draw(st.floats(0.0, 0.6))
    try:
        hull = shapely.concave_hull(MultiPoint(pts), ratio=ratio)
    except shapely.errors.GEOSException:  # GEOS fails on some degenerate point sets
        hull = None
    assume(isinstance(hull, Polygon) and hull.is_valid and hull.area > 1.0)
    assume(len(hull.interiors) == 0 and 4 <= len(hull.exterior.coords) - 1 <= max_n)
    assume(general_position(ccw_xy(hull)))
    return orient(hull, sign=1.0)


def simple_polygons(max_n: int = 10):
    return st.one_of(
        star_polygons(max_n=max_n),
        hull_polygons(max_n=max_n),
        star_polygons(min_n=6, max_n=max_n, spiky=True),
    )


def lane_components(polygon: Polygon, sweep_angle: float) -> int:
    """Exact oracle: the most pieces any lane line of this angle cuts from the polygon.

    Between two consecutive vertex heights along the lane normal the count is constant, so lines
    at the midpoints see every case.
    """
    n = np.array([-math.sin(sweep_angle), math.cos(sweep_angle)])
    t = np.array([math.cos(sweep_angle), math.sin(sweep_angle)])
    pts = [np.asarray(polygon.exterior.coords)] + [np.asarray(r.coords) for r in polygon.interiors]
    h = np.unique(np.concatenate([p[:, :2] @ n for p in pts]))
    reach = 10.0 * (polygon.length + 1.0)
    worst = 0
    gap = np.diff(h) > 1e-9 * (h[-1] - h[0])  # lines along an edge would only see rounding
    for y in ((h[1:] + h[:-1]) / 2)[gap]:
        line = LineString([n * y - t * reach, n * y + t * reach])
        cut = polygon.intersection(line)
        count = len(getattr(cut, "geoms", [cut])) if not cut.is_empty else 0
        worst = max(worst, count)
    return worst


def union_matches(pieces: list[Polygon], region: Polygon, rtol: float = 1e-6) -> bool:
    """Pieces tile the region: same union (relative area) and pairwise disjoint interiors.

    The overlay snaps to a 1e-12-of-the-extent grid: GEOS 3.14's floating overlay can see two
    copies of one polygon as disjoint when a vertex differs by 1e-17 from 0 (a rotated cell's
    rounding against a drawn 1e-50 coordinate), which is a test-oracle artefact, not a gap."""
    xmin, ymin, xmax, ymax = region.bounds
    grid = 1e-12 * max(xmax - xmin, ymax - ymin, 1.0)
    union = shapely.union_all(pieces, grid_size=grid)
    if shapely.symmetric_difference(union, region, grid_size=grid).area > rtol * region.area:
        return False
    return abs(sum(p.area for p in pieces) - region.area) <= rtol * region.area


@st.composite
def histogram_polygons(draw, max_bars: int = 4) -> Polygon:
    """Rectilinear "histograms" on an integer grid: bars of random width and height on a common
    base. Degenerate on purpose: many exactly collinear vertices (bar tops, the base)."""
    bars = draw(st.integers(2, max_bars))
    widths = draw(st.lists(st.integers(1, 3), min_size=bars, max_size=bars))
    heights = draw(st.lists(st.integers(1, 5), min_size=bars, max_size=bars))
    assume(all(a != b for a, b in zip(heights, heights[1:], strict=False)))
    x = float(sum(widths))
    pts = [(0.0, 0.0), (x, 0.0)]
    for w, h in zip(reversed(widths), reversed(heights), strict=True):
        pts += [(x, float(h)), (x - w, float(h))]
        x -= w
    return orient(Polygon(pts).simplify(0.0), sign=1.0)
