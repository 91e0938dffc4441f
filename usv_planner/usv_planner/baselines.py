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
from shapely.geometry import Polygon

from usv_planner.api import (
    Plan,
    anchor_point,
    free_space,
    lane_region_pieces,
    plan_mission,
    swept_fraction,
)
from usv_planner.lanes import NotMonotoneError, sweep_lanes
from usv_planner.mission import Mission
from usv_planner.sweep_cells import (
    best_single_angle,
    boustrophedon_cells,
    candidate_angles,
    rotate_map,
    survey_lines,
)


@dataclass(frozen=True)
class BaselineCell:
    polygon: Polygon
    sweep_angle: float
    altitude: float


def survey_plan(mission: Mission, lane_spacing: float | None = None) -> dict:
    """Baseline (a); returns the plan statistics (same keys as the main planner's)."""
    t0 = time.process_time()
    w = mission.lane_spacing if lane_spacing is None else float(lane_spacing)
    s = mission.safety_distance
    space = free_space(mission, s)
    home, _ = anchor_point(space, mission.home)
    pieces = lane_region_pieces(mission, space)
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
        if i > 0:
            turns += 1  # every lane-to-lane connection, as in the main planner
        if i > 0 and piece_of[i] == piece_of[i - 1]:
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


def _per_cell_angle(cell: Polygon, fallback: float) -> BaselineCell:
    best = None
    for angle in candidate_angles(cell)[::1]:
        local = rotate_map(cell, -float(angle))
        alt = local.bounds[3] - local.bounds[1]
        if best is not None and alt >= best[0]:
            continue
        try:
            sweep_lanes(cell, float(angle), max(alt, 1e-3) / 8)
        except NotMonotoneError:
            continue
        best = (alt, float(angle))
    if best is None:
        local = rotate_map(cell, -fallback)
        best = (local.bounds[3] - local.bounds[1], fallback)
    return BaselineCell(cell, best[1] % math.pi, best[0])


def bcd_plan(mission: Mission, lane_spacing: float | None = None) -> Plan:
    """Baseline (b): boustrophedon decomposition, per-cell best angle, the main tour."""
    w = mission.lane_spacing if lane_spacing is None else float(lane_spacing)

    def decompose(region: Polygon, spacing: float) -> list[BaselineCell]:
        angle = best_single_angle(region, spacing)
        return [_per_cell_angle(c, angle) for c in boustrophedon_cells(region, angle)]

    return plan_mission(mission, w, decompose=decompose, portfolio=False)
