"""Spurs: out-and-back excursions that sweep the pockets a covering's lanes leave."""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon

from usv_planner.candidates import COVERAGE_TARGET, Candidate, CellWork, choose, with_spurs
from usv_planner.lanes import CellRoute
from usv_planner.spurs import add_spurs, insert_spur
from usv_planner.transit import FreeSpace
from usv_planner.turns import count_reversals

W = 2.0


def _route(points) -> CellRoute:
    pts = np.asarray(points, float)
    length = float(np.hypot(*np.diff(pts, axis=0).T).sum())
    return CellRoute(pts, (("lane", 0, len(pts) - 1),), 1, length, 0.0)


def _lanes(xmax: float, ys) -> CellRoute:
    """A boustrophedon over x in [0, xmax] at heights ys, one lane piece per pass."""
    pts, pieces = [], []
    for k, y in enumerate(ys):
        a, b = ((0.0, y), (xmax, y)) if k % 2 == 0 else ((xmax, y), (0.0, y))
        if pts:
            pieces.append(("turn", len(pts) - 1, len(pts)))
        pts.extend([a, b])
        pieces.append(("lane", len(pts) - 2, len(pts) - 1))
    pts_a = np.asarray(pts)
    length = float(np.hypot(*np.diff(pts_a, axis=0).T).sum())
    return CellRoute(pts_a, tuple(pieces), len(ys), length, 0.0)


def test_a_spur_leaves_the_route_reaches_the_tip_and_comes_back_with_one_reversal():
    space = FreeSpace(shapely.box(-5, -20, 105, 20))
    route = _route([(0, 0), (100, 0)])
    spurred = insert_spur(route, np.array([40.0, 10.0]), space.path_between)
    pts = spurred.points
    np.testing.assert_allclose(pts[0], route.entry)
    np.testing.assert_allclose(pts[-1], route.exit)
    assert min(np.hypot(*(pts - (40.0, 10.0)).T)) < 1e-9
    # pieces still cover the route end to end, back to back
    assert spurred.pieces[0][1] == 0 and spurred.pieces[-1][2] == len(pts) - 1
    for (_, _, e), (_, s, _) in zip(spurred.pieces[:-1], spurred.pieces[1:], strict=True):
        assert e == s
    assert spurred.length == np.float64(spurred.lane_length) + spurred.turn_length
    assert abs(spurred.length - (100.0 + 20.0)) < 1e-9
    assert count_reversals(pts, W) == 1


def test_spurs_sweep_the_pocket_a_grid_leaves_and_stay_inside_the_piece():
    # the lanes stop short of a notch along the top: one pocket the width does not reach
    piece = Polygon([(0, 0), (60, 0), (60, 10), (40, 10), (40, 14), (36, 14), (36, 10), (0, 10)])
    space = FreeSpace(piece.buffer(0.5, join_style="mitre"))
    near = piece
    route = _lanes(60.0, [1.0, 3.0, 5.0, 7.0, 9.0])
    done = add_spurs([[route]], [0], piece, near, W, space.path_between, COVERAGE_TARGET, 24)
    assert done is not None
    routes, spurs, coverage = done
    assert 1 <= spurs <= 3 and coverage >= COVERAGE_TARGET
    line = LineString(routes[0][0].points)
    swept = line.buffer(W / 2, cap_style="flat")
    assert swept.intersection(near).area / near.area >= COVERAGE_TARGET
    assert piece.buffer(1e-6).covers(line)


def test_a_spurred_candidate_wins_only_with_fewer_turns_than_one_that_reaches_the_target():
    piece = Polygon([(0, 0), (60, 0), (60, 10), (40, 10), (40, 14), (36, 14), (36, 10), (0, 10)])
    space = FreeSpace(piece.buffer(0.5, join_style="mitre"))
    route = _lanes(60.0, [1.0, 3.0, 5.0, 7.0, 9.0])
    cell = CellWork(0, piece, 0.0, 10.0, [route] * 4)
    swept = LineString(route.points).buffer(W / 2, cap_style="flat")
    short = Candidate("grid", [cell], 4, route.length, swept.intersection(piece).area / piece.area)
    assert short.coverage < COVERAGE_TARGET
    # a covering that reaches the target with many more turns: the spurred grid beats it
    many = Candidate("msa", [cell], 40, route.length, 1.0)
    best = choose(with_spurs([short, many], piece, piece, W, space))
    assert best.name == "grid" and best.coverage >= COVERAGE_TARGET and best.turns < 40
    # one that reaches it with as few turns as the short one: no spur is worth a turn
    few = Candidate("msa", [cell], 4, route.length, 1.0)
    assert choose(with_spurs([short, few], piece, piece, W, space)) is few
