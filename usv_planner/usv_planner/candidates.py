"""Candidate coverings of one lane-region piece, and the one objective that chooses between them.

Map frame, metres. For every connected piece of the lane region (``api``):

- ``grid``: the safe survey grid (``usv_planner.grid``) at the best scanned angles and both line
  placements, one route through all its chains (and, for a grid of one chain, its middle-out
  routes). Always built, on any outline.
- ``msa`` (Keil's minimal convex decomposition + MSA merging), ``sweep`` / ``bcd`` (the
  boustrophedon cells of a single-angle sweep, merged while monotone or not) and ``cells``
  (single-grid cells, ``sweep_cells.grid_decompositions``): the decompositions, built where the
  piece's decomposition outline has at most ``DECOMPOSE_MAX_VERTICES`` vertices (their cost
  grows with the cube of the reflex vertices; a jagged natural shore has hundreds).

Every candidate is judged by one objective (``choose``): among those that sweep at least
``COVERAGE_TARGET`` of the reachable area near the piece, the fewest turns, then the shortest
route; if none does, the same among those within ``COVERAGE_SLACK`` of the best coverage.
Turns are counted as the yardstick counts them (``turns.count_reversals``: a U-turn, an
out-and-back excursion and a spike of a turn along a jagged edge are each one) over the
candidate's own routes, plus one per connection between two of its cells (a transit between
cells is a reversal more often than not). So a decomposition is kept only where it beats the
grid it could have been.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import shapely
import shapely.affinity
import shapely.errors
from shapely.geometry import LineString, Polygon

from usv_planner.grid import best_grids, grid_routes
from usv_planner.lanes import CORNERS, CellRoute, NotMonotoneError, route_from_lanes, sweep_lanes
from usv_planner.near import near_parts, swept_share
from usv_planner.spurs import add_spurs, spur_turns
from usv_planner.sweep_cells import (
    SweepMemo,
    best_single_angle,
    grid_decompositions,
    polygons_of,
    sweep_decomposition,
)
from usv_planner.transit import FreeSpace
from usv_planner.turns import count_reversals

#: The coverage every candidate must reach near its piece: the yardstick's 0.99, plus 0.001
#: for the rounding of the buffers.
COVERAGE_TARGET = 0.991
DECOMPOSE_MAX_VERTICES = 150
#: The grids are built with a line's runs shorter than each of these many lane spacings left
#: out (``grid.grid_routes``): a scrap a line cuts beyond a spike of a jagged shore is a chain
#: of its own, with turns to reach it; the headland laps sweep most of what it would.
FRAGMENT_DROPS = (0.0, 1.0, 2.0, 4.0, 8.0)
GRID_ANGLES = 2  # best scanned angles per line placement built as grid candidates
MAX_SPURS_ANY = 6  # spurs on a candidate when no candidate reaches the target (measured:
#: more bought lake_1301_018 15 turns for 0.0003 of the yardstick's swept fraction)
MIN_PIECE_AREA = 1e-4  # m^2
#: Smoothed headland laps (``smoothed_outline``): opening radii and simplification, in lane
#: spacings (each further radius only where no grid reaches the target with the ones
#: before). They are drawn on the exact lane-region piece, not on its decomposition outline
#: (simplified within ``api.OUTLINE_TOLERANCE`` x w inside it): on a small piece by a jagged
#: shore the band between the two is several per cent of the reachable area (measured:
#: lake_1301_013's pieces, at most 0.975 and 0.955 swept by anything inside the outline; 0.991
#: and 0.973 with a lap on the piece opened by w). The last radius, 0, laps the piece itself
#: (just inside it): where the lane region is narrower than the width (a marina's slips,
#: a narrow arm between jagged shores) the openings remove it, and the outline leaves a band
#: along each side unswept (measured: lake_2718_000, a marina, at most 0.964 swept without
#: it, 0.999 with it at the same turns; seed 7 lake 1: 0.986 before).
SMOOTH_RADII = (1.0, 0.5, 0.0)
SMOOTH_TOLERANCE = 0.01


@dataclass
class CellWork:
    """A cell ready for the tour: its polygon, sweep angle (rad), altitude (m) and the routes
    for its four entries (``lanes.CORNERS``)."""

    region_id: int
    polygon: Polygon
    sweep_angle: float
    altitude: float
    routes: list[CellRoute]


@dataclass
class Candidate:
    """One covering of a piece: its cells and the objective's figures."""

    name: str
    cells: list[CellWork]
    turns: int
    length: float  # m, the cells' routes (transits between cells not included)
    coverage: float  # of the reachable area near the piece

    def key(self) -> tuple:
        return (self.turns, self.length)


def _reversed(route: CellRoute) -> CellRoute:
    m = len(route.points) - 1
    pieces = tuple((k, m - b, m - a) for k, a, b in reversed(route.pieces))
    return CellRoute(
        route.points[::-1].copy(), pieces, route.lane_count, route.lane_length, route.turn_length
    )


#: Polylines are buffered in pieces of this many points (round caps, which is the round join
#: of the whole line where two pieces meet): GEOS buffers a long self-overlapping route (a
#: boustrophedon over a zigzag edge) in seconds, its pieces in milliseconds.
BUFFER_CHUNK = 32


def _chunks(points: np.ndarray) -> list[np.ndarray]:
    step = BUFFER_CHUNK - 1
    return [points[i : i + BUFFER_CHUNK] for i in range(0, max(len(points) - 1, 1), step)]


def coverage_of(lines: list[np.ndarray], near, width: float) -> float:
    """The yardstick's swept fraction (``usv_planner.near``) of the polylines buffered by w/2
    (``BUFFER_CHUNK``; round ends: at most a half disc of w/2 more at each end of a route),
    on ``near`` (a ``NearArea`` or a plain geometry)."""
    reach, _ = near_parts(near)
    if reach.is_empty or reach.area <= 0:
        return 1.0
    geoms = [LineString(c) for p in lines if len(p) >= 2 for c in _chunks(np.asarray(p))]
    if not geoms:
        return 0.0
    try:
        swept = shapely.union_all(shapely.buffer(geoms, 0.5 * width, quad_segs=4))
        return swept_share(swept, near)
    except shapely.errors.GEOSException:
        return 0.0


def smoothed_outline(
    outline: Polygon, width: float, radius: float = SMOOTH_RADII[0]
) -> list[Polygon]:
    """The outline's (or piece's) morphological opening by ``radius`` x w, shrunk by a
    further ``SMOOTH_TOLERANCE`` x w and simplified within as much: inside it (so a lap on it
    keeps the safety distance), without the spikes and inlets narrower than 2 r at which a lap
    on the jagged outline reverses (the yardstick's 150 deg within 3 w)."""
    r, tol = radius * width, SMOOTH_TOLERANCE * width
    # the erosion's arcs are chords, up to 1 - cos(pi/16) of the radius inside the circle: it
    # is taken that much deeper. GEOS's simplification of a jagged input still leaves the
    # ring a few cm outside here and there (measured: a lap 0.98 m from land at a 1 m safety
    # distance), so the shape is clipped to the outline; the notches that leaves are too
    # small to turn the heading (the counter samples every w/8).
    deeper = (r + tol) / math.cos(math.pi / 16)
    opened = outline.buffer(-deeper, quad_segs=4).buffer(r, quad_segs=4).simplify(tol)
    opened = opened.intersection(outline)
    return [p for p in polygons_of(opened) if p.area > MIN_PIECE_AREA]


def _with_headlands(
    route: CellRoute, shapes: list[Polygon], rings: str, space: FreeSpace
) -> CellRoute:
    """``route`` preceded by headland laps: once round the outline's exterior (``rings`` =
    "exterior") or round every ring ("all"), each lap starting and ending at its vertex
    nearest to where the boat is, joined by free-space transits. A lap sweeps the band beyond
    the lane region next to land and the crescents between lane ends on oblique sides, with
    no reversal where the outline turns gently. ``shapes``: the outline, or its
    ``smoothed_outline`` (laps that pay no reversal at the spikes of a jagged shore)."""
    if not shapes:
        raise ValueError("nothing left of the outline to lap")
    loops = [sh.exterior for sh in shapes]
    if rings == "all":
        loops += [ring for sh in shapes for ring in sh.interiors]
    pts: list[np.ndarray] = []
    pieces: list[tuple[str, int, int]] = []
    lane_len = 0.0
    target = route.entry
    ordered = []
    for ring in loops:
        xy = np.asarray(ring.coords)[:-1]
        k = int(np.argmin(np.hypot(*(xy - target).T)))
        ordered.append(np.vstack([xy[k:], xy[:k], xy[k : k + 1]]))
    for lap in ordered:
        if pts:
            leg = space.path_between(pts[-1], lap[0])
            a = len(pts) - 1
            pts.extend(leg[1:])
            pieces.append(("transit", a, len(pts) - 1))
            a = len(pts) - 1
            pts.extend(lap[1:])
        else:
            a = 0
            pts.extend(lap)
        pieces.append(("lane", a, len(pts) - 1))
        lane_len += float(np.hypot(*np.diff(lap, axis=0).T).sum())
    leg = space.path_between(pts[-1], route.entry)
    a = len(pts) - 1
    pts.extend(leg[1:])
    if len(pts) - 1 > a:
        pieces.append(("transit", a, len(pts) - 1))
    offset = len(pts) - 1
    pts.extend(route.points[1:])
    pieces.extend((kind, i + offset, j + offset) for kind, i, j in route.pieces)
    points = np.asarray(pts)
    total = float(np.hypot(*np.diff(points, axis=0).T).sum())
    lanes = lane_len + route.lane_length
    return CellRoute(points, tuple(pieces), route.lane_count, lanes, total - lanes)


def grid_candidates(
    region_id: int,
    outline: Polygon,
    width: float,
    space: FreeSpace,
    near,
    piece: Polygon | None = None,
) -> list[Candidate]:
    """The safe survey grids of a piece (module doc), each also with headland laps round the
    exterior and round every ring (``_with_headlands``); ``outline``: the piece's
    decomposition outline, ``near``: the reachable area its coverage is measured on,
    ``piece``: the exact lane-region piece the smoothed laps are drawn on (default the
    outline). Where none of them reaches ``COVERAGE_TARGET``, the laps are also tried on the
    piece opened by the smaller ``SMOOTH_RADII`` (they follow narrower inlets)."""
    out = []
    minx, miny, maxx, maxy = outline.bounds
    base = outline if piece is None else piece
    starts = [np.array([minx, miny]), np.array([maxx, maxy])]
    plains, middles = [], []
    for grid in best_grids(outline, width, GRID_ANGLES):
        levels = grid_routes(
            outline,
            grid,
            space.visible,
            space.path_between,
            starts,
            space.shortest_paths,
            drops=FRAGMENT_DROPS,
            middle_out=True,
        )
        for drop, routes in zip(FRAGMENT_DROPS, levels, strict=True):
            # the starts' routes, and (one chain) the two middle-out routes: each a candidate
            for group, into in ((routes[: len(starts)], plains), (routes[len(starts) :], middles)):
                if group:
                    cells = [
                        CellRoute(r.points, r.pieces, r.lane_count, r.lane_length, r.other_length)
                        for r in group
                    ]
                    into.append((grid, drop, cells))
    # middle-out first: it makes a reversal fewer on the same lanes, so the plain routes it
    # beats are not built further (``good_turns``)
    plains = middles + plains
    rings = ("exterior", "all") if outline.interiors else ("exterior",)
    for k, radius in enumerate(SMOOTH_RADII):
        if k and any(c.coverage >= COVERAGE_TARGET for c in out):
            break
        shapes = [smoothed_outline(base, width, radius)] + ([[outline]] if k == 0 else [])
        for grid, drop, plain in plains:
            variants = [plain] if drop == 0 and k == 0 else []  # scraps left out: laps sweep them
            for ring in rings:
                for shape in shapes:
                    try:
                        variants.append([_with_headlands(r, shape, ring, space) for r in plain])
                    except ValueError:  # a lap's transit found no way through free space
                        continue
            for cell_routes in variants:
                cand = _grid_candidate(
                    region_id, outline, grid, width, near, "grid", cell_routes, good_turns(out)
                )
                if cand is not None:
                    out.append(cand)
    return out


def good_turns(candidates: list[Candidate]) -> int | None:
    """The fewest turns among the candidates that reach ``COVERAGE_TARGET`` (None if none
    does). A candidate with more can never be chosen (``choose``) nor tried with spurs
    (``with_spurs``: only those with at least two turns fewer), so it is not built further:
    the choice is the same, without the coverage of the candidates that cannot win."""
    good = [c.turns for c in candidates if c.coverage >= COVERAGE_TARGET]
    return min(good) if good else None


def _grid_candidate(
    region_id: int,
    outline: Polygon,
    grid,
    width: float,
    near,
    name: str,
    cell_routes: list[CellRoute],
    bound: int | None = None,
) -> Candidate | None:
    """One grid route variant as a one-cell candidate: its two starts and their reversals are
    the cell's four entries. None if it has more turns than ``bound`` (``good_turns``)."""
    routes = list(cell_routes)
    while len(routes) < 2:
        routes.append(routes[0])
    routes += [_reversed(r) for r in routes[:2]]
    local = shapely.affinity.rotate(outline, -grid.angle, origin=(0, 0), use_radians=True)
    cell = CellWork(region_id, outline, grid.angle, local.bounds[3] - local.bounds[1], routes)
    best = min(routes[:2], key=lambda r: r.length)
    turns = count_reversals(best.points, width)
    if bound is not None and turns > bound:
        return None
    return Candidate(name, [cell], turns, best.length, coverage_of([best.points], near, width))


def _monotone_pieces(polygon: Polygon, sweep_angle: float) -> list[Polygon]:
    """Slabs between a cell's vertices' sweep-frame heights (trapezoids, convex): the fallback
    for a cell that is not sweep-monotone."""
    c, s = math.cos(-sweep_angle), math.sin(-sweep_angle)
    coords = np.vstack([np.asarray(r.coords) for r in [polygon.exterior, *polygon.interiors]])
    ys = np.unique(np.round(coords[:, 0] * s + coords[:, 1] * c, 9))
    local = shapely.affinity.rotate(polygon, -sweep_angle, origin=(0, 0), use_radians=True)
    minx, _, maxx, _ = local.bounds
    out = []
    for y0, y1 in zip(ys[:-1], ys[1:], strict=True):
        slab = shapely.box(minx - 1, y0, maxx + 1, y1)
        for piece in polygons_of(local.intersection(slab)):
            if piece.area > MIN_PIECE_AREA:
                out.append(
                    shapely.affinity.rotate(piece, sweep_angle, origin=(0, 0), use_radians=True)
                )
    return out


def monotone_cells(cell, spacing: float, exposed) -> list[tuple[Polygon, float, float, list]]:
    """(polygon, sweep angle, altitude, lanes) of a decomposition cell; a cell some lane crosses
    twice (not sweep-monotone) is split into slabs that every lane crosses once."""
    poly = shapely.geometry.polygon.orient(cell.polygon, 1.0)
    angle = float(cell.sweep_angle) % math.pi
    heights = getattr(cell, "lane_heights", None)  # a shared lane grid, if the cell has one
    try:
        return [
            (poly, angle, float(cell.altitude), sweep_lanes(poly, angle, spacing, exposed, heights))
        ]
    except NotMonotoneError:
        out = []
        for slab in _monotone_pieces(poly, angle):
            try:
                pieces = [(slab, sweep_lanes(slab, angle, spacing, exposed, heights))]
            except NotMonotoneError:
                # rounding left a notch in the slab: its triangles are convex
                tris = polygons_of(shapely.constrained_delaunay_triangles(slab))
                pieces = [
                    (t, sweep_lanes(t, angle, spacing, exposed, heights))
                    for t in tris
                    if t.area > MIN_PIECE_AREA
                ]
            for piece, lanes in pieces:
                piece = shapely.geometry.polygon.orient(piece, 1.0)
                local = shapely.affinity.rotate(piece, -angle, origin=(0, 0), use_radians=True)
                out.append((piece, angle, local.bounds[3] - local.bounds[1], lanes))
        return out


def _decompositions(
    outline: Polygon, width: float, exposed, decompose: Callable, portfolio: bool
) -> list[tuple[str, list | None]]:
    """The decompositions of a piece (module doc). One that fails on degenerate geometry (a
    GEOS error) is left out: the grid always stands."""
    out: list[tuple[str, list | None]] = []
    try:
        out.append(("msa", decompose(outline, width)))
    except (shapely.errors.GEOSException, ValueError):
        pass
    if not portfolio:
        return out
    memo = SweepMemo()
    try:
        angle = best_single_angle(outline, width)
        out.append(("sweep", sweep_decomposition(outline, width, exposed, True, angle, memo)))
        out.append(("bcd", sweep_decomposition(outline, width, exposed, False, angle, memo)))
    except (shapely.errors.GEOSException, ValueError):
        pass
    try:
        grids = grid_decompositions(outline, width, exposed=exposed, memo=memo)
        out.extend(("cells", c) for c in grids)
    except (shapely.errors.GEOSException, ValueError):
        pass
    return out


def decomposition_candidates(
    region_id: int,
    outline: Polygon,
    width: float,
    exposed,
    near,
    decompose: Callable,
    portfolio: bool = True,
    rivals: list[Candidate] | None = None,
) -> list[Candidate]:
    """The decompositions of a piece as candidates (module doc). ``rivals``: the piece's
    other candidates; a decomposition with more turns than the best that reaches the target
    (``good_turns``) is left out as soon as its first routes show it."""
    out: list[Candidate] = []
    rivals = [] if rivals is None else rivals
    for name, cells in _decompositions(outline, width, exposed, decompose, portfolio):
        if not cells:
            continue
        bound = good_turns(rivals + out)
        try:
            work = [wk for cell in cells for wk in monotone_cells(cell, width, exposed)]
            turns = len(work) - 1
            first = []
            for poly, angle, lanes in ((w[0], w[1], w[3]) for w in work):
                memo: dict = {}  # the cell's excursions, shared by its four corners
                first.append((route_from_lanes(poly, angle, lanes, 0, width, memo), memo))
                turns += count_reversals(first[-1][0].points, width)
                if bound is not None and turns > bound:
                    break
            if bound is not None and turns > bound:
                continue
            built = []
            for (poly, angle, alt, lanes), (route, memo) in zip(work, first, strict=True):
                routes = [route] + [
                    route_from_lanes(poly, angle, lanes, c, width, memo) for c in CORNERS[1:]
                ]
                built.append(CellWork(region_id, poly, angle, alt, routes))
        except (shapely.errors.GEOSException, ValueError):
            continue
        routes0 = [cw.routes[0] for cw in built]
        out.append(
            Candidate(
                name,
                built,
                turns,
                float(sum(r.length for r in routes0)),
                coverage_of([r.points for r in routes0], near, width),
            )
        )
    return out


#: Candidates short of the target tried with spurs (``with_spurs``): the fewest-turn ones
#: within this much coverage of it.
SPUR_CANDIDATES = 3
SPUR_SPAN = 0.04


def _reference_routes(cand: Candidate) -> list[int]:
    """Per cell, the route the objective measured (a grid: the shorter of its two starts)."""
    if cand.name == "grid" and len(cand.cells) == 1:
        routes = cand.cells[0].routes
        return [min(range(min(2, len(routes))), key=lambda i: routes[i].length)]
    return [0] * len(cand.cells)


def with_spurs(
    candidates: list[Candidate], piece: Polygon, near, width: float, space: FreeSpace
) -> list[Candidate]:
    """``candidates`` and, for the few fewest-turn ones short of ``COVERAGE_TARGET``, the
    same covering with spurs (``usv_planner.spurs``) that reaches it, if that costs fewer
    turns than the best candidate that already does."""
    good = [c.turns for c in candidates if c.coverage >= COVERAGE_TARGET]
    best = min(good) if good else None
    short = sorted(
        (c for c in candidates if COVERAGE_TARGET - SPUR_SPAN <= c.coverage < COVERAGE_TARGET),
        key=Candidate.key,
    )
    out = list(candidates)
    for cand in short[:SPUR_CANDIDATES]:
        budget = (best - cand.turns - 1) if best is not None else MAX_SPURS_ANY
        if budget < 1:
            continue
        ref = _reference_routes(cand)
        done = add_spurs(
            [cw.routes for cw in cand.cells],
            ref,
            piece,
            near,
            width,
            space.path_between,
            COVERAGE_TARGET,
            budget,
        )
        if done is None:
            continue
        routes, _, coverage = done
        cells = [
            CellWork(cw.region_id, cw.polygon, cw.sweep_angle, cw.altitude, r)
            for cw, r in zip(cand.cells, routes, strict=True)
        ]
        turns = spur_turns(routes, ref, width) + (len(cells) - 1 if cand.name != "grid" else 0)
        length = float(sum(r[i].length for r, i in zip(routes, ref, strict=True)))
        out.append(Candidate(cand.name, cells, turns, length, coverage))
        if best is None or turns < best:
            best = turns
    return out


#: Where no candidate reaches the target, the fewest turns among those within this much of the
#: best coverage (measured: lake_2718_008's shore piece, best 0.9892 with 150 turns, 0.9887
#: with 89).
COVERAGE_SLACK = 0.001


def choose(candidates: list[Candidate]) -> Candidate:
    """The objective (module doc): fewest turns, then shortest, among the candidates that
    reach ``COVERAGE_TARGET``; else among those within ``COVERAGE_SLACK`` of the best
    coverage."""
    if not candidates:
        raise ValueError("no candidate covering")
    good = [c for c in candidates if c.coverage >= COVERAGE_TARGET]
    if good:
        return min(good, key=Candidate.key)
    top = max(c.coverage for c in candidates)
    close = [c for c in candidates if c.coverage >= top - COVERAGE_SLACK]
    return min(close, key=Candidate.key)
