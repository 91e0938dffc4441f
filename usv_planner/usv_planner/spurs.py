"""Spurs: out-and-back excursions that sweep what a candidate's lanes leave near its piece.

Map frame, metres. A candidate covering (``candidates``) that falls short of the coverage
target misses a few pockets of the reachable area: a notch by a pier head, the crescent between
a lane end and an oblique shore. A headland lap sweeps them all but pays a reversal at every
spike of a jagged outline; a spur pays one (the yardstick's out-and-back rule) per pocket. Greedy,
largest pocket first: the spur leaves the nearest point of a cell's route, runs through free
space to the point of the lane-region piece nearest the pocket, and comes back the same way;
its tip sweeps a disc of w/2 (the buffer's round join), its legs a band of w. Every route of
the cell (each entry corner) gets the same spur, so the tour may still pick any of them.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import shapely
import shapely.ops
from shapely.geometry import LineString, Polygon

from usv_planner.lanes import CellRoute
from usv_planner.near import near_parts, swept_share
from usv_planner.turns import count_reversals

#: Pockets under this many w^2 are not worth a turn.
MIN_POCKET = 0.05
#: Spurs per candidate at most (each is about one reversal).
MAX_SPURS = 24
#: Pockets tried per candidate at most (some cannot be reached within w/2 of the piece).
MAX_POCKETS = 48
NEAREST_CELLS = 3  # cells whose routes a pocket's spur may leave from, the nearest ones
LOCAL_REACH = 3.0  # lane spacings round a pocket in which a spur's gain is counted


def _polys(geom) -> list[Polygon]:
    if geom.is_empty:
        return []
    if isinstance(geom, Polygon):
        return [geom]
    return [g for g in getattr(geom, "geoms", []) if isinstance(g, Polygon) and not g.is_empty]


def _best_tip(
    inner: Polygon, pocket: Polygon, miss, route: LineString, half: float
) -> tuple[np.ndarray, float]:
    """The spur tip that sweeps most of ``miss``: among the point of ``inner`` nearest the
    pocket and points of inner's boundary within ``half`` of it (every half/2 of arc), the
    one whose straight spur from the nearest point of ``route`` sweeps the most missed area
    (its legs a band of w, its tip a disc). Returns (tip, swept area m^2)."""
    tips = [np.asarray(shapely.ops.nearest_points(inner, pocket)[0].coords[0])]
    edge = inner.boundary.intersection(pocket.buffer(half, quad_segs=4))
    for line in getattr(edge, "geoms", [edge]):
        if isinstance(line, LineString) and line.length > 0:
            n = int(line.length / (0.5 * half)) + 1
            tips.extend(
                shapely.get_coordinates(
                    shapely.line_interpolate_point(line, np.linspace(0, line.length, n + 1))
                )
            )
    tips_a = np.asarray(tips)
    tip_pts = shapely.points(tips_a)
    feet = shapely.line_interpolate_point(route, shapely.line_locate_point(route, tip_pts))
    legs = shapely.linestrings(
        np.stack([shapely.get_coordinates(feet), tips_a], axis=1).reshape(-1, 2, 2)
    )
    bands = shapely.buffer(legs, half, quad_segs=8)
    gains = shapely.area(shapely.intersection(bands, miss))
    k = int(np.argmax(gains))
    return tips_a[k], float(gains[k])


def insert_spur(route: CellRoute, tip: np.ndarray, path_between: Callable) -> CellRoute:
    """``route`` with an out-and-back from its nearest point to ``tip`` (a "lane" piece)."""
    return _spurred(route, tip, path_between)[0]


def _spurred(
    route: CellRoute, tip: np.ndarray, path_between: Callable
) -> tuple[CellRoute, np.ndarray]:
    """``insert_spur``'s route, and the spur's own polyline (out and back)."""
    pts = route.points
    a, b = pts[:-1], pts[1:]
    d = b - a
    ll = np.einsum("ij,ij->i", d, d)
    t = np.clip(np.einsum("ij,ij->i", tip - a, d) / np.where(ll > 0, ll, 1.0), 0.0, 1.0)
    foot = a + t[:, None] * d
    j = int(np.argmin(np.hypot(*(foot - tip).T)))
    q = foot[j]
    out = np.asarray(path_between(q, tip), float)
    leg = np.vstack([out[1:], out[::-1][1:]])  # q -> ... -> tip -> ... -> q
    new_pts = np.vstack([pts[: j + 1], q[None], leg, pts[j + 1 :]])
    k = j + 1  # index of q; the spur runs k .. k + len(leg)
    shift = 1 + len(leg)
    pieces = []
    for kind, s, e in route.pieces:
        if e <= j:
            pieces.append((kind, s, e))
        elif s > j:
            pieces.append((kind, s + shift, e + shift))
        elif kind == "turn":  # a spur from a turn is part of it: still one turn
            pieces.append((kind, s, e + shift))
        else:  # the piece holding segment j: split round the spur
            pieces.append((kind, s, k))
            pieces.append(("lane", k, k + len(leg)))
            pieces.append((kind, k + len(leg), e + shift))
    pieces = [(kind, s, e) for kind, s, e in pieces if e > s]
    spur_len = 2.0 * float(np.hypot(*np.diff(out, axis=0).T).sum())
    spurred = CellRoute(
        new_pts,
        tuple(pieces),
        route.lane_count,
        route.lane_length + spur_len,
        route.turn_length,
    )
    return spurred, np.vstack([q[None], leg])


def add_spurs(
    routes_per_cell: list[list[CellRoute]],
    ref: list[int],
    piece: Polygon,
    near,
    width: float,
    path_between: Callable,
    target: float,
    turn_budget: int,
) -> tuple[list[list[CellRoute]], int, float] | None:
    """Spurs (module doc) on a covering until it sweeps ``target`` of ``near`` (a
    ``usv_planner.near.NearArea`` or a plain geometry), measured as the yardstick measures.

    ``routes_per_cell``: each cell's routes; ``ref``: per cell, the route the objective
    measures. Returns (routes, spur count, coverage) or None if the target is not reached
    within ``MAX_SPURS`` spurs or ``turn_budget`` spurs."""
    reach, clean = near_parts(near)
    if reach.is_empty or reach.area <= 0:
        return None
    lines = [LineString(r[i].points) for r, i in zip(routes_per_cell, ref, strict=True)]
    half = 0.5 * width
    swept = shapely.union_all(shapely.buffer(lines, half, cap_style="flat", quad_segs=4))
    miss = reach.difference(swept)
    total = reach.area
    # what the lanes sweep of the cleanable area beyond the reachable one (module near)
    bonus = (swept_share(swept, near) * total - (total - miss.area)) / total
    if 1.0 - miss.area / total + bonus >= target:
        return None
    inner = piece.buffer(-1e-3) if piece.area > 0 else piece
    inner = inner if not inner.is_empty else piece
    routes = [list(r) for r in routes_per_cell]
    spurs, tried = 0, 0
    skipped: list[Polygon] = []
    while spurs < min(MAX_SPURS, turn_budget) and tried < MAX_POCKETS:
        pockets = [p for p in _polys(miss) if p.area >= MIN_POCKET * width * width]
        pockets = [p for p in pockets if not any(p.equals(s) for s in skipped)]
        if not pockets:
            break
        pocket = max(pockets, key=lambda p: p.area)
        tried += 1
        cell, gain, tip = -1, -1.0, None
        lines = [LineString(r[i].points) for r, i in zip(routes, ref, strict=True)]
        nearest = np.argsort(shapely.distance(lines, pocket))[:NEAREST_CELLS]
        local = miss.intersection(pocket.buffer(LOCAL_REACH * width, quad_segs=2))
        for c in nearest:
            t, g = _best_tip(inner, pocket, local, lines[c], half)
            if g > gain:
                cell, gain, tip = int(c), g, t
        if gain < 0.5 * MIN_POCKET * width * width:
            skipped.append(pocket)
            continue
        try:
            done = [_spurred(r, tip, path_between) for r in routes[cell]]
        except ValueError:  # no way through free space to the tip
            skipped.append(pocket)
            continue
        routes[cell] = [r for r, _ in done]
        spurs += 1
        leg = done[ref[cell]][1]
        miss = miss.difference(LineString(leg).buffer(half, cap_style="flat", quad_segs=4))
        if 1.0 - miss.area / total + bonus >= target:
            return routes, spurs, 1.0 - miss.area / total + bonus
    return None


def spur_turns(routes: list[list[CellRoute]], ref: list[int], width: float) -> int:
    """Reversals (yardstick's rule) of the measured routes, summed over cells."""
    return sum(count_reversals(r[i].points, width) for r, i in zip(routes, ref, strict=True))
