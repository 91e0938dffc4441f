"""The coverage planner's front door: mission -> :class:`Plan` (path, segments, cells, stats).

Pipeline (all in the ``map`` frame, metres):

1. Free space F = (water − dead zones) eroded by the safety distance s carries the transits;
   the lane region L = cleanable ∩ F: the boat's centre may go anywhere in L, so lanes live in
   L and the cleaning width sweeps w/2 beyond it, which covers the "reachable" area of
   :func:`swept_fraction` (lanes end on the boundary of L). The erosion uses mitred joins (a
   conservative polygonal offset: no arc vertices, so no spurious reflex vertices for the
   decomposition) enlarged by ``EROSION_MARGIN`` so rounding never brings the path closer
   than s.
2. Each connected piece of L that free water connects to home is decomposed into cells
   (``usv_planner.decomposition.decompose_region``: Keil's minimal convex decomposition, then MSA
   merging; each cell has its minimum-altitude sweep angle), and also by
   ``sweep_cells.sweep_decomposition`` (boustrophedon cells of a single-angle sweep, merged
   while monotone, and unmerged; they share lanes across holes, which Keil's diagonals cannot)
   and ``sweep_cells.grid_decompositions`` (the whole piece at one angle on one line grid,
   split only where a lane is interrupted, for the few grids with the fewest lane segments);
   the candidate with the fewest lanes is kept (stats
   ``decomposition`` counts the pieces each won). Pieces free water cannot connect to home are
   reported as unreachable targets.
3. Each cell gets its boustrophedon route for each of its 4 entry corners (``lanes``), with
   excursions along sides oblique to the lanes (``lanes.lane_end_excursions``).
4. Transit costs are shortest paths in F (``transit``); the tour over cells x corners is solved
   by ``tour.solve_tour`` (exact DP up to ``tour.EXACT_MAX_CELLS`` cells, heuristic above).
5. The path: start -> transit -> cell routes joined by transits -> home.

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
from usv_planner.energy import energy_stats
from usv_planner.lanes import CORNERS, CellRoute, NotMonotoneError, route_from_lanes, sweep_lanes
from usv_planner.mission import Mission, MissionError, load_mission
from usv_planner.sweep_cells import (
    best_single_angle,
    grid_decompositions,
    polygons_of,
    sweep_decomposition,
)
from usv_planner.tour import EXACT_MAX_CELLS, solve_tour
from usv_planner.transit import FreeSpace

EROSION_MARGIN = 1e-3  # m added to the safety distance in the erosions (numerical headroom)
MIN_PIECE_AREA = 1e-4  # m^2: lane-region slivers below this are numerical dust
JOIN_TOLERANCE = 1e-6  # m: consecutive path pieces meeting within this share a point
SWEPT_QUAD_SEGS = 16  # arc resolution of the buffers in swept_fraction
#: A candidate decomposition other than Keil + MSA replaces it only if its routes sweep at
#: least this fraction of the piece's reachable area (margin over the 0.99 mission target).
ALT_MIN_COVERAGE = 0.993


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
    """Conservative (mitred) erosion; the mitre limit keeps sharp spikes bevelled far out."""
    if geom.is_empty:
        return Polygon()
    return geom.buffer(-distance, join_style="mitre", mitre_limit=10.0)


def _lane_region(mission: Mission, space: FreeSpace) -> list[Polygon]:
    """Cleanable area ∩ eroded free space: the safety distance applies to land, islands and
    dead zones only; where a target borders open water the lanes run to its edge, so the gaps
    between lane ends fall outside the cleanable area instead of inside it."""
    clip = mission.cleanable.intersection(space.geometry)
    pieces = polygons_of(clip)
    return [shapely.geometry.polygon.orient(p, 1.0) for p in pieces if p.area > MIN_PIECE_AREA]


def free_space(mission: Mission, safety: float) -> FreeSpace:
    """Free water eroded by the safety distance (plus margin), ready for shortest paths."""
    return FreeSpace(_erode(mission.free_water, safety + EROSION_MARGIN))


def _anchor(space: FreeSpace, xy: np.ndarray) -> tuple[np.ndarray, int]:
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


def _monotone_pieces(polygon: Polygon, sweep_angle: float) -> list[Polygon]:
    """Fallback for a cell that is not sweep-monotone: slabs between its vertices' sweep-frame
    heights (trapezoids, convex, so every lane crosses each in one segment)."""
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
    if len(track) == 1:
        swept = Point(track[0]).buffer(0.5 * w, quad_segs=SWEPT_QUAD_SEGS)
    else:
        swept = LineString(track).buffer(0.5 * w, quad_segs=SWEPT_QUAD_SEGS)
    return float(min(1.0, overlap_area(swept, region) / region.area))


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


# --------------------------------------------------------------------------- planning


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


@dataclass
class _CellWork:
    region_id: int
    polygon: Polygon
    sweep_angle: float
    altitude: float
    routes: list[CellRoute]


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
    """Plan a minimum-turn coverage path for ``mission`` (see module doc).

    lane_spacing : m; None or <= 0 takes the mission's. start_xy : (2,) m in map, default home.
    safety_distance : m; None takes the mission's. ``decompose(region, lane_spacing)`` returns
    cells with ``polygon``, ``sweep_angle``, ``altitude`` (default: usv_planner.decomposition).
    ``portfolio``: also try ``sweep_cells.sweep_decomposition`` per piece and keep the one
    with fewer lanes. ``weather`` (usv_common.energy.Weather, default calm): the wind and
    current the energy estimate (stats ``energy_wh``, ``duration_s``: usv_planner.energy) assumes.
    Raises PlanningError on a request that cannot be planned.
    """
    t0 = time.process_time()
    w = mission.lane_spacing if lane_spacing is None or lane_spacing <= 0 else float(lane_spacing)
    if not math.isfinite(w):
        raise PlanningError(f"lane spacing must be finite, got {lane_spacing}")
    s = mission.safety_distance if safety_distance is None else float(safety_distance)
    if not (math.isfinite(s) and s >= 0):
        raise PlanningError(f"safety distance must be a finite number >= 0, got {safety_distance}")
    mission = dataclasses.replace(mission, safety_distance=s, extra={})
    decompose = decompose or _default_decompose()
    home = np.asarray(mission.home, dtype=float)
    start = home if start_xy is None else np.asarray(start_xy, dtype=float).reshape(2)
    if not np.all(np.isfinite(start)):
        raise PlanningError("start position must be finite")
    if start_xy is not None and not mission.free_water.covers(Point(start)):
        raise PlanningError(
            f"start ({start[0]:.1f}, {start[1]:.1f}) m is not in free water (land or dead zone)"
        )

    space = free_space(mission, s)
    home_anchor, home_comp = _anchor(space, home)
    start_anchor, start_comp = _anchor(space, start)
    if start_comp != home_comp:
        raise PlanningError("start and home are not connected through free water")

    # Lane region pieces, reachability, decomposition.
    pieces = _lane_region(mission, space)
    reachable, unreachable_pieces = [], []
    for piece in pieces:
        comp = space.component(np.asarray(piece.representative_point().coords[0]))
        (reachable if comp == home_comp else unreachable_pieces).append(piece)
    cells: list[_CellWork] = []
    # what the width must sweep outside the lane region: the band next to land and dead zones
    lane_geom = shapely.union_all(reachable) if reachable else Polygon()
    reach = reachable_area(mission, w)
    exposed = reach.difference(lane_geom)
    exposed = Polygon() if exposed.area < MIN_PIECE_AREA else exposed
    shapely.prepare(exposed)
    chosen = {"msa": 0, "sweep": 0, "bcd": 0, "grid": 0}
    for region_id, piece in enumerate(reachable):
        # Candidate decompositions of the piece; the one with the fewest lanes wins (ties:
        # fewer cells, then Keil + MSA).
        options = [("msa", decompose(piece, w))]
        if portfolio:
            options.extend(_alternatives(piece, w, exposed))
        best = None
        for name, cand in options:
            if cand is None:
                continue
            try:
                work = [wk for cell in cand for wk in _monotone_cells(cell, w, exposed)]
                key = (sum(len(wk[3]) for wk in work), len(work))
                if best is not None and key >= best[0]:
                    continue
                if name != "msa" and _piece_coverage(work, piece, w, reach) < ALT_MIN_COVERAGE:
                    continue  # fewer lanes, but too much left unswept near this piece's edges
            except (shapely.errors.GEOSException, ValueError):
                if name == "msa":
                    raise
                continue  # an alternative degenerate in floating point: Keil + MSA stands
            if best is None or key < best[0]:
                best = (key, name, work)
        chosen[best[1]] += 1
        for poly, angle, alt, lanes in best[2]:
            routes = [route_from_lanes(poly, angle, lanes, c, w) for c in CORNERS]
            cells.append(_CellWork(region_id, poly, angle, alt, routes))

    unreachable = _unreachable_targets(mission, reachable)
    n = len(cells)

    # Transit distances between start, home and every cell's entry/exit corners.
    pts = [start_anchor, home_anchor]
    for cw in cells:
        for r in cw.routes:
            pts.extend([r.entry, r.exit])
    pts_a = np.asarray(pts)
    # corners shared by two routes (one's exit is another's entry) become one graph node
    _, first, inverse = np.unique(
        np.round(pts_a, 7), axis=0, return_index=True, return_inverse=True
    )
    inverse = inverse.ravel()
    transits = space.shortest_paths(pts_a[first])
    dist = transits.distance

    def term(k: int) -> int:
        return int(inverse[k])

    entry_idx = np.array([[term(2 + 8 * i + 2 * c) for c in CORNERS] for i in range(n)], int)
    exit_idx = np.array([[term(3 + 8 * i + 2 * c) for c in CORNERS] for i in range(n)], int)
    cover = np.array([[r.length for r in cw.routes] for cw in cells]).reshape(n, len(CORNERS))
    s_t, h_t = term(0), term(1)
    if n:
        start_cost = dist[s_t][entry_idx] + cover
        step = dist[exit_idx[:, :, None, None], entry_idx[None, None, :, :]] + cover[None, None]
        for i in range(n):
            step[i, :, i, :] = np.inf
        finish = dist[exit_idx, h_t]
        if not np.all(np.isfinite(start_cost)) or not np.all(np.isfinite(finish)):
            raise PlanningError("a cell corner cannot be reached through free water")
        tour = solve_tour(start_cost, step, finish, exact_max_cells)
    else:
        tour = None

    # Assemble the path.
    builder = _PathBuilder()
    if np.hypot(*(start - start_anchor)) > JOIN_TOLERANCE:
        builder.add("transit", -1, np.array([start, start_anchor]))
    current = s_t
    planned: list[PlannedCell] = [None] * n  # type: ignore[list-item]
    if tour is not None:
        for visit, (i, c) in enumerate(zip(tour.order, tour.corners, strict=True)):
            route = cells[i].routes[c]
            builder.add("transit", -1, transits.path(current, entry_idx[i, c]))
            for kind, a, b in route.pieces:
                builder.add(kind, visit, route.points[a : b + 1])
            current = exit_idx[i, c]
            cw = cells[i]
            planned[visit] = PlannedCell(
                id=visit,
                region_id=cw.region_id,
                polygon=cw.polygon,
                sweep_angle=cw.sweep_angle,
                altitude=cw.altitude,
                lane_count=route.lane_count,
                visit_order=visit,
                entry_corner=c,
            )
    builder.add("transit", -1, transits.path(current, h_t))
    if np.hypot(*(home - home_anchor)) > JOIN_TOLERANCE:
        builder.add("transit", -1, np.array([home_anchor, home]))
    if not builder.points:
        builder.points.append(start)
    path = np.asarray(builder.points)
    segments = builder.segments

    length = {
        k: sum(sg.length for sg in segments if sg.kind == k) for k in ("lane", "turn", "transit")
    }
    sweep = swept_fraction(mission, path, w)
    obstacles = mission.obstacles
    land = mission.water.boundary
    home_clear = min(
        land.distance(Point(home)),
        obstacles.distance(Point(home)) if not obstacles.is_empty else math.inf,
    )
    stats = {
        # every lane-to-lane connection is a turn, inside a cell or from one cell to the next
        "turns": max(0, int(sum(c.lane_count for c in planned)) - 1),
        "cell_turns": sum(1 for sg in segments if sg.kind == "turn"),
        "length_m": float(sum(length.values())),
        "lane_length_m": float(length["lane"]),
        "turn_length_m": float(length["turn"]),
        "transit_length_m": float(length["transit"]),
        "cells": n,
        "lanes": int(sum(c.lane_count for c in planned)),
        "regions": len(reachable),
        "decomposition": chosen,
        "swept_fraction": sweep,
        "cpu_s": time.process_time() - t0,
        "tour_cost_m": float(tour.cost) if tour else 0.0,
        "tour_exact": bool(tour.exact) if tour else True,
        "lane_spacing_m": w,
        "safety_distance_m": s,
        "home_clearance_m": float(home_clear),
        "unreachable_targets": list(unreachable),
    }
    plan = Plan(
        mission=mission,
        lane_spacing=w,
        path=path,
        segments=segments,
        cells=planned,
        stats=stats,
        unreachable_targets=tuple(unreachable),
        lane_region=MultiPolygon(reachable) if reachable else Polygon(),
    )
    stats.update(energy_stats(plan, weather or Weather()))
    return plan


def _alternatives(piece: Polygon, spacing: float, exposed) -> list[tuple[str, list | None]]:
    """The portfolio's alternatives to Keil + MSA for one piece (module doc, step 2). One
    that fails on degenerate geometry (a GEOS error) is left out: Keil + MSA always stands."""
    out: list[tuple[str, list | None]] = []
    try:
        angle = best_single_angle(piece, spacing)
        out.append(("sweep", sweep_decomposition(piece, spacing, exposed, True, angle)))
        out.append(("bcd", sweep_decomposition(piece, spacing, exposed, False, angle)))
    except (shapely.errors.GEOSException, ValueError):
        pass
    try:
        out.extend(("grid", c) for c in grid_decompositions(piece, spacing, exposed=exposed))
    except (shapely.errors.GEOSException, ValueError):
        pass
    return out


def _monotone_cells(cell, spacing: float, exposed) -> list[tuple[Polygon, float, float, list]]:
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


def _piece_coverage(work, piece: Polygon, width: float, reach) -> float:
    """Fraction of the reachable area near ``piece`` that the cells' routes sweep."""
    region = reach.intersection(piece.buffer(width))
    if region.area <= 0.0:
        return 1.0
    lines = [
        LineString(route_from_lanes(poly, angle, lanes, 0, width).points)
        for poly, angle, _, lanes in work
        if sum(len(lane) for lane in lanes) > 1
    ]
    if not lines:
        return 0.0
    try:
        swept = shapely.union_all([ln.buffer(0.5 * width, quad_segs=4) for ln in lines])
        return overlap_area(swept, region) / region.area
    except shapely.errors.GEOSException:
        return 0.0  # a degenerate overlay even on the grid: judge it as not covering


def _unreachable_targets(mission: Mission, reachable: list[Polygon]) -> list[str]:
    """Targets with cleanable area of which no part can be reached from home."""
    names = []
    reach = shapely.union_all(reachable) if reachable else Polygon()
    for name, target in zip(mission.target_names, mission.targets, strict=True):
        part = target.intersection(mission.cleanable)
        if part.area <= MIN_PIECE_AREA:
            continue  # nothing to clean there (dead zones cover it)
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
