"""The benchmark's baselines and the sweep-cell decomposition: tiling, monotonicity, counts."""

from __future__ import annotations

import shapely
from planner_helpers import mission_doc, rect, write
from shapely.geometry import Polygon

from usv_planner.baselines import bcd_plan, survey_plan
from usv_planner.lanes import sweep_lanes
from usv_planner.mission import load_mission
from usv_planner.sweep_cells import boustrophedon_cells, sweep_decomposition

# a square region with a square hole: a single-angle sweep splits the lanes at the hole
REGION = Polygon(rect(0, 0, 60, 60), [rect(20, 20, 40, 40)[::-1]])


def test_boustrophedon_cells_tile_the_region_and_are_monotone():
    for angle in (0.0, 0.3, 1.2):
        cells = boustrophedon_cells(REGION, angle)
        assert abs(sum(c.area for c in cells) - REGION.area) < 1e-6 * REGION.area
        assert shapely.union_all(cells).symmetric_difference(REGION).area < 1e-3
        for c in cells:
            assert not c.interiors
            sweep_lanes(c, angle, 2.0)  # raises if a lane crossed a cell twice
    # axis-aligned lanes around a square hole: below, left, right, above
    assert len(boustrophedon_cells(REGION, 0.0)) == 4


def test_sweep_decomposition_merges_around_the_hole():
    cells = sweep_decomposition(REGION, 4.0)
    assert 1 < len(cells) < 4  # a C-shape and the band beside the hole
    assert abs(sum(c.polygon.area for c in cells) - REGION.area) < 1e-3
    for c in cells:
        sweep_lanes(c.polygon, c.sweep_angle, 4.0)


def test_baselines_plan_a_mission_with_a_hole(tmp_path):
    doc = mission_doc(targets=[rect(-60, -30, 0, 30)], dead_zones=[rect(-40, -10, -20, 10)])
    m = load_mission(write(tmp_path, doc))
    survey = survey_plan(m)
    bcd = bcd_plan(m)
    assert survey["turns"] >= 2 and survey["swept_fraction"] > 0.95
    assert bcd.stats["cells"] >= 3 and bcd.stats["swept_fraction"] >= 0.99
    # the survey's lanes split at the dead zone: more lane segments than lines
    assert survey["lanes"] > survey["turns"] // 2
