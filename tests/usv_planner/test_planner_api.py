"""Whole plans: safety distance on every scenario, swept fraction, segments, stats."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
import shapely.errors
from planner_helpers import mission_doc, rect, write
from shapely.geometry import LineString, Point

from support.nodes import MISSIONS
from usv_planner.api import PlanningError, plan_mission, swept_fraction
from usv_planner.hairpins import hairpins
from usv_planner.mission import load_mission
from usv_planner.turns import count_reversals

SCENARIOS = sorted(MISSIONS.glob("*.geojson"))
#: Planning whole lakes takes tens of CPU seconds (08_big_lake ~10 s); on the shared, loaded
#: machine the wall time can pass the suite's 300 s per test.
pytestmark = pytest.mark.timeout(1200)


@pytest.fixture(scope="module")
def plans():
    return {p.stem: plan_mission(load_mission(p)) for p in SCENARIOS}


def test_no_path_point_closer_than_the_safety_distance_on_every_scenario(plans):
    for name, plan in plans.items():
        m = plan.mission
        s = m.safety_distance
        path = plan.path
        home_clear = plan.stats["home_clearance_m"]
        # a home inside the margin may only be left and reached by its own straight leg
        inner = path[1:-1] if home_clear < s else path
        line = LineString(inner) if len(inner) > 1 else Point(inner[0])
        assert m.water.covers(LineString(path)), name
        assert m.water.exterior.distance(line) >= s - 1e-6, name
        for island in m.water.interiors:
            assert LineString(island.coords).distance(line) >= s - 1e-6, name
        for dz, dz_name in zip(m.dead_zones, m.dead_zone_names, strict=True):
            assert dz.distance(line) >= s - 1e-6, (name, dz_name)


def test_no_scenario_plan_has_a_hairpin(plans):
    """No leg shorter than the vehicle's min_reversal_leg at a heading reversal: the paper
    lake's 0.35 m leg into a lane that starts the other way, near (63.55, -18.06), made the
    follower circle there for ever."""
    for name, plan in plans.items():
        assert hairpins(plan.path) == [], name


def _yardstick_swept(plan) -> float:
    """The yardstick's swept fraction (``../shared/yardstick/eval_plan.py``, here in the test's
    own code): the path buffered by w/2 with flat caps, inside the cleanable area, over the
    cleanable area eroded by the safety distance and grown by w/2."""
    m, w = plan.mission, plan.lane_spacing
    reach = m.cleanable.buffer(-m.safety_distance).buffer(w / 2).intersection(m.cleanable)
    swept = LineString(plan.path).buffer(w / 2, cap_style="flat").intersection(m.cleanable)
    return swept.area / reach.area


def test_every_scenario_meets_the_swept_fraction_target(plans):
    for name, plan in plans.items():
        assert plan.stats["swept_fraction"] == pytest.approx(
            swept_fraction(plan.mission, plan.path, plan.lane_spacing)
        )
        # the choice's threshold is the yardstick's (usv_planner.near): 0.99 on its measure;
        # the plan's own figure (round caps, only the reachable area counted) is stricter
        assert _yardstick_swept(plan) >= 0.99, name
        assert plan.stats["swept_fraction"] >= 0.985, name


def test_segments_cover_the_path_end_to_end_and_stats_add_up(plans):
    for name, plan in plans.items():
        segs = plan.segments
        assert segs[0].start == 0 and segs[-1].end == len(plan.path) - 1, name
        for a, b in zip(segs[:-1], segs[1:], strict=True):
            assert a.end == b.start
        np.testing.assert_allclose(plan.path[0], plan.mission.home, atol=1e-9)
        np.testing.assert_allclose(plan.path[-1], plan.mission.home, atol=1e-9)
        st = plan.stats
        total = float(np.hypot(*np.diff(plan.path, axis=0).T).sum())
        assert st["length_m"] == pytest.approx(total)
        # turns = heading reversals as the yardstick counts them; cell_turns = the lane-to-lane
        # turns inside cells (a grid cell's chains are joined by transits)
        assert st["cell_turns"] == sum(1 for s in segs if s.kind == "turn")
        assert st["cell_turns"] <= sum(c.lane_count - 1 for c in plan.cells)
        assert st["turns"] == count_reversals(plan.path, plan.lane_spacing)
        assert st["cells"] == len(plan.cells) and st["cpu_s"] > 0
        for s in segs:
            assert (s.cell_id == -1) == (s.kind == "transit")
        assert sorted(c.visit_order for c in plan.cells) == list(range(len(plan.cells)))
        assert all(0.0 <= c.sweep_angle < np.pi for c in plan.cells)


def test_swept_fraction_of_a_driven_track(plans):
    plan = plans["paper_lake"]
    assert swept_fraction(plan.mission, plan.path[:1]) == 0.0
    half = swept_fraction(plan.mission, plan.path[: len(plan.path) // 2])
    assert 0.1 < half < plan.stats["swept_fraction"]
    noisy = plan.path + np.random.default_rng(0).normal(0, 0.1, plan.path.shape)
    assert swept_fraction(plan.mission, noisy) > 0.97
    with pytest.raises(ValueError, match="width"):
        swept_fraction(plan.mission, plan.path, width=0.0)


def test_transits_go_around_a_dead_zone_wall(tmp_path):
    # two targets separated by a wall of dead zone with a gap at the north end
    doc = mission_doc(
        targets=[rect(-60, -30, -30, 0), rect(30, -30, 60, 0)],
        dead_zones=[rect(-5, -50, 5, 35)],
        home=(-40, -40),
    )
    m = load_mission(write(tmp_path, doc))
    plan = plan_mission(m)
    assert plan.stats["cells"] == 2 and plan.stats["swept_fraction"] >= 0.99
    path = LineString(plan.path)
    assert m.dead_zones[0].distance(path) >= 1.0 - 1e-6
    assert plan.path[:, 1].max() > 35.0  # went round the north end


def test_unreachable_target_is_reported(tmp_path):
    # a dead zone fence closes the east bay off from home completely
    doc = mission_doc(
        targets=[rect(-60, -20, -20, 20), rect(60, -20, 90, 20)],
        dead_zones=[rect(40, -50, 45, 50)],
    )
    plan = plan_mission(load_mission(write(tmp_path, doc)))
    assert plan.unreachable_targets == ("t1",)
    assert all(c.polygon.centroid.x < 0 for c in plan.cells)


def test_start_pose_and_bad_requests(tmp_path):
    m = load_mission(write(tmp_path, mission_doc()))
    plan = plan_mission(m, start_xy=np.array([50.0, 30.0]))
    np.testing.assert_allclose(plan.path[0], [50.0, 30.0])
    np.testing.assert_allclose(plan.path[-1], m.home)
    with pytest.raises(PlanningError, match="not in free water"):
        plan_mission(m, start_xy=np.array([0.0, 80.0]))
    with pytest.raises(PlanningError, match="safety distance"):
        plan_mission(m, safety_distance=-1.0)
    wide = plan_mission(m, lane_spacing=4.0)
    assert wide.lane_spacing == 4.0 and wide.stats["turns"] < plan.stats["turns"]


def test_home_inside_the_safety_margin_only_has_its_own_legs_there(tmp_path):
    # home 0.4 m from the south shore (y = -50): the path leaves and returns by a straight leg
    m = load_mission(write(tmp_path, mission_doc(home=(0.0, -49.6))))
    plan = plan_mission(m)
    assert plan.stats["home_clearance_m"] == pytest.approx(0.4, abs=1e-3)
    np.testing.assert_allclose(plan.path[0], m.home, atol=1e-6)
    np.testing.assert_allclose(plan.path[-1], m.home, atol=1e-6)
    inner = LineString(plan.path[1:-1])
    assert m.water.exterior.distance(inner) >= m.safety_distance - 1e-6
    assert plan.stats["swept_fraction"] >= 0.99


def test_target_covered_by_a_dead_zone_is_unreachable_with_a_valid_path(tmp_path):
    doc = mission_doc(targets=[rect(-60, -20, -20, 20)], dead_zones=[rect(-70, -30, -10, 30)])
    plan = plan_mission(load_mission(write(tmp_path, doc)))
    assert plan.stats["cells"] == 0 and plan.stats["turns"] == 0
    assert plan.unreachable_targets == ("t0",)
    assert plan.stats["unreachable_targets"] == ["t0"]
    assert len(plan.path) >= 2 and plan.stats["swept_fraction"] == 1.0


@pytest.mark.parametrize("name", ["paper_lake", "05_three_holes"])
def test_no_piece_loses_to_its_own_safe_grid(name):
    # the choice can never be worse (turns, then length) than a grid that reaches the target
    import usv_planner.api as api
    from usv_planner.candidates import COVERAGE_TARGET, choose

    mission = load_mission(SCENARIOS[[p.stem for p in SCENARIOS].index(name)])
    req = api.validate_request(mission, None, None, None)
    sp, _ = api.free_space_stage(req)
    per_piece = api.candidates_stage(req, sp, api._default_decompose(), True)
    assert per_piece and all(any(c.name == "grid" for c in cands) for cands in per_piece)
    for cands in per_piece:
        best = choose(cands)
        for grid in (c for c in cands if c.name == "grid" and c.coverage >= COVERAGE_TARGET):
            assert best.key() <= grid.key()
            assert best.coverage >= COVERAGE_TARGET


def test_an_alternative_failing_in_geos_leaves_the_others(tmp_path, monkeypatch):

    def broken(*_args, **_kwargs):
        raise shapely.errors.GEOSException("TopologyException: side location conflict")

    import usv_planner.candidates as candidates

    m = load_mission(write(tmp_path, mission_doc(dead_zones=[rect(-45, 0, -35, 25)])))
    monkeypatch.setattr(candidates, "grid_decompositions", broken)
    monkeypatch.setattr(candidates, "sweep_decomposition", broken)
    plan = plan_mission(m)
    won = plan.stats["decomposition"]
    assert won["msa"] + won["grid"] == 1 and plan.stats["swept_fraction"] >= 0.99
