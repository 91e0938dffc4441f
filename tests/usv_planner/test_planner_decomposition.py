"""Keil's minimal convex decomposition, hole reduction, clean-up and decompose_region."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from hypothesis import given, settings
from planner_geometry_strategies import (
    ccw_xy,
    histogram_polygons,
    simple_polygons,
    union_matches,
)
from shapely.geometry import LineString, MultiPolygon, Point, Polygon, box
from shapely.geometry.polygon import orient

from usv_planner.decomposition import (
    Cell,
    clean_polygon,
    convex_pieces,
    decompose_region,
    keil_decomposition,
    reflex_mask,
    split_holes,
)
from usv_planner.sweep import altitude, is_monotone

COMB = Polygon(
    [(0, 0), (10, 0), (10, 5), (9, 5), (9, 1), (7, 1), (7, 5), (6, 5), (6, 1), (4, 1), (4, 5),
     (3, 5), (3, 1), (1, 1), (1, 5), (0, 5)]
)  # fmt: skip


# ---- brute force (independent of the code under test) -------------------------------------


def _interior_angle_gaps_ok(xy, v, chosen_dirs):
    """At vertex v, every angle between consecutive incident segments is <= pi."""
    n = len(xy)
    out = xy[(v + 1) % n] - xy[v]
    inn = xy[v - 1] - xy[v]
    base = math.atan2(out[1], out[0])

    def rel(d):
        return (math.atan2(d[1], d[0]) - base) % (2 * math.pi)

    total = rel(inn)
    cuts = sorted(rel(d) for d in chosen_dirs)
    prev, worst, gap_at = 0.0, 0.0, None
    for c in [*cuts, total]:
        if c - prev > worst:
            worst, gap_at = c - prev, (prev, c)
        prev = c
    return worst <= math.pi + 1e-9, gap_at, rel


def brute_force_min_pieces(poly: Polygon) -> int:
    """Fewest convex pieces over all sets of non-crossing diagonals (iterative deepening).

    Branches on a vertex whose largest angular gap is still > pi, over the diagonals at it that
    split that gap. Complete: every convex partition has such a diagonal at such a vertex.
    """
    xy = ccw_xy(poly)
    n = len(xy)
    diags = []
    for i in range(n):
        for j in range(i + 2, n):
            if i == 0 and j == n - 1:
                continue
            seg = LineString([xy[i], xy[j]])
            touch = seg.intersection(poly.exterior)
            if poly.covers(seg) and touch.geom_type == "MultiPoint" and len(touch.geoms) == 2:
                if poly.contains(seg.interpolate(0.5, normalized=True)):
                    diags.append((i, j))

    def crosses(d, e):
        if set(d) & set(e):
            return False
        return LineString([xy[d[0]], xy[d[1]]]).intersects(LineString([xy[e[0]], xy[e[1]]]))

    def dirs_at(v, chosen):
        return [xy[b if a == v else a] - xy[v] for a, b in chosen if v in (a, b)]

    def search(chosen, budget):
        for v in range(n):
            ok, gap, rel = _interior_angle_gaps_ok(xy, v, dirs_at(v, chosen))
            if not ok:
                break
        else:
            return True
        if budget == 0:
            return False
        for d in diags:
            if v not in d or d in chosen:
                continue
            other = d[1] if d[0] == v else d[0]
            if not gap[0] + 1e-12 < rel(xy[other] - xy[v]) < gap[1] - 1e-12:
                continue
            if any(crosses(d, e) for e in chosen):
                continue
            if search([*chosen, d], budget - 1):
                return True
        return False

    for k in range(n):
        if search([], k):
            return k + 1
    raise AssertionError("no convex partition found")


def _pieces(poly):
    xy = ccw_xy(poly)
    return [Polygon(xy[p]) for p in keil_decomposition(xy, 1e-9)], xy


def _convex(p: Polygon) -> bool:
    return p.convex_hull.area - p.area <= 1e-9 * p.area


# ---- Keil -------------------------------------------------------------------------------


@settings(max_examples=150, deadline=None)
@given(simple_polygons(max_n=10))
def test_keil_piece_count_equals_brute_force_minimum(poly):
    pieces, _ = _pieces(poly)
    assert len(pieces) == brute_force_min_pieces(poly)


@settings(max_examples=60, deadline=None)
@given(simple_polygons(max_n=16))
def test_keil_pieces_are_convex_and_tile_the_polygon(poly):
    pieces, xy = _pieces(poly)
    assert all(_convex(p) for p in pieces)
    assert union_matches(pieces, poly, rtol=1e-9)
    # Chazelle's lower bound; with diagonals only a reflex vertex needs at most two of them.
    r = int(reflex_mask(xy).sum())
    assert math.ceil(r / 2) + 1 <= len(pieces) <= 2 * r + 1 or r == 0 and len(pieces) == 1


@settings(max_examples=60, deadline=None)
@given(histogram_polygons())
def test_keil_equals_brute_force_on_degenerate_rectilinear_polygons(poly):
    # Exactly collinear vertices: pieces may have straight angles, sides may pass vertices.
    pieces, xy = _pieces(poly)
    assert all(_convex(p) for p in pieces)
    assert union_matches(pieces, poly, rtol=1e-12)
    assert len(pieces) == brute_force_min_pieces(poly)


def test_keil_on_the_brute_force_itself_for_an_l_shape():
    l_shape = Polygon([(0, 0), (4, 0), (4, 1), (1, 1), (1, 4), (0, 4)])
    assert len(_pieces(l_shape)[0]) == brute_force_min_pieces(l_shape) == 2


def test_one_reflex_vertex_can_need_two_diagonals():
    # No single diagonal from the reflex vertex (1, 7) splits its angle into two convex ones.
    poly = Polygon([(1, 7), (0, 2), (0, 0), (2, 13), (0, 16)])
    assert len(_pieces(poly)[0]) == brute_force_min_pieces(poly) == 3


def test_comb_with_a_collinear_base_needs_five_pieces():
    # Six reflex vertices on one line: the base piece has straight angles at four of them.
    pieces, _ = _pieces(COMB)
    assert len(pieces) == 5
    assert all(_convex(p) for p in pieces)
    assert union_matches(pieces, COMB, rtol=1e-12)


def test_star_with_forty_reflex_vertices_is_decomposed_exactly_and_fast():
    t = np.linspace(0.0, 2 * math.pi, 81)[:-1]
    r = np.where(np.arange(80) % 2 == 0, 10.0, 4.0)
    star = Polygon(np.c_[r * np.cos(t), r * np.sin(t)])
    start = time.process_time()
    pieces, xy = _pieces(star)
    assert time.process_time() - start < 2.0
    assert reflex_mask(xy).sum() == 40
    # Every spike tip is its own piece (a piece with two tips would not be convex) + the core.
    assert len(pieces) == 41
    assert union_matches(pieces, star, rtol=1e-9)


def test_convex_polygon_and_triangle_are_one_piece():
    for poly in (Polygon([(0, 0), (3, 0), (1, 2)]), Point(0, 0).buffer(5.0)):
        xy = ccw_xy(clean_polygon(poly))
        assert keil_decomposition(xy, 1e-9) == [list(range(len(xy)))]
        cells = decompose_region(poly, 1.0)
        assert len(cells) == 1


def test_too_many_vertices_fall_back_to_hertel_mehlhorn_and_say_so(monkeypatch):
    import usv_planner.decomposition as decomposition

    monkeypatch.setattr(decomposition, "KEIL_MAX_VERTICES", 10)
    pieces, exact = convex_pieces(clean_polygon(COMB), 1e-9)
    assert not exact
    xy = ccw_xy(clean_polygon(COMB))
    polys = [Polygon(xy[p]) for p in pieces]
    assert all(_convex(p) for p in polys)
    assert union_matches(polys, COMB, rtol=1e-12)
    assert 5 <= len(polys) <= 4 * 5  # Hertel-Mehlhorn: at most 4x the minimum
    result = decomposition.decompose_region_detailed(COMB, 1.0)
    assert not result.exact
    assert union_matches([c.polygon for c in result.cells], COMB)
    # A convex polygon needs no programme: exact whatever its size.
    circle = Point(0, 0).buffer(10.0, quad_segs=64)
    assert convex_pieces(clean_polygon(circle), 1e-9) == ([list(range(256))], True)


# A re-clean region of pond seed 1801 (issue 18's bench): its ring nearly touches itself at
# one vertex (indices 25 and 30 are 4e-14 m apart), so a chord there passes the diagonal test
# yet holds no convex piece. The programme raised KeyError; now that chord leaves the table
# and, the root lost, convex_pieces falls back to Hertel-Mehlhorn.
NEAR_PINCH = np.array(
    [
        (9.28499612574222, 1.9645032492228842),
        (9.164403329529923, -0.4823901503032207),
        (7.999799160919787, -1.26055514169772),
        (3.517504856935976, -1.1646040008335126),
        (2.8352947442977254, -0.48239470674929485),
        (2.739339211271425, 1.9454510055845398),
        (2.5246580363051465, 1.9938338860092195),
        (1.1235737080144852, 1.9569306206786612),
        (0.5319374122468584, 1.4713866667905853),
        (0.5319379779229427, 0.5285931931387594),
        (1.413299453232581, 1.7975033903758798e-05),
        (-3.999899146271476, -0.03914251052343501),
        (-3.9999010460090707, -3.9978037151387205),
        (2.334154812970352, -3.9568942919334438),
        (2.8753395071962764, -3.5555238645099485),
        (3.0246547249006017, -2.8048632198849526),
        (2.6782623819090006, -2.2269432963736455),
        (1.9569184863418796, -1.9999541825426788),
        (2.7062467990445396, -1.6598855419743885),
        (4.2371133978728714, -2.0489058666005744),
        (3.7123996159067545, -2.4443828962344796),
        (3.5486848936895563, -3.097970367812593),
        (4.348779828006365, -3.980738027829461),
        (10.641887298990591, -3.9951336982339476),
        (11.2509767670007, -3.7070553872945657),
        (11.543869561550032, -2.999948430372232),
        (12.16118668351255, -3.9238275924933936),
        (14.000095842658366, -3.8890435644802515),
        (14.000092855825011, -2.110849440741374),
        (12.161185574857111, -2.0760685274711532),
        (11.54386956155003, -2.999948430372196),
        (11.250975918472562, -2.2928418249217253),
        (10.544429067750748, -1.9999765462886878),
        (11.422498284971088, -1.881897283795491),
        (11.931886416449663, -1.1950660358302616),
        (11.724111091719044, -0.36558255431553344),
        (10.951660525192937, -3.8182018098113706e-06),
        (14.00008912807021, 0.1084480213548246),
        (14.000086132994957, 1.8915489109131898),
    ]
)
NEAR_PINCH_TOL = 1.8971020244982272e-08


def test_a_near_pinched_ring_falls_back_instead_of_failing():
    with pytest.raises(RuntimeError):
        keil_decomposition(NEAR_PINCH, NEAR_PINCH_TOL)
    polygon = Polygon(NEAR_PINCH)
    pieces, exact = convex_pieces(polygon, NEAR_PINCH_TOL)
    assert not exact
    polys = [Polygon(NEAR_PINCH[p]) for p in pieces]
    assert all(_convex(p) for p in polys)
    assert sum(p.area for p in polys) == pytest.approx(polygon.area, rel=1e-9)


# ---- clean-up -----------------------------------------------------------------------------


def test_clean_up_drops_duplicate_collinear_and_tiny_vertices_but_keeps_the_area():
    messy = Polygon(
        [(0, 0), (0, 0), (2, 0), (5, 0), (10, 0), (10, 1e-13), (10, 5), (10, 5 + 1e-12),
         (5, 5), (0, 5), (0, 2.5)]
    )  # fmt: skip
    clean = clean_polygon(messy)
    assert len(clean.exterior.coords) - 1 == 4
    assert clean.area == pytest.approx(messy.area, rel=1e-9)
    assert clean.exterior.is_ccw


def test_clean_up_never_grows_the_region_beyond_tol_and_shrinks_it_at_most_inward_tol():
    # A buffered (rounded) shape: convex arcs may be simplified inward, concave ones not.
    region = box(0, 0, 40, 20).difference(box(15, 8, 25, 30)).buffer(3.0, quad_segs=32)
    clean = clean_polygon(region, 1e-9, 0.01)
    assert len(clean.exterior.coords) < len(region.exterior.coords)
    assert clean.difference(region).area <= 1e-9 * region.area
    assert region.hausdorff_distance(clean) <= 0.01 + 1e-9
    strict = clean_polygon(region, 1e-9)
    assert strict.symmetric_difference(region).area <= 1e-9 * region.area


def test_clean_up_orients_holes_clockwise_so_their_corners_are_reflex():
    region = Polygon(box(0, 0, 10, 10).exterior.coords, [box(4, 4, 6, 6).exterior.coords])
    clean = clean_polygon(orient(region, sign=-1.0))
    hole = np.asarray(clean.interiors[0].coords)[:-1]
    assert reflex_mask(hole).all()
    assert not reflex_mask(ccw_xy(clean)).any()


# ---- holes --------------------------------------------------------------------------------


def _holey(count_x, count_y, radius=1.2):
    holes = [
        Point(3 + 6 * i, 3 + 6 * j).buffer(radius, quad_segs=2).exterior.coords[::-1]
        for i in range(count_x)
        for j in range(count_y)
    ]
    return Polygon(box(0, 0, 6 * count_x, 6 * count_y).exterior.coords, holes)


@pytest.mark.parametrize("holes", [(1, 1), (3, 1), (5, 3)])
def test_split_holes_gives_simple_parts_that_tile_the_region(holes):
    region = _holey(*holes)
    parts = split_holes(region)
    assert all(len(p.interiors) == 0 and p.is_valid for p in parts)
    assert union_matches(parts, region, rtol=1e-9)
    assert len(parts) >= 2


def test_square_with_a_square_hole_becomes_two_sweepable_cells():
    region = Polygon(box(0, 0, 10, 10).exterior.coords, [box(4, 4, 6, 6).exterior.coords])
    cells = decompose_region(region, 1.0)
    assert union_matches([c.polygon for c in cells], region)
    assert all(is_monotone(c.polygon, c.sweep_angle) for c in cells)
    assert len(cells) == 2


def test_fifteen_holes_decompose_into_monotone_cells_in_well_under_ten_seconds():
    region = _holey(5, 3)
    start = time.process_time()
    cells = decompose_region(region, 1.0)
    assert time.process_time() - start < 10.0
    assert union_matches([c.polygon for c in cells], region)
    assert all(len(c.polygon.interiors) == 0 and c.polygon.exterior.is_ccw for c in cells)
    assert all(is_monotone(c.polygon, c.sweep_angle) for c in cells)


def test_holes_that_cannot_be_cut_fall_back_to_hertel_mehlhorn(monkeypatch):
    import usv_planner.decomposition as decomposition

    def no_cuts(*_args, **_kwargs):
        raise RuntimeError("no diagonal cut from a hole found")

    monkeypatch.setattr(decomposition, "split_holes", no_cuts)
    region = _holey(3, 1)
    result = decomposition.decompose_region_detailed(region, 1.0)
    assert not result.exact
    assert union_matches([c.polygon for c in result.cells], region)
    assert all(is_monotone(c.polygon, c.sweep_angle) for c in result.cells)
    assert len(result.cells) <= result.pieces


# ---- decompose_region ---------------------------------------------------------------------


@settings(max_examples=40, deadline=None)
@given(simple_polygons(max_n=14))
def test_cells_tile_the_region_and_are_monotone_for_their_sweep_angle(poly):
    cells = decompose_region(poly, 1.5)
    assert all(isinstance(c, Cell) for c in cells)
    assert union_matches([c.polygon for c in cells], poly)
    for c in cells:
        assert c.polygon.exterior.is_ccw
        assert 0.0 <= c.sweep_angle < math.pi
        assert c.altitude == pytest.approx(altitude(c.polygon, c.sweep_angle), abs=1e-9)
        assert is_monotone(c.polygon, c.sweep_angle)
    assert len(cells) <= len(convex_pieces(clean_polygon(poly), 1e-9)[0])


def test_multipolygon_is_decomposed_part_by_part():
    two = MultiPolygon([box(0, 0, 2, 2), box(5, 0, 8, 1)])
    cells = decompose_region(two, 1.0)
    assert len(cells) == 2
    assert union_matches([c.polygon for c in cells], two)


def test_empty_region_gives_no_cells_and_bad_spacing_is_refused():
    assert decompose_region(Polygon(), 1.0) == []
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="lane_spacing"):
            decompose_region(box(0, 0, 1, 1), bad)


@pytest.mark.parametrize(
    ("region", "fault"),
    [
        (Polygon([(0, 0), (2, 2), (2, 0), (0, 2)]), "Self-intersection"),
        ([(0, 0), (1, math.nan), (1, 1), (0, 1)], "not a valid polygon"),
        (LineString([(0, 0), (1, 1)]), "Polygon or MultiPolygon"),
    ],
)
def test_invalid_regions_get_a_one_line_error(region, fault):
    if isinstance(region, list):
        with np.errstate(invalid="ignore"):
            region = Polygon(region)
    with pytest.raises(ValueError, match=fault) as err:
        decompose_region(region, 1.0)
    assert "\n" not in str(err.value)


def test_tiny_edges_and_near_collinear_buffer_vertices_do_not_break_the_decomposition():
    region = box(0, 0, 20, 10).difference(box(8, 4, 12, 20)).buffer(0.0)
    wobbly = Polygon(
        [(x + 1e-11 * math.sin(7 * k), y) for k, (x, y) in enumerate(region.exterior.coords[:-1])]
    )
    cells = decompose_region(wobbly, 1.0)
    assert union_matches([c.polygon for c in cells], wobbly)
    assert all(is_monotone(c.polygon, c.sweep_angle) for c in cells)
