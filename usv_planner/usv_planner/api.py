"""The coverage planner's front door: mission -> :class:`Plan` (path, segments, cells, stats).

Pipeline (``plan_mission``), all in the ``map`` frame, metres, as named stages:

1. ``validate_request``: lane spacing, safety distance, start; a job too big for the lane
   budget (``MAX_LANE_METRES``, ``MAX_LANES``) or a spacing under ``MIN_LANE_SPACING`` is
   refused at once (PlanningError, one line).
2. ``free_space_stage``: free space F = (water − dead zones) eroded by the safety distance s
   (round joins, ``_erode``) carries the transits; the lane region L = cleanable ∩ F: lanes
   live in L and the cleaning width sweeps w/2 beyond it, which covers the "reachable" area of
   :func:`swept_fraction`. Its pieces free water connects to home are planned (the others'
   targets are unreachable); each gets a decomposition outline (``decomposition_outline``:
   simplified within ``OUTLINE_TOLERANCE`` x w, inside the piece).
3. ``candidates_stage``: per piece, the safe survey grid always, and Keil + MSA and the sweep
   and single-grid decompositions where the outline is small (``usv_planner.candidates``).
4. ``choice_stage``: per piece the candidate with the fewest turns, then the shortest, among
   those that sweep the coverage target; turns counted as the yardstick counts them.
5. ``tour_stage``: shortest transits in F (``transit``) between every cell's entries and exits;
   the tour over cells x entries by ``tour.solve_tour`` (exact DP up to
   ``tour.EXACT_MAX_CELLS`` cells, heuristic above), also with each transit that reverses
   the heading charged ``TOUR_REVERSAL_COSTS`` lane spacings (only where the first tour has
   such a transit); ``fewest_turns`` keeps the tour whose path has the fewest turns, then the
   shortest.
6. ``path_stage``: start -> transit -> cell routes joined by transits -> home, its hairpins
   mended (``hairpins``: no leg shorter than the vehicle's ``min_reversal_leg`` at a heading
   reversal).
7. ``statistics_stage``: ``plan.json``'s figures (``turns``: heading reversals of the path).

If home (or the start) is itself closer than s to land or a dead zone, the path begins/ends with
a straight leg to the nearest point of F: the only part of a plan inside the safety margin, and
``stats["home_clearance_m"]`` says how far home is from the nearest obstacle.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import shapely
import shapely.affinity
import shapely.errors
import shapely.ops
from shapely.geometry import LineString, MultiPolygon, Point, Polygon

from usv_common.energy import Weather
from usv_planner.candidates import (
    DECOMPOSE_MAX_VERTICES,
    Candidate,
    CellWork,
    choose,
    decomposition_candidates,
    grid_candidates,
    with_spurs,
)
from usv_planner.energy import energy_stats
from usv_planner.hairpins import mend_hairpins, reindex
from usv_planner.lanes import CORNERS
from usv_planner.mission import Mission, MissionError, load_mission
from usv_planner.near import NearArea
from usv_planner.sweep_cells import polygons_of
from usv_planner.tour import EXACT_MAX_CELLS, solve_tour, tour_cost
from usv_planner.transit import FreeSpace
from usv_planner.turns import count_reversals, junction_reverses

EROSION_MARGIN = 1e-3  # m added to the safety distance in the erosions (numerical headroom)
EROSION_QUAD_SEGS = 4
#: GEOS simplifies a jagged input before offsetting it: measured on generated lakes, a round
#: erosion by d keeps 0.977 d from land at worst; 3 % more of d restores the full distance.
EROSION_SLACK = 0.03
#: Bad-input limits (``validate_request``): lane spacings under 0.2 m are refused, and so is a
#: job of more than 400 km of lanes (about 4 days of sweeping at 1.2 m/s) or 20,000 lanes.
MIN_LANE_SPACING = 0.2  # m
MAX_LANE_METRES = 400_000.0  # m
MAX_LANES = 20_000
#: Decomposition outlines are simplified within this many lane spacings: well under the w/4
#: the issue allows.
OUTLINE_TOLERANCE = 0.1
MIN_PIECE_AREA = 1e-4  # m^2: lane-region slivers below this are numerical dust
JOIN_TOLERANCE = 1e-6  # m: consecutive path pieces meeting within this share a point
SWEPT_QUAD_SEGS = 16  # arc resolution of the buffers in swept_fraction
SWEPT_CHUNK = 500  # track points per buffer in swept_area (then united)
#: The tour is solved with its cost (m) plus each of these many lane spacings for every
#: transit that reverses the heading (``turns.junction_reverses``: a cell change or the way
#: home); the path with the fewest turns, then the shortest, is kept (the one objective of
#: ``candidates.choose``; the junction test only estimates the yardstick's count).
TOUR_REVERSAL_COSTS = (0.0, 8.0, 50.0)


class PlanningError(ValueError):
    """The mission is valid but this request cannot be planned (one-line message)."""


@dataclass(frozen=True)
class Segment:
    """A stretch of the path: points path[start .. end] (inclusive), of one kind."""

    kind: str  # "lane" | "turn" | "transit"
    cell_id: int  # -1 for a transit
    start: int
    end: int
    length: float  # m


@dataclass(frozen=True)
class PlannedCell:
    """A cell of the plan (map frame)."""

    id: int
    region_id: int  # connected piece of the lane region it belongs to
    polygon: Polygon
    sweep_angle: float  # rad, lane direction from +x CCW, [0, pi)
    altitude: float  # m, extent perpendicular to the lanes
    lane_count: int
    visit_order: int  # position in the tour (0 = first)
    entry_corner: int  # lanes.CORNERS


@dataclass(frozen=True, eq=False)
class Plan:
    """A coverage plan: ``path`` (N, 2) m in map, from start (home) through every cell to home."""

    mission: Mission  # with the safety distance used
    lane_spacing: float  # m
    path: np.ndarray
    segments: list[Segment]
    cells: list[PlannedCell]
    stats: dict
    unreachable_targets: tuple[str, ...] = ()
    lane_region: Polygon | MultiPolygon = field(default_factory=Polygon)

    def segment_points(self, segment: Segment) -> np.ndarray:
        return self.path[segment.start : segment.end + 1]


# --------------------------------------------------------------------------- geometry helpers


def _erode(geom, distance: float):
    """Conservative round erosion: arcs of ``EROSION_QUAD_SEGS`` chords per quarter, the
    distance enlarged so that every chord keeps ``distance`` (a chord of a quarter's
    n-th lies cos(pi / 4n) of the radius from the centre). Mitred erosion is not used: on a
    jagged shore its spikes reach up to 10 x the distance into the water and cut free space
    into pockets (measured: 20-60 % of a generated lake's free water lost). ``EROSION_SLACK``
    covers GEOS's own simplification of the input."""
    if geom.is_empty:
        return Polygon()
    grow = 1.0 / math.cos(math.pi / (4 * EROSION_QUAD_SEGS)) + EROSION_SLACK
    return geom.buffer(-distance * grow, quad_segs=EROSION_QUAD_SEGS)


def lane_region_pieces(mission: Mission, space: FreeSpace) -> list[Polygon]:
    """Cleanable area ∩ eroded free space: the safety distance applies to land, islands and
    dead zones only; where a target borders open water the lanes run to its edge, so the gaps
    between lane ends fall outside the cleanable area instead of inside it."""
    clip = mission.cleanable.intersection(space.geometry)
    pieces = polygons_of(clip)
    return [shapely.geometry.polygon.orient(p, 1.0) for p in pieces if p.area > MIN_PIECE_AREA]


def free_space(mission: Mission, safety: float, slack: float = 0.0) -> FreeSpace:
    """Free water eroded by the safety distance (plus margin), ready for shortest paths;
    ``slack`` as for ``transit.FreeSpace``."""
    return FreeSpace(_erode(mission.free_water, safety + EROSION_MARGIN), slack)


def anchor_point(space: FreeSpace, xy: np.ndarray) -> tuple[np.ndarray, int]:
    """xy itself if inside the free space, else the nearest point of it; and its component."""
    comp = space.component(xy)
    if comp >= 0:
        return np.asarray(xy, float), comp
    if not space.polygons:
        raise PlanningError("no free water: the safety distance closes every passage")
    dists = [p.distance(Point(xy)) for p in space.polygons]
    comp = int(np.argmin(dists))
    poly = space.polygons[comp]
    # the nearest point of a slightly shrunk copy lies strictly inside the free space
    inner = polygons_of(poly.buffer(-1e-4, join_style="mitre"))
    target = min(inner, key=lambda g: g.distance(Point(xy))) if inner else poly
    p = np.asarray(shapely.ops.nearest_points(target, Point(xy))[0].coords[0])
    return p, comp


def _default_decompose() -> Callable:
    from usv_planner.decomposition import decompose_region

    return decompose_region


# --------------------------------------------------------------------------- swept fraction


def reachable_area(mission: Mission, width: float, safety: float | None = None):
    """The cleanable area the cleaning width can reach without breaking the safety distance.

    = cleanable ∩ ((cleanable ⊖ s) ⊕ w/2), keeping the parts of cleanable ⊖ s that free water
    (eroded by s) connects to home. Round (exact) morphology, m^2 geometry in map.
    """
    s = mission.safety_distance if safety is None else safety
    key = ("reachable", round(width, 9), round(s, 9))
    cached = mission.extra.get(key)
    if cached is not None:
        return cached
    eroded = polygons_of(mission.cleanable.buffer(-s, quad_segs=SWEPT_QUAD_SEGS))
    space_geom = polygons_of(mission.free_water.buffer(-s, quad_segs=SWEPT_QUAD_SEGS))
    home = Point(mission.home)
    if space_geom:
        home_comp = min(range(len(space_geom)), key=lambda k: space_geom[k].distance(home))
        comp = space_geom[home_comp].buffer(1e-6)
        eroded = [p for p in eroded if comp.covers(p.representative_point())]
    if not eroded:
        region = Polygon()
    else:
        grown = shapely.union_all(eroded).buffer(0.5 * width, quad_segs=SWEPT_QUAD_SEGS)
        region = grown.intersection(mission.cleanable)
    mission.extra[key] = region
    return region


def swept_fraction(
    mission: Mission,
    track_xy: np.ndarray,
    width: float | None = None,
    safety_distance: float | None = None,
) -> float:
    """Fraction of the reachable cleanable area that a track sweeps (0..1).

    The swept area is the track (N, 2) m in map, buffered by w/2 (``width`` = w, default the
    mission's lane spacing); it is counted inside :func:`reachable_area`, and divided by that
    area. Works for a planned path and for a driven track alike. Returns 1.0 when there is no
    reachable cleanable area (nothing left to sweep).
    """
    w = mission.lane_spacing if width is None else float(width)
    if not (math.isfinite(w) and w > 0):
        raise ValueError(f"width must be a finite number > 0, got {width!r}")
    region = reachable_area(mission, w, safety_distance)
    if region.is_empty or region.area <= 0.0:
        return 1.0
    track = np.asarray(track_xy, dtype=float).reshape(-1, 2)
    track = track[np.all(np.isfinite(track), axis=1)]
    if len(track) == 0:
        return 0.0
    return float(min(1.0, overlap_area(swept_area(track, 0.5 * w), region) / region.area))


def swept_area(track_xy: np.ndarray, radius: float):
    """The area (shapely) within ``radius`` m of a track (N, 2) m: its buffer.

    Buffered in chunks of ``SWEPT_CHUNK`` points and united, which is the same area (the
    buffer of a union is the union of the buffers; chunks share their end points). One buffer
    of a whole driven track is not: GEOS nodes every offset segment against every other, and a
    boat holding station for 20 min retraces a few cm 24,000 times (17 s of CPU for 24,000
    points, minutes and GB for 41,000). Repeated points are dropped first.
    """
    track = np.asarray(track_xy, dtype=float).reshape(-1, 2)
    if len(track) > 1:
        keep = np.ones(len(track), bool)
        keep[1:] = np.any(np.diff(track, axis=0) != 0.0, axis=1)
        track = track[keep]
    if len(track) == 1:
        return Point(track[0]).buffer(radius, quad_segs=SWEPT_QUAD_SEGS)
    step = SWEPT_CHUNK - 1
    pieces = [
        LineString(track[k : k + SWEPT_CHUNK]).buffer(radius, quad_segs=SWEPT_QUAD_SEGS)
        for k in range(0, len(track) - 1, step)
    ]
    return pieces[0] if len(pieces) == 1 else shapely.union_all(pieces)


def overlap_area(a, b) -> float:
    """Area (m^2) of a ∩ b; on a GEOS robustness failure, again after make_valid, then on a
    1 um precision grid."""
    try:
        return float(a.intersection(b).area)
    except shapely.errors.GEOSException:
        pass
    a, b = shapely.make_valid(a), shapely.make_valid(b)
    try:
        return float(a.intersection(b).area)
    except shapely.errors.GEOSException:
        grid = 1e-6
        return float(
            shapely.set_precision(a, grid).intersection(shapely.set_precision(b, grid)).area
        )


# --------------------------------------------------------------------------- planning stages


class _PathBuilder:
    def __init__(self) -> None:
        self.points: list[np.ndarray] = []
        self.segments: list[Segment] = []

    def add(self, kind: str, cell_id: int, pts: np.ndarray) -> None:
        pts = np.asarray(pts, dtype=float).reshape(-1, 2)
        if len(pts) == 0:
            return
        if self.points and np.hypot(*(pts[0] - self.points[-1])) <= JOIN_TOLERANCE:
            pts = pts[1:]
        if self.points:
            start = len(self.points) - 1
            if len(pts) == 0:
                return
        else:
            start = 0
        self.points.extend(pts)
        end = len(self.points) - 1
        if end == start:
            return
        seg = np.asarray(self.points[start : end + 1])
        length = float(np.hypot(*np.diff(seg, axis=0).T).sum())
        if kind == "transit" and length <= JOIN_TOLERANCE:
            return
        self.segments.append(Segment(kind, cell_id, start, end, length))


@dataclass(frozen=True, eq=False)
class _Request:
    """Stage 1's output: the mission with the safety distance used, lane spacing w (m), home
    and start (m, map)."""

    mission: Mission
    width: float
    safety: float
    home: np.ndarray
    start: np.ndarray


@dataclass(eq=False)
class _Space:
    """Stage 2's output: free space, anchors of start and home in it, the lane-region pieces
    free water connects to home, and their decomposition outlines."""

    space: FreeSpace
    start_anchor: np.ndarray
    home_anchor: np.ndarray
    pieces: list[Polygon]
    outlines: list[Polygon]
    exposed: object
    reach: object


def validate_request(
    mission: Mission,
    lane_spacing: float | None,
    start_xy: np.ndarray | None,
    safety_distance: float | None,
) -> _Request:
    """Stage 1, validate: lane spacing, safety distance, start, and the size of the job.

    Refused (PlanningError, one line) before any geometry work: a spacing under
    ``MIN_LANE_SPACING``, or one that needs more than ``MAX_LANE_METRES`` of lanes (cleanable
    area / w) or ``MAX_LANES`` lanes (the cleanable pieces' widths / w)."""
    w = mission.lane_spacing if lane_spacing is None or lane_spacing <= 0 else float(lane_spacing)
    if not math.isfinite(w):
        raise PlanningError(f"lane spacing must be finite, got {lane_spacing}")
    if w < MIN_LANE_SPACING:
        raise PlanningError(f"lane spacing {w:g} m is under the minimum {MIN_LANE_SPACING} m")
    s = mission.safety_distance if safety_distance is None else float(safety_distance)
    if not (math.isfinite(s) and s >= 0):
        raise PlanningError(f"safety distance must be a finite number >= 0, got {safety_distance}")
    area = float(mission.cleanable.area)
    if area / w > MAX_LANE_METRES:
        raise PlanningError(
            f"lane spacing {w:g} m needs {area / w / 1000:.0f} km of lanes "
            f"(cleanable {area:.0f} m^2), over the budget of {MAX_LANE_METRES / 1000:.0f} km"
        )
    lanes = sum(
        min(b[2] - b[0], b[3] - b[1]) / w
        for b in (p.bounds for p in polygons_of(mission.cleanable))
    )
    if lanes > MAX_LANES:
        raise PlanningError(
            f"lane spacing {w:g} m needs about {lanes:.0f} lanes, over the budget of {MAX_LANES}"
        )
    mission = dataclasses.replace(mission, safety_distance=s, extra={})
    home = np.asarray(mission.home, dtype=float)
    start = home if start_xy is None else np.asarray(start_xy, dtype=float).reshape(2)
    if not np.all(np.isfinite(start)):
        raise PlanningError("start position must be finite")
    if start_xy is not None and not mission.free_water.covers(Point(start)):
        raise PlanningError(
            f"start ({start[0]:.1f}, {start[1]:.1f}) m is not in free water (land or dead zone)"
        )
    return _Request(mission, w, s, home, start)


def decomposition_outline(piece: Polygon, width: float, inner) -> Polygon:
    """The outline a piece is decomposed on: its part in ``inner`` (the free space eroded by
    a further ``OUTLINE_TOLERANCE`` x w), simplified within as much (Douglas-Peucker), so
    that lanes on it keep the safety distance; coverage and clearance are measured on the
    original."""
    tol = OUTLINE_TOLERANCE * width
    simple = piece.intersection(inner).simplify(tol)
    parts = [p for p in polygons_of(simple) if p.area > MIN_PIECE_AREA]
    if not parts:
        return piece
    return shapely.geometry.polygon.orient(max(parts, key=lambda p: p.area), 1.0)


def free_space_stage(req: _Request) -> tuple[_Space, list[Polygon]]:
    """Stage 2, free space: the eroded free water, the lane-region pieces (those free water
    connects to home, and the others), the band the width must sweep beyond them, and the
    reachable area coverage is measured on."""
    space = free_space(req.mission, req.safety)
    home_anchor, home_comp = anchor_point(space, req.home)
    start_anchor, start_comp = anchor_point(space, req.start)
    if start_comp != home_comp:
        raise PlanningError("start and home are not connected through free water")
    reachable, unreachable = [], []
    for piece in lane_region_pieces(req.mission, space):
        comp = space.component(np.asarray(piece.representative_point().coords[0]))
        (reachable if comp == home_comp else unreachable).append(piece)
    lane_geom = shapely.union_all(reachable) if reachable else Polygon()
    reach = reachable_area(req.mission, req.width)
    exposed = reach.difference(lane_geom)
    exposed = Polygon() if exposed.area < MIN_PIECE_AREA else exposed
    shapely.prepare(exposed)
    tol = OUTLINE_TOLERANCE * req.width
    inner = _erode(req.mission.free_water, req.safety + EROSION_MARGIN + tol)
    outlines = [decomposition_outline(p, req.width, inner) for p in reachable]
    out = _Space(space, start_anchor, home_anchor, reachable, outlines, exposed, reach)
    return out, unreachable


def near_area(req: _Request, sp: _Space, region_id: int) -> NearArea:
    """What piece ``region_id``'s candidates are judged on (``usv_planner.near``): the
    reachable and the cleanable area within w of it, less the other lane-region pieces (their
    own candidates sweep them: counting them here would ask one piece's lanes to sweep its
    neighbour's, and pass over the fewest-turn covering where a net or a neck splits a
    target)."""
    piece = sp.pieces[region_id]
    zone = piece.buffer(req.width, quad_segs=2)
    others = [p for k, p in enumerate(sp.pieces) if k != region_id and p.intersects(zone)]
    if others:
        zone = zone.difference(shapely.union_all(others))
    return NearArea(sp.reach.intersection(zone), req.mission.cleanable.intersection(zone))


def candidates_stage(
    req: _Request, sp: _Space, decompose: Callable, portfolio: bool
) -> list[list[Candidate]]:
    """Stage 3, candidates per piece: the safe survey grid always, the decompositions where
    the outline is small enough (``candidates`` module doc). ``portfolio=False`` is the
    baselines' hook (``baselines.bcd_plan``): ``decompose`` alone, on any outline."""
    out = []
    for region_id, (piece, outline) in enumerate(zip(sp.pieces, sp.outlines, strict=True)):
        near = near_area(req, sp, region_id)
        cands = []
        if portfolio:
            cands = grid_candidates(region_id, outline, req.width, sp.space, near, piece)
        small = len(shapely.get_coordinates(outline)) <= DECOMPOSE_MAX_VERTICES
        if small or not portfolio:
            cands += decomposition_candidates(
                region_id, outline, req.width, sp.exposed, near, decompose, portfolio, cands
            )
        if portfolio:
            cands = with_spurs(cands, piece, near, req.width, sp.space)
        out.append(cands)
    return out


def choice_stage(per_piece: list[list[Candidate]]) -> tuple[list[CellWork], dict]:
    """Stage 4, choice: per piece the candidate of the one objective (``candidates.choose``);
    the cells of all winners, and how many pieces each kind of candidate won."""
    cells: list[CellWork] = []
    won = {"grid": 0, "msa": 0, "sweep": 0, "bcd": 0, "cells": 0}
    for cands in per_piece:
        if not cands:
            continue
        best = choose(cands)
        won[best.name] = won.get(best.name, 0) + 1
        cells.extend(best.cells)
    return cells, won


@dataclass(eq=False)
class _TourResult:
    tour: object
    transits: object
    entry_idx: np.ndarray
    exit_idx: np.ndarray
    start_node: int
    home_node: int


def _route_headings(cells: list[CellWork]) -> tuple[np.ndarray, np.ndarray]:
    """Unit headings (n, 4, 2) each cell's route starts and ends with, per entry corner."""
    n = len(cells)
    start, end = np.zeros((n, len(CORNERS), 2)), np.zeros((n, len(CORNERS), 2))
    for i, cw in enumerate(cells):
        for c, route in enumerate(cw.routes):
            d = np.diff(route.points, axis=0)
            d = d[np.hypot(d[:, 0], d[:, 1]) > 1e-9]
            if len(d):
                start[i, c] = d[0] / np.hypot(*d[0])
                end[i, c] = d[-1] / np.hypot(*d[-1])
    return start, end


def _junction_reversals(cells, transits, entry_idx, exit_idx, s_t: int, h_t: int, width: float):
    """Whether each transit of the tour's cost arrays (start -> entry, exit -> entry,
    exit -> home) reverses the heading (``turns.junction_reverses``): (n, 4), (n, 4, n, 4),
    (n, 4) arrays of 0 / 1."""
    first, last = transits.end_legs()
    length = transits.distance
    head_in, head_out = _route_headings(cells)
    none = np.zeros(2)
    e, x = entry_idx, exit_idx
    at_start = junction_reverses(none, first[s_t][e], last[s_t][e], length[s_t][e], head_in, width)
    xe = (x[:, :, None, None], e[None, None, :, :])
    between = junction_reverses(
        head_out[:, :, None, None], first[xe], last[xe], length[xe], head_in[None, None], width
    )
    home = junction_reverses(head_out, first[x, h_t], last[x, h_t], length[x, h_t], none, width)
    return at_start.astype(float), between.astype(float), home.astype(float)


def tour_stage(
    req: _Request, sp: _Space, cells: list[CellWork], exact_max: int
) -> list[_TourResult]:
    """Stage 5, tour: shortest transits between start, home and every cell's entry and exit,
    and the order and entries of the cells (``tour.solve_tour``), once per
    ``TOUR_REVERSAL_COSTS`` (``fewest_turns`` keeps the one with the fewest turns)."""
    n = len(cells)
    pts = [sp.start_anchor, sp.home_anchor]
    for cw in cells:
        for r in cw.routes:
            pts.extend([r.entry, r.exit])
    pts_a = np.asarray(pts)
    # corners shared by two routes (one's exit is another's entry) become one graph node
    _, first, inverse = np.unique(
        np.round(pts_a, 7), axis=0, return_index=True, return_inverse=True
    )
    inverse = inverse.ravel()
    transits = sp.space.shortest_paths(pts_a[first])
    dist = transits.distance
    entry_idx = np.array([[inverse[2 + 8 * i + 2 * c] for c in CORNERS] for i in range(n)], int)
    exit_idx = np.array([[inverse[3 + 8 * i + 2 * c] for c in CORNERS] for i in range(n)], int)
    entry_idx = entry_idx.reshape(n, len(CORNERS))
    exit_idx = exit_idx.reshape(n, len(CORNERS))
    s_t, h_t = int(inverse[0]), int(inverse[1])
    tour = None
    if n:
        cover = np.array([[r.length for r in cw.routes] for cw in cells]).reshape(n, len(CORNERS))
        start_cost = dist[s_t][entry_idx] + cover
        step = dist[exit_idx[:, :, None, None], entry_idx[None, None, :, :]] + cover[None, None]
        for i in range(n):
            step[i, :, i, :] = np.inf
        finish = dist[exit_idx, h_t]
        if not np.all(np.isfinite(start_cost)) or not np.all(np.isfinite(finish)):
            raise PlanningError("a cell corner cannot be reached through free water")
        rev = _junction_reversals(cells, transits, entry_idx, exit_idx, s_t, h_t, req.width)
        tours = []
        for cost in TOUR_REVERSAL_COSTS:
            if tours and tour_cost(*rev, tours[0].order, tours[0].corners) == 0:
                break  # the uncharged tour reverses at no junction: charges cannot change it
            penalty = cost * req.width
            t = solve_tour(
                start_cost + penalty * rev[0],
                step + penalty * rev[1],
                finish + penalty * rev[2],
                exact_max,
            )
            length = tour_cost(start_cost, step, finish, t.order, t.corners)
            tours.append(dataclasses.replace(t, cost=length))  # metres, without penalties
        return [_TourResult(t, transits, entry_idx, exit_idx, s_t, h_t) for t in tours]
    return [_TourResult(tour, transits, entry_idx, exit_idx, s_t, h_t)]


def fewest_turns(req: _Request, sp: _Space, cells: list[CellWork], tours: list[_TourResult]):
    """Of the tour stage's tours, the one whose path has the fewest turns (as the yardstick
    counts them), then the shortest: (tour, ``path_stage``'s output)."""
    best = None
    for tr in tours:
        out = path_stage(req, sp, cells, tr)
        length = float(np.hypot(*np.diff(out[0], axis=0).T).sum())
        key = (count_reversals(out[0], req.width), length)
        if best is None or key < best[0]:
            best = (key, tr, out)
    return best[1], best[2]


def path_stage(
    req: _Request, sp: _Space, cells: list[CellWork], tr: _TourResult
) -> tuple[np.ndarray, list[Segment], list[PlannedCell]]:
    """Stage 6, path: start -> transit -> each cell's route -> ... -> home, as one polyline
    with its lane / turn / transit segments. Always at least two positions."""
    builder = _PathBuilder()
    if np.hypot(*(req.start - sp.start_anchor)) > JOIN_TOLERANCE:
        builder.add("transit", -1, np.array([req.start, sp.start_anchor]))
    current = tr.start_node
    planned: list[PlannedCell] = []
    if tr.tour is not None:
        for visit, (i, c) in enumerate(zip(tr.tour.order, tr.tour.corners, strict=True)):
            route = cells[i].routes[c]
            builder.add("transit", -1, tr.transits.path(current, tr.entry_idx[i, c]))
            for kind, a, b in route.pieces:
                builder.add(kind, visit if kind != "transit" else -1, route.points[a : b + 1])
            current = tr.exit_idx[i, c]
            cw = cells[i]
            planned.append(
                PlannedCell(
                    id=visit,
                    region_id=cw.region_id,
                    polygon=cw.polygon,
                    sweep_angle=cw.sweep_angle,
                    altitude=cw.altitude,
                    lane_count=route.lane_count,
                    visit_order=visit,
                    entry_corner=c,
                )
            )
    builder.add("transit", -1, tr.transits.path(current, tr.home_node))
    if np.hypot(*(req.home - sp.home_anchor)) > JOIN_TOLERANCE:
        builder.add("transit", -1, np.array([sp.home_anchor, req.home]))
    points = builder.points or [req.start]
    if len(points) < 2:
        # nothing to sweep and home = start: a path that stays put, still a valid LineString
        points = [points[0], req.home]
    path, segments = without_hairpins(np.asarray(points), builder.segments, sp.space)
    return path, segments, planned


def without_hairpins(
    path: np.ndarray, segments: list[Segment], space: FreeSpace
) -> tuple[np.ndarray, list[Segment]]:
    """The path with its hairpins mended (``hairpins.mend_hairpins``: no leg shorter than the
    vehicle's ``min_reversal_leg`` at a heading reversal; chords only in free space), and its
    segments moved onto the points that stay (a segment left without length goes)."""
    keep = mend_hairpins(path, space.visible)
    if keep.all():
        return path, segments
    kept = path[keep]
    out = []
    for sg in segments:
        start, end = reindex(keep, sg.start), reindex(keep, sg.end)
        if end > start:
            length = float(np.hypot(*np.diff(kept[start : end + 1], axis=0).T).sum())
            out.append(dataclasses.replace(sg, start=start, end=end, length=length))
    return kept, out


def statistics_stage(
    req: _Request,
    path: np.ndarray,
    segments: list[Segment],
    planned: list[PlannedCell],
    tr: _TourResult,
    pieces: int,
    won: dict,
    unreachable: list[str],
    cpu_s: float,
) -> dict:
    """Stage 7, statistics: ``plan.json``'s figures. ``turns`` counts the path's heading
    reversals as the yardstick does (``turns.count_reversals``); ``cell_turns`` the
    lane-to-lane turns inside cells."""
    length = {
        k: sum(sg.length for sg in segments if sg.kind == k) for k in ("lane", "turn", "transit")
    }
    mission = req.mission
    obstacles = mission.obstacles
    home_clear = min(
        mission.water.boundary.distance(Point(req.home)),
        obstacles.distance(Point(req.home)) if not obstacles.is_empty else math.inf,
    )
    tour = tr.tour
    return {
        "turns": count_reversals(path, req.width),
        "cell_turns": sum(1 for sg in segments if sg.kind == "turn"),
        "length_m": float(sum(length.values())),
        "lane_length_m": float(length["lane"]),
        "turn_length_m": float(length["turn"]),
        "transit_length_m": float(length["transit"]),
        "cells": len(planned),
        "lanes": int(sum(c.lane_count for c in planned)),
        "regions": pieces,
        "decomposition": won,
        "swept_fraction": swept_fraction(mission, path, req.width),
        "cpu_s": time.process_time() - cpu_s,
        "tour_cost_m": float(tour.cost) if tour else 0.0,
        "tour_exact": bool(tour.exact) if tour else True,
        "lane_spacing_m": req.width,
        "safety_distance_m": req.safety,
        "home_clearance_m": float(home_clear),
        "unreachable_targets": list(unreachable),
    }


def plan_mission(
    mission: Mission,
    lane_spacing: float | None = None,
    start_xy: np.ndarray | None = None,
    safety_distance: float | None = None,
    *,
    exact_max_cells: int = EXACT_MAX_CELLS,
    decompose: Callable | None = None,
    portfolio: bool = True,
    weather: Weather | None = None,
) -> Plan:
    """Plan a minimum-turn coverage path for ``mission`` (see module doc for the stages).

    lane_spacing : m; None or <= 0 takes the mission's. start_xy : (2,) m in map, default home.
    safety_distance : m; None takes the mission's. ``decompose(region, lane_spacing)`` returns
    cells with ``polygon``, ``sweep_angle``, ``altitude`` (default: usv_planner.decomposition).
    ``portfolio``: the survey grid, ``decompose`` and the sweep and single-grid decompositions
    (default); False: ``decompose`` alone (the baselines). ``weather``
    (usv_common.energy.Weather, default calm): the wind and current the energy estimate (stats
    ``energy_wh``, ``duration_s``: usv_planner.energy) assumes. Raises PlanningError on a request
    that cannot be planned.
    """
    t0 = time.process_time()
    req = validate_request(mission, lane_spacing, start_xy, safety_distance)
    sp, cut_off = free_space_stage(req)
    per_piece = candidates_stage(req, sp, decompose or _default_decompose(), portfolio)
    cells, won = choice_stage(per_piece)
    tours = tour_stage(req, sp, cells, exact_max_cells)
    tr, (path, segments, planned) = fewest_turns(req, sp, cells, tours)
    unreachable = unreachable_targets(req.mission, sp.pieces)
    stats = statistics_stage(req, path, segments, planned, tr, len(sp.pieces), won, unreachable, t0)
    plan = Plan(
        mission=req.mission,
        lane_spacing=req.width,
        path=path,
        segments=segments,
        cells=planned,
        stats=stats,
        unreachable_targets=tuple(unreachable),
        lane_region=MultiPolygon(sp.pieces) if sp.pieces else Polygon(),
    )
    stats.update(energy_stats(plan, weather or Weather()))
    return plan


def unreachable_targets(mission: Mission, reachable: list[Polygon]) -> list[str]:
    """Targets of which nothing can be cleaned: no cleanable area (a dead zone covers it),
    none the safety distance leaves for lanes, or none free water connects to home."""
    names = []
    reach = shapely.union_all(reachable) if reachable else Polygon()
    for name, target in zip(mission.target_names, mission.targets, strict=True):
        if reach.is_empty or target.intersection(reach).area <= MIN_PIECE_AREA:
            names.append(name)
    return names


def plan_mission_file(
    path: str | os.PathLike,
    lane_spacing: float | None = None,
    start_xy: np.ndarray | None = None,
    safety_distance: float | None = None,
    **kwargs,
) -> Plan:
    """``load_mission`` then ``plan_mission``; raises MissionError or PlanningError."""
    mission = load_mission(path)
    return plan_mission(mission, lane_spacing, start_xy, safety_distance, **kwargs)


__all__ = [
    "MissionError",
    "Plan",
    "PlannedCell",
    "PlanningError",
    "Segment",
    "plan_mission",
    "plan_mission_file",
    "reachable_area",
    "swept_fraction",
]
