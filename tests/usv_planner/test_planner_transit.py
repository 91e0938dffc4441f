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
