"""MSA merging (eq. 2.2): tree DP vs brute force over partitions, monotone cells, cost rules."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from planner_geometry_strategies import ccw_xy, lane_components, star_polygons, union_matches
from shapely.geometry import Polygon, box

from usv_planner.decomposition import keil_decomposition
from usv_planner.merging import (
    INFINITE,
    cell_cost,
    merge_adjacent_cells,
    merge_pieces,
    piece_adjacency,
)
from usv_planner.sweep import best_monotone_direction, min_altitude_direction, turn_count

BENT_STRIP = Polygon([(0, 0), (10, 0), (20, 1), (20, 3), (10, 2), (0, 2)])
L_SHAPE = Polygon([(0, 0), (4, 0), (4, 1), (1, 1), (1, 4), (0, 4)])


def _keil(poly):
    xy = ccw_xy(poly)
    return xy, keil_decomposition(xy, 1e-9)


def _total(cells, w):
    cost = (0, 0, 0)
    for c in cells:
        k = cell_cost(c.altitude, w)
        cost = (cost[0] + k[0], cost[1] + k[1], cost[2] + k[2])
    return cost


def _partitions(items):
    if not items:
        yield []
        return
    first, rest = items[0], items[1:]
    for part in _partitions(rest):
        for i in range(len(part)):
            yield part[:i] + [[first, *part[i]]] + part[i + 1 :]
        yield [[first], *part]


def _connected(block, nbrs):
    seen, todo = {block[0]}, [block[0]]
    while todo:
        v = todo.pop()
        for u in nbrs[v]:
            if u in block and u not in seen:
                seen.add(u)
                todo.append(u)
    return len(seen) == len(block)


def brute_force_msa(xy, pieces, w):
    """Eq. 2.2 by exhaustion: best partition of the pieces into connected, mergeable blocks."""
    nbrs = {i: set() for i in range(len(pieces))}
    for a, b in piece_adjacency(len(xy), pieces):
        nbrs[a].add(b)
        nbrs[b].add(a)
    single = [min_altitude_direction(Polygon(xy[p]))[1] for p in pieces]
    block_cost = {}

    def cost_of(block):
        key = frozenset(block)
        if key not in block_cost:
            if not _connected(block, nbrs):
                block_cost[key] = INFINITE
            elif len(block) == 1:
                block_cost[key] = cell_cost(single[block[0]], w)
            else:
                verts = np.unique(np.concatenate([pieces[p] for p in block]))
                found = best_monotone_direction(
                    xy[verts], max_altitude=sum(single[p] for p in block) * (1 + 1e-12)
                )
                block_cost[key] = INFINITE if found is None else cell_cost(found[1], w)
        return block_cost[key]

    best = None
    for part in _partitions(list(range(len(pieces)))):
        costs = [cost_of(block) for block in part]
        if INFINITE in costs:
            continue
        total = tuple(sum(c[k] for c in costs) for k in range(3))
        if best is None or total < best:
            best = total
    return best


def test_a_bent_strip_is_merged_into_one_cell_with_fewer_turns():
    xy, pieces = _keil(BENT_STRIP)
    assert len(pieces) == 2
    cells = merge_pieces(xy, pieces, 1.0)
    assert len(cells) == 1
    merged = Polygon(xy[list(cells[0].vertices)])
    assert merged.equals(BENT_STRIP)
    assert lane_components(merged, cells[0].sweep_angle) == 1
    before = sum(turn_count(min_altitude_direction(Polygon(xy[p]))[1], 1.0) for p in pieces)
    assert turn_count(cells[0].altitude, 1.0) < before


def test_an_l_shape_stays_two_cells_because_merging_would_add_turns():
    xy, pieces = _keil(L_SHAPE)
    cells = merge_pieces(xy, pieces, 1.0)
    assert len(cells) == 2
    assert sum(turn_count(c.altitude, 1.0) for c in cells) == 2


@settings(max_examples=40, deadline=None)
@given(star_polygons(min_n=6, max_n=15, spiky=True))
def test_tree_dp_equals_brute_force_over_all_partitions(poly):
    xy, pieces = _keil(poly)
    assume(2 <= len(pieces) <= 8)  # Bell(8) = 4140 partitions
    w = 0.1 * math.sqrt(poly.area)
    cells = merge_pieces(xy, pieces, w, max_group=len(pieces))
    assert _total(cells, w) == brute_force_msa(xy, pieces, w)


@settings(max_examples=40, deadline=None)
@given(star_polygons(min_n=8, max_n=20, spiky=True))
def test_merging_never_raises_turns_or_altitude_and_cells_are_monotone(poly):
    xy, pieces = _keil(poly)
    w = 0.05 * math.sqrt(poly.area)
    cells = merge_pieces(xy, pieces, w)
    single = [min_altitude_direction(Polygon(xy[p]))[1] for p in pieces]
    assert sum(c.altitude for c in cells) <= sum(single) + 1e-9
    assert sum(turn_count(c.altitude, w) for c in cells) <= sum(turn_count(d, w) for d in single)
    polys = [Polygon(xy[list(c.vertices)]) for c in cells]
    assert union_matches(polys, poly, rtol=1e-9)
    assert sorted(p for c in cells for p in c.pieces) == list(range(len(pieces)))
    for c, p in zip(cells, polys, strict=True):
        assert 0.0 <= c.sweep_angle < math.pi
        assert lane_components(p, c.sweep_angle) == 1


def test_group_bound_is_respected_and_one_means_no_merging():
    t = np.linspace(0.0, 2 * math.pi, 41)[:-1]
    r = np.where(np.arange(40) % 2 == 0, 10.0, 8.5)  # shallow star: many merges pay
    star = Polygon(np.c_[r * np.cos(t), r * np.sin(t)])
    xy, pieces = _keil(star)
    assert len(merge_pieces(xy, pieces, 0.5, max_group=1)) == len(pieces)
    cells = merge_pieces(xy, pieces, 0.5, max_group=3)
    assert all(len(c.pieces) <= 3 for c in cells)
    assert len(cells) < len(pieces)


def test_adjacency_of_a_diagonal_decomposition_is_a_tree():
    xy, pieces = _keil(
        Polygon(
            [
                (0, 0),
                (10, 0),
                (10, 5),
                (9, 5),
                (9, 1),
                (7, 1),
                (7, 5),
                (6, 5),
                (6, 1),
                (4, 1),
                (4, 5),
                (3, 5),
                (3, 1),
                (1, 1),
                (1, 5),
                (0, 5),
            ]
        )
    )
    edges = piece_adjacency(len(xy), pieces)
    assert len(edges) == len(pieces) - 1
    assert len({frozenset(e) for e in edges}) == len(edges)


def test_cells_across_a_cut_are_merged_when_that_saves_turns():
    # Two halves of a 10 x 2 strip cut across the lanes: one cell of altitude 2 beats two.
    left, right = box(0, 0, 5, 2), box(5, 0, 10, 2)
    cells = [(left, 0.0, 2.0), (right, 0.0, 2.0)]
    merged = merge_adjacent_cells(cells, 1.0, 1e-9)
    assert len(merged) == 1
    assert merged[0][0].equals(box(0, 0, 10, 2))
    assert merged[0][2] == pytest.approx(2.0)
    # Cells that only touch at a corner, or whose union would not be monotone, stay apart.
    apart = [(box(0, 0, 1, 1), 0.0, 1.0), (box(1, 1, 2, 2), 0.0, 1.0)]
    assert len(merge_adjacent_cells(apart, 1.0, 1e-9)) == 2
