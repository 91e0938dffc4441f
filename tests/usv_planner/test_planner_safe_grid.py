"""The safe survey grid (``usv_planner.grid``): a line's segments joined across cheap gaps,
scraps left out, one chain where the lines allow it."""

from __future__ import annotations

import numpy as np
from planner_helpers import rect
from shapely.geometry import Polygon

from usv_planner.grid import Grid, _without_fragments, grid_route, grid_routes, join_runs, lines_at
from usv_planner.transit import FreeSpace
from usv_planner.turns import count_reversals

W = 2.0
HEIGHTS = np.arange(1.0, 40.0, W)  # 20 horizontal lines over a 60 x 40 m basin
IDENTITY = np.eye(2)


def _diamond(cx, cy, r):
    return [(cx + r, cy), (cx, cy + r), (cx - r, cy), (cx, cy - r)]


def _space_and_rows(hole):
    poly = Polygon(rect(0, 0, 60, 40), [hole[::-1]])
    grid = Grid(0.0, HEIGHTS, "centred", 0)
    return poly, grid, FreeSpace(poly), lines_at(poly, grid)


def test_a_line_split_by_a_small_island_is_joined_round_it_without_a_reversal():
    poly, grid, space, rows = _space_and_rows(_diamond(30, 20, 4))
    split = [k for k, r in enumerate(rows) if len(r) == 2]
    assert split  # the island cuts the middle lines in two
    runs, crossings = join_runs(rows, HEIGHTS, IDENTITY, space.visible, space.shortest_paths, W)
    assert all(len(r) == 1 for r in runs)
    for k in split:
        (way,) = crossings[k][0]
        assert np.allclose(way[0], [rows[k][0, 1], HEIGHTS[k]])
        assert np.allclose(way[-1], [rows[k][1, 0], HEIGHTS[k]])
        assert space.visible(way[:-1], way[1:]).all()
    route = grid_route(
        poly, grid, space.visible, space.path_between, np.zeros(2), space.shortest_paths
    )
    assert route.chains == 1
    assert count_reversals(route.points, W) == len(HEIGHTS) - 1
    assert space.visible(route.points[:-1], route.points[1:]).all()


def test_a_gap_whose_way_round_reverses_or_is_long_stays_split():
    # a thin pier from the south shore: the way round it is a U (a reversal), or far too long
    poly, grid, space, rows = _space_and_rows(rect(29.5, 0.5, 30.5, 12))
    runs, crossings = join_runs(rows, HEIGHTS, IDENTITY, space.visible, space.shortest_paths, W)
    assert [len(r) for r in runs] == [len(r) for r in rows]
    assert all(g == [] for row in crossings for g in row)
    # chains: west and east of the pier, and the full lines above it
    split = grid_routes(poly, grid, space.visible, space.path_between, [np.zeros(2)])[0][0]
    assert split.chains == 3


def test_scraps_shorter_than_the_drop_are_left_out_but_every_line_keeps_its_longest():
    rows = [np.array([[0.0, 1.0], [2.0, 30.0]]), np.array([[0.0, 0.5]]), np.empty((0, 2))]
    crossings = [[[], []], [[]], []]
    kept, cross = _without_fragments(rows, crossings, 2.0)
    assert [r.tolist() for r in kept] == [[[2.0, 30.0]], [[0.0, 0.5]], []]
    assert cross == [[[]], [[]], []]
    same, _ = _without_fragments(rows, None, 0.0)
    assert [len(r) for r in same] == [2, 1, 0]


def test_drop_levels_that_leave_out_nothing_more_are_not_rebuilt():
    poly, grid, space, _ = _space_and_rows(_diamond(30, 20, 4))
    levels = grid_routes(
        poly, grid, space.visible, space.path_between, [np.zeros(2)], drops=(0.0, 1.0, 2.0)
    )
    assert len(levels[0]) == 1 and levels[1] == [] and levels[2] == []
