"""The safe survey grid (``usv_planner.grid``): a line's segments joined across cheap gaps,
scraps left out, one chain where the lines allow it, swept middle-out too."""

from __future__ import annotations

import numpy as np
from planner_helpers import mission_doc, rect, write
from shapely.geometry import Polygon

from usv_planner.api import plan_mission
from usv_planner.grid import Grid, _without_fragments, grid_route, grid_routes, join_runs, lines_at
from usv_planner.mission import load_mission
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


def _lane_headings(route, lane_dir):
    """Sign (+1 / -1) of each lane piece's direction along the lines."""
    out = []
    for kind, a, b in route.pieces:
        if kind == "lane":
            out.append(np.sign((route.points[b] - route.points[a]) @ lane_dir))
    return out


def test_a_one_chain_grid_swept_middle_out_makes_one_reversal_fewer_on_the_same_lanes():
    # 19 lines over a 20 x 38 m basin: a transit across from one half to the far side of the
    # other is steep enough (18 m up, 20 m across) not to reverse
    poly = Polygon(rect(0, 0, 20, 38))
    heights = np.arange(1.0, 38.0, W)
    grid = Grid(0.0, heights, "centred", 0)
    space = FreeSpace(poly.buffer(5.0))
    (routes,) = grid_routes(
        poly, grid, space.visible, space.path_between, [np.zeros(2)], middle_out=True
    )
    plain, *middle = routes
    assert len(middle) == 2 and plain.chains == 1
    n = len(heights)
    assert count_reversals(plain.points, W) == n - 1
    mid = heights[[n // 2 - 1, n // 2]]
    for route, entered_left in zip(middle, (True, False), strict=True):
        assert count_reversals(route.points, W) == n - 2
        assert route.lane_count == plain.lane_count
        assert np.isclose(route.lane_length, plain.lane_length)
        assert space.visible(route.points[:-1], route.points[1:]).all()
        assert np.isclose(route.points[0, 1], mid).any()  # entered on a middle line
        headings = _lane_headings(route, np.array([1.0, 0.0]))
        assert headings[0] == (1 if entered_left else -1)
        assert headings[-1] == -headings[0]  # leaves on the side it entered
    # a chain too low for two halves of 4 lines is not swept middle-out
    low = Grid(0.0, heights[:7], "centred", 0)
    (short,) = grid_routes(
        Polygon(rect(0, 0, 20, 14)),
        low,
        space.visible,
        space.path_between,
        [np.zeros(2)],
        middle_out=True,
    )
    assert len(short) == 1


def test_an_open_water_basin_entered_from_beside_its_middle_costs_no_more_than_the_survey_grid(
    tmp_path,
):
    # 19 lines, home east of the middle line: the survey grid's nearest-end join enters the
    # middle, sweeps to one extreme, transits back and sweeps to the other: 18 reversals with
    # the way home (the yardstick on this case). A plain boustrophedon makes 18 in the basin
    # and one more where it turns back towards home.
    doc = mission_doc(targets=[rect(-40, -19, 0, 19)], home=(60.0, 0.0))
    plan = plan_mission(load_mission(write(tmp_path, doc)))
    lines = 19
    assert plan.stats["lanes"] == lines
    assert plan.stats["turns"] <= lines - 1
    assert plan.stats["swept_fraction"] >= 0.99
