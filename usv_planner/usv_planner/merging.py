"""Huang's minimal-sum-of-altitudes (MSA) merging of convex pieces (thesis Algorithm 3, eq. 2.2).

    S(Omega) = min( C(Omega), min over splits of Omega into two connected parts S(P1) + S(P2) )

Omega is a connected set of adjacent pieces; C(Omega) is the cost of sweeping their union as one
cell in its best direction, or infinity when no direction makes the union sweep-monotone (a
lane would cross it twice). Directions tried: the union's edge and hull-edge directions
(``usv_planner.sweep.best_monotone_direction``).

Cost. The thesis minimises the sum of altitudes, a proxy for turns: with lanes at spacing
<= w a cell of altitude d costs ceil(d / w) turns (``sweep.turn_count``). What counts is turns,
so a cell costs the lexicographic tuple (turns, altitude, cells), and C(Omega) is infinity not
only when the union is not monotone but also when its altitude exceeds the sum of its pieces'
altitudes. Then (a) the unmerged pieces are always a candidate, so the optimum never has more
turns nor a larger sum of altitudes than they have (merging never costs turns: if
sum d_i >= D then sum ceil(d_i / w) >= ceil(D / w)); (b) among merges that do not raise the
altitude sum, fewer turns win even where the altitude proxy is indifferent (two 1.0 w pieces
into a 1.9 w cell: 2 turns either way, but 1.0 w + 1.0 w + 0.8 w -> 2.6 w saves one); (c) at
equal turns and altitude, fewer cells (fewer transits) win.

Tractability. Pieces of a diagonal decomposition of a simple polygon have a tree as adjacency
graph (each diagonal splits the polygon in two). The connected parts of a tree are its subtrees
and a split of one into two connected parts removes one tree edge, so eq. 2.2 over the whole
tree equals the best partition of the tree into subtrees, each costing C. That is a tree DP:
with the tree rooted, F(v) = min over subtrees g topped by v of C(g) + sum F(u) over the
children u hanging below g. Each subtree is evaluated once (memoised by its top node), but a
tree has exponentially many, so merged cells hold at most ``max_group`` pieces: the largest
K <= ``MAX_GROUP`` for which the number of subtrees of <= K pieces is within
``GROUP_BUDGET``. The result is exact among partitions into cells of <= K pieces.

The union of a subtree of pieces is itself a polygon whose vertices are the pieces' vertices in
the polygon's cyclic order, so merged rings come from sorted vertex indices, not boolean ops.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

from usv_planner.sweep import (
    best_monotone_direction,
    exterior_xy,
    min_altitude_direction,
    turn_count,
)

MAX_GROUP = 8
"""Most convex pieces one merged cell may hold."""

GROUP_BUDGET = 3_000
"""Most subtrees the programme evaluates per polygon (sets the group bound K)."""

ALTITUDE_QUANTUM = 1e-6
"""m: altitudes are compared in integer micrometres, so equal altitudes tie exactly."""

Cost = tuple[int, int, int]  # (turns, altitude in ALTITUDE_QUANTUM, cells)
INFINITE: Cost = (1 << 60, 0, 0)


@dataclass(frozen=True)
class MergedCell:
    """A cell of merged pieces: vertex indices (CCW ring), sweep angle (rad), altitude (m)."""

    vertices: tuple[int, ...]
    pieces: tuple[int, ...]
    sweep_angle: float
    altitude: float


def _add(a: Cost, b: Cost) -> Cost:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def cell_cost(altitude: float, lane_spacing: float) -> Cost:
    """(turns, altitude in micrometres, 1) of one cell of this altitude (m)."""
    return (turn_count(altitude, lane_spacing), round(altitude / ALTITUDE_QUANTUM), 1)


def piece_adjacency(n: int, pieces: Sequence[Sequence[int]]) -> list[tuple[int, int]]:
    """Pairs of pieces sharing a diagonal of the n-vertex polygon (pieces = CCW index lists)."""
    owner: dict[tuple[int, int], int] = {}
    edges = []
    for p, ring in enumerate(pieces):
        for t in range(len(ring)):
            a, b = ring[t], ring[(t + 1) % len(ring)]
            if (b - a) % n == 1:
                continue  # a polygon edge
            other = owner.pop((b, a), None)
            if other is None:
                owner[(a, b)] = p
            else:
                edges.append((other, p))
    return edges


def _count_subtrees(children: list[list[int]], order: list[int], k_max: int) -> list[int]:
    """Number of subtrees with <= K nodes, for K = 1..k_max (tree DP on size polynomials)."""
    per_node = {}
    totals = [0] * (k_max + 1)
    for v in reversed(order):
        poly = [0, 1] + [0] * (k_max - 1)
        for c in children[v]:
            pc = per_node[c]
            new = poly[:]
            for s in range(1, k_max + 1):
                if poly[s]:
                    for t in range(1, k_max + 1 - s):
                        new[s + t] += poly[s] * pc[t]
            poly = new
        per_node[v] = poly
        for s in range(1, k_max + 1):
            totals[s] += poly[s]
    cum = []
    acc = 0
    for s in range(1, k_max + 1):
        acc += totals[s]
        cum.append(acc)
    return cum


def merge_pieces(
    xy: np.ndarray,
    pieces: Sequence[Sequence[int]],
    lane_spacing: float,
    max_group: int | None = None,
) -> list[MergedCell]:
    """MSA merging of the convex pieces of a simple CCW polygon ``xy`` (K, 2), map m.

    ``pieces``: CCW vertex-index lists from a diagonal decomposition. ``lane_spacing`` (m) sets
    the turn count. ``max_group``: bound K on pieces per cell (default: from ``GROUP_BUDGET``).
    """
    xy = np.asarray(xy, dtype=float)
    n = len(xy)
    m = len(pieces)
    single = []
    for ring in pieces:
        theta, d = min_altitude_direction(Polygon(xy[list(ring)]))
        single.append((theta, d))
    if m == 1:
        return [MergedCell(tuple(pieces[0]), (0,), single[0][0], single[0][1])]
    nbrs: list[list[int]] = [[] for _ in range(m)]
    for a, b in piece_adjacency(n, pieces):
        nbrs[a].append(b)
        nbrs[b].append(a)
    # Root each connected component (a forest only for inputs that are not one polygon).
    parent = [-2] * m
    children: list[list[int]] = [[] for _ in range(m)]
    order: list[int] = []
    for root in range(m):
        if parent[root] != -2:
            continue
        parent[root] = -1
        stack = [root]
        while stack:
            v = stack.pop()
            order.append(v)
            for u in nbrs[v]:
                if parent[u] == -2:
                    parent[u] = v
                    children[v].append(u)
                    stack.append(u)
    if max_group is None:
        counts = _count_subtrees(children, order, MAX_GROUP)
        max_group = max([k + 1 for k, c in enumerate(counts) if c <= GROUP_BUDGET] or [1])
    piece_sets = [np.asarray(sorted(set(r)), dtype=int) for r in pieces]
    alt_sum = [d for _, d in single]

    best: dict[int, tuple[Cost, tuple[int, ...], tuple[int, ...], float, float]] = {}
    for v in reversed(order):  # children before parents
        top: tuple[Cost, tuple[int, ...], tuple[int, ...], float, float] | None = None
        # Enumerate subtrees topped by v: (group, excluded boundary children, frontier).
        stack = [((v,), (), tuple(children[v]))]
        while stack:
            group, excluded, frontier = stack.pop()
            if len(group) == 1:
                theta, d = single[v]
                cost = cell_cost(d, lane_spacing)
            else:
                d_parts = sum(alt_sum[p] for p in group)
                verts = np.unique(np.concatenate([piece_sets[p] for p in group]))
                found = best_monotone_direction(xy[verts], max_altitude=d_parts * (1 + 1e-12))
                if found is None:
                    cost = INFINITE
                else:
                    theta, d = found
                    cost = cell_cost(d, lane_spacing)
            if cost is not INFINITE:
                total = cost
                for u in excluded + frontier:
                    total = _add(total, best[u][0])
                if top is None or total < top[0]:
                    top = (total, group, excluded + frontier, theta, d)
            if len(group) < max_group:
                for t, u in enumerate(frontier):
                    stack.append(
                        (
                            group + (u,),
                            excluded + frontier[:t],
                            frontier[t + 1 :] + tuple(children[u]),
                        )
                    )
        assert top is not None  # the single piece is always finite
        best[v] = top
    cells: list[MergedCell] = []
    todo = [v for v in order if parent[v] == -1]
    while todo:
        v = todo.pop()
        _, group, below, theta, d = best[v]
        verts = np.unique(np.concatenate([piece_sets[p] for p in group]))
        cells.append(MergedCell(tuple(int(i) for i in verts), tuple(sorted(group)), theta, d))
        todo.extend(below)
    return cells


def merge_adjacent_cells(
    cells: list[tuple[Polygon, float, float]], lane_spacing: float, tol: float
) -> list[tuple[Polygon, float, float]]:
    """Greedy MSA step across cells of different simple faces (the hole cuts).

    ``cells``: (polygon, sweep_angle rad, altitude m). Two cells sharing a boundary longer than
    ``tol`` (m) are merged while that lowers the total cost (same cost and rules as
    ``merge_pieces``); the best merge first. Not exact (the faces' adjacency has cycles
    around holes), but never raises turns nor the sum of altitudes.
    """
    cells = list(cells)
    while True:
        polys = [c[0] for c in cells]
        tree = shapely.STRtree(polys)
        best_gain = None
        for a, b in zip(*tree.query(polys, predicate="intersects"), strict=True):
            if a >= b:
                continue
            shared = polys[a].intersection(polys[b])
            if shared.length <= tol:
                continue
            union = shapely.union(polys[a], polys[b]).simplify(0.0)
            if not isinstance(union, Polygon) or len(union.interiors) > 0:
                continue
            union = orient(union, sign=1.0)
            d_parts = cells[a][2] + cells[b][2]
            found = best_monotone_direction(exterior_xy(union), max_altitude=d_parts * (1 + 1e-12))
            if found is None:
                continue
            before = _add(
                cell_cost(cells[a][2], lane_spacing), cell_cost(cells[b][2], lane_spacing)
            )
            after = cell_cost(found[1], lane_spacing)
            if after < before and (best_gain is None or before[0] - after[0] > best_gain[0]):
                best_gain = (before[0] - after[0], a, b, union, found)
        if best_gain is None:
            return cells
        _, a, b, union, (theta, d) = best_gain
        cells = [c for t, c in enumerate(cells) if t not in (a, b)] + [(union, theta, d)]
