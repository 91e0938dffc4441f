"""Two baseline coverage planners the benchmark compares against (map frame, metres).

(a) ``survey_plan``: what ground-station survey tools do. Each connected piece of the lane
    region is swept at its single best angle (fewest lane segments over 1-degree steps and
    every edge direction): parallel lines at spacing <= w, clipped to the piece (a line may
    give several segments), visited line by line in boustrophedon order; consecutive
    segments are joined by shortest free-water paths, each join a turn. Pieces are visited
    nearest-first.
(b) ``bcd_plan``: boustrophedon cell decomposition (Choset): each piece is split at the
    critical vertices of a sweep at the piece's best single angle into cells monotone for it;
    each cell then takes its best angle (minimum altitude among its edge directions for which
    the cell stays monotone). The cells go through the same lanes and tour as the main planner,
    so the comparison isolates the decomposition.

Both use the main planner's lane region (cleanable ∩ free water eroded by the safety distance)
and turn counting (lane-to-lane connections), so their figures compare like for like.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import shapely
import shapely.affinity
from shapely.geometry import LineString, Polygon
from shapely.geometry.polygon import orient

from usv_planner.api import (
    Plan,
    _anchor,
    _lane_region,
    free_space,
    plan_mission,
    polygons_of,
    swept_fraction,
)
from usv_planner.lanes import NotMonotoneError, lane_count, sweep_lanes
from usv_planner.mission import Mission


@dataclass(frozen=True)
class BaselineCell:
    polygon: Polygon
    sweep_angle: float
    altitude: float


def _rotate(geom, angle: float):
    return shapely.affinity.rotate(geom, angle, origin=(0, 0), use_radians=True)


def _candidate_angles(poly: Polygon) -> np.ndarray:
    rings = [np.asarray(r.coords) for r in [poly.exterior, *poly.interiors]]
    edges = np.concatenate([np.diff(r, axis=0) for r in rings])
    edges = edges[np.hypot(edges[:, 0], edges[:, 1]) > 1e-6]
    edge_angles = np.arctan2(edges[:, 1], edges[:, 0]) % math.pi
    return np.unique(np.round(np.concatenate([edge_angles, np.radians(np.arange(180))]), 9))


def survey_lines(poly: Polygon, angle: float, spacing: float) -> list[list[np.ndarray]]:
    """Lane segments of lines at ``angle`` over ``poly``: per line (bottom to top), the
    segments in the line's sweep-frame x order, each (2, 2) in the sweep frame."""
    local = _rotate(poly, -angle)
    minx, ymin, maxx, ymax = local.bounds
    n = lane_count(ymax - ymin - 2e-3, spacing)
    ys = np.array([0.5 * (ymin + ymax)]) if n == 1 else np.linspace(ymin + 1e-3, ymax - 1e-3, n)
    lines = shapely.linestrings(
        np.stack(
            [
                np.column_stack([np.full(n, minx - 1), ys]),
                np.column_stack([np.full(n, maxx + 1), ys]),
            ],
            1,
        )
    )
    out = []
    for y, cut in zip(ys, shapely.intersection(lines, local), strict=True):
        segs = [
            g for g in getattr(cut, "geoms", [cut]) if isinstance(g, LineString) and g.length > 1e-6
        ]
        xs = sorted(
            (np.asarray(g.coords)[:, 0].min(), np.asarray(g.coords)[:, 0].max()) for g in segs
        )
        out.append([np.array([[a, y], [b, y]]) for a, b in xs])
    return out


def best_single_angle(poly: Polygon, spacing: float) -> float:
    """The angle (rad, [0, pi)) with the fewest lane segments, then the least lane length."""
    best = None
    for angle in _candidate_angles(poly):
        lines = survey_lines(poly, float(angle), spacing)
        count = sum(len(segs) for segs in lines)
        key = (count, -float(angle))
        if best is None or key < best[0]:
            best = (key, float(angle))
    return best[1]


def survey_plan(mission: Mission, lane_spacing: float | None = None) -> dict:
    """Baseline (a); returns the plan statistics (same keys as the main planner's)."""
    t0 = time.process_time()
    w = mission.lane_spacing if lane_spacing is None else float(lane_spacing)
    s = mission.safety_distance
    space = free_space(mission, s)
    home, _ = _anchor(space, mission.home)
    pieces = _lane_region(mission, space)
    home_comp = space.component(home)
    pieces = [
        p
        for p in pieces
        if space.component(np.asarray(p.representative_point().coords[0])) == home_comp
    ]
    runs = []  # per piece: list of lane segments in visiting order (map frame)
    for piece in pieces:
        angle = best_single_angle(piece, w)
        rot = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
        seq, forward = [], True
        for segs in survey_lines(piece, angle, w):
            ordered = segs if forward else [seg[::-1] for seg in segs[::-1]]
            seq.extend(seg @ rot.T for seg in ordered)
            forward = not forward
        runs.append(seq)
    # pieces nearest-first from home
    order, pos, left = [], home, list(range(len(runs)))
    while left:
        k = min(left, key=lambda i: np.hypot(*(runs[i][0][0] - pos)))
        order.append(k)
        left.remove(k)
        pos = runs[k][-1][-1]
    lanes = [seg for k in order for seg in runs[k]]
    pts = np.vstack([home[None], *[seg for seg in lanes], home[None]]) if lanes else home[None]
    transits = space.shortest_paths(pts)
    path = [home]
    turns = 0
    lane_len = conn_len = transit_len = 0.0
    idx = 1
    prev_piece_end = 0
    piece_of = [k for k in order for _ in runs[k]]
    for i, seg in enumerate(lanes):
        a, b = idx, idx + 1
        leg = transits.path(prev_piece_end if i == 0 else idx - 1, a)
        length = float(transits.distance[prev_piece_end if i == 0 else idx - 1, a])
        if i > 0 and piece_of[i] == piece_of[i - 1]:
            turns += 1
            conn_len += length
        else:
            transit_len += length
        path.extend(leg[1:])
        path.append(seg[1])
        lane_len += float(np.hypot(*(seg[1] - seg[0])))
        idx = b + 1
    if lanes:
        transit_len += float(transits.distance[idx - 1, len(pts) - 1])
        path.extend(transits.path(idx - 1, len(pts) - 1)[1:])
    path = np.asarray(path)
    return {
        "turns": turns,
        "length_m": lane_len + conn_len + transit_len,
        "lane_length_m": lane_len,
        "turn_length_m": conn_len,
        "transit_length_m": transit_len,
        "cells": len(pieces),
        "lanes": len(lanes),
        "swept_fraction": swept_fraction(mission, path, w),
        "cpu_s": time.process_time() - t0,
    }


def _critical_heights(local: Polygon) -> list[float]:
    """Heights of vertices where a horizontal line's cross-section splits or merges."""
    out = []
    for ring in [local.exterior, *local.interiors]:
        pts = np.asarray(ring.coords)[:-1]
        y = pts[:, 1]
        prev, nxt = np.roll(y, 1), np.roll(y, -1)
        crit = ((prev > y) & (nxt > y)) | ((prev < y) & (nxt < y))
        out.extend(y[crit])
    return sorted(set(np.round(out, 9)))


def boustrophedon_cells(poly: Polygon, angle: float) -> list[Polygon]:
    """Choset's boustrophedon decomposition of ``poly`` for lanes at ``angle`` (map frame)."""
    local = orient(_rotate(poly, -angle), 1.0)
    minx, ymin, maxx, ymax = local.bounds
    cuts = [ymin] + [h for h in _critical_heights(local) if ymin < h < ymax] + [ymax]
    slabs: list[list[Polygon]] = []
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        box = shapely.box(minx - 1, a, maxx + 1, b)
        slabs.append([p for p in polygons_of(local.intersection(box)) if p.area > 1e-9])
    # merge pieces of consecutive slabs that meet one-to-one (no split or merge event there)
    cells: list[Polygon] = []
    open_cells: list[tuple[Polygon, Polygon]] = []  # (growing cell, its top slab piece)
    for slab in slabs:
        new_open = []
        below = [top for _, top in open_cells]
        for piece in slab:
            touch = [k for k, t in enumerate(below) if t.intersection(piece).length > 1e-6]
            if len(touch) == 1:
                k = touch[0]
                ups = [q for q in slab if below[k].intersection(q).length > 1e-6]
                if len(ups) == 1:
                    cell = shapely.union_all([open_cells[k][0], piece])
                    new_open.append((cell, piece))
                    below[k] = Polygon()
                    continue
            new_open.append((piece, piece))
        for k, (cell, _) in enumerate(open_cells):
            if not below[k].is_empty:
                cells.append(cell)
        open_cells = new_open
    cells.extend(cell for cell, _ in open_cells)
    out = []
    for c in cells:
        for p in polygons_of(c):
            out.append(orient(_rotate(p.simplify(1e-9), angle), 1.0))
    return out


def _per_cell_angle(cell: Polygon, fallback: float) -> BaselineCell:
    best = None
    for angle in _candidate_angles(cell)[::1]:
        local = _rotate(cell, -float(angle))
        alt = local.bounds[3] - local.bounds[1]
        if best is not None and alt >= best[0]:
            continue
        try:
            sweep_lanes(cell, float(angle), max(alt, 1e-3) / 8)
        except NotMonotoneError:
            continue
        best = (alt, float(angle))
    if best is None:
        local = _rotate(cell, -fallback)
        best = (local.bounds[3] - local.bounds[1], fallback)
    return BaselineCell(cell, best[1] % math.pi, best[0])


def bcd_plan(mission: Mission, lane_spacing: float | None = None) -> Plan:
    """Baseline (b): boustrophedon decomposition, per-cell best angle, the main tour."""
    w = mission.lane_spacing if lane_spacing is None else float(lane_spacing)

    def decompose(region: Polygon, spacing: float) -> list[BaselineCell]:
        angle = best_single_angle(region, spacing)
        return [_per_cell_angle(c, angle) for c in boustrophedon_cells(region, angle)]

    return plan_mission(mission, w, decompose=decompose)
