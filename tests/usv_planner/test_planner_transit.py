"""Transits: shortest paths through free space, also from pockets the coarse graph misses."""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import LineString

from usv_planner.transit import FreeSpace


def test_a_point_in_a_pocket_the_coarse_graph_drops_is_still_reached():
    # a basin with a row of narrow teeth (more reflex vertices than the graph may keep) and a
    # dog-leg slot: the graph's simplified copy loses the slot, the exact local path finds it
    teeth = [shapely.box(10 + 6 * i, 100, 12 + 6 * i, 103) for i in range(10)]
    slot = shapely.union_all([shapely.box(80, 99, 82, 120), shapely.box(82, 118, 95, 120)])
    free = shapely.union_all([shapely.box(0, 0, 100, 100), slot, *teeth])
    space = FreeSpace(free, max_vertices=6)
    pts = np.array([[10.0, 10.0], [94.0, 119.0], [50.0, 50.0]])
    transits = space.shortest_paths(pts)
    assert np.all(np.isfinite(transits.distance))
    path = transits.path(0, 1)
    np.testing.assert_allclose(path[0], pts[0])
    np.testing.assert_allclose(path[-1], pts[1])
    assert free.buffer(1e-6).covers(LineString(path))
    length = float(np.hypot(*np.diff(path, axis=0).T).sum())
    assert abs(transits.distance[0, 1] - length) < 1e-6
    # no longer than needed: the straight legs via the slot's mouth and its corner
    assert length < 1.05 * (np.hypot(70, 90) + np.hypot(2, 18) + 12.1)


def test_graph_vertices_cut_off_by_the_tangent_test_are_joined_again():
    # a room with a pillar: drop every graph edge at one vertex, as a degenerate tangent test
    # on a shrunk jagged copy can; _rejoin links it back by its visible edges
    free = shapely.box(0, 0, 60, 40).difference(shapely.box(25, 15, 35, 25))
    space = FreeSpace(free)
    i, j, _ = space._vv_edges
    assert len(space.vertices) == 4 and len(i)
    cut = (i != 0) & (j != 0)
    ii, jj = space._rejoin(i[cut], j[cut])
    touching = (ii == 0) | (jj == 0)
    assert touching.any()
    a, b = space.vertices[ii[touching]], space.vertices[jj[touching]]
    assert np.all(space.visible(a, b))


def test_transits_are_kept_by_their_ends_and_handed_out_as_copies():
    free = shapely.box(0, 0, 60, 40).difference(shapely.box(25, 5, 35, 40))
    space = FreeSpace(free)
    a, b = np.array([5.0, 30.0]), np.array([55.0, 30.0])
    first = space.path_between(a, b)
    assert len(first) > 2 and free.buffer(1e-6).covers(LineString(first))
    first[:] = 0.0  # a caller that edits its answer does not edit the kept one
    again = space.path_between(a, b)
    np.testing.assert_allclose(again[0], a)
    np.testing.assert_allclose(again[-1], b)
