"""Issue 13: generated lakes, the yardstick's turn count, the choice, bad input refused fast.

A moderate seeded corpus (``scripts/make_lakes.py``): behaviour, not timing; the acceptance
figures on the whole corpus come from ``scripts/bench_planner.py``.
"""

from __future__ import annotations

import importlib.util
import json
import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from planner_helpers import mission_doc, rect, write
from shapely.geometry import LineString

from support.nodes import ROOT
from usv_planner.api import PlanningError, plan_mission
from usv_planner.candidates import COVERAGE_SLACK, COVERAGE_TARGET, Candidate, choose
from usv_planner.hairpins import hairpins
from usv_planner.mission import load_mission, parse_mission
from usv_planner.turns import count_reversals

PLAN = ROOT / "scripts" / "plan.py"
SEED = 7  # the tests' corpus; the bench uses its own fixed seeds
#: Planning whole lakes takes tens of CPU seconds (08_big_lake ~10 s); on the shared, loaded
#: machine the wall time can pass the suite's 300 s per test.
pytestmark = pytest.mark.timeout(1200)


def _make_lakes():
    spec = importlib.util.spec_from_file_location("make_lakes", ROOT / "scripts" / "make_lakes.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def lakes():
    mk = _make_lakes()
    return [mk.make_lake(SEED, k) for k in range(4)]


def boustrophedon(lanes: int, length: float, w: float) -> np.ndarray:
    pts = []
    for k in range(lanes):
        xs = (0.0, length) if k % 2 == 0 else (length, 0.0)
        pts.extend([(xs[0], k * w), (xs[1], k * w)])
    return np.asarray(pts)


# --------------------------------------------------------------------------- the generator


def test_generated_lakes_are_valid_seeded_and_varied(lakes, tmp_path):
    mk = _make_lakes()
    again, _ = mk.make_lake(SEED, 0)
    assert json.dumps(again) == json.dumps(lakes[0][0])  # same seed, same lake
    kinds = set()
    for doc, ingredients in lakes:
        parse_mission(json.dumps(doc))  # every validity rule of config/missions/README.md
        kinds.update(ingredients)
        usv = doc["usv"]
        assert 1.5 <= usv["lane_spacing_m"] <= 5.0
        shore = next(f for f in doc["features"] if f["properties"]["role"] == "shoreline")
        assert 500 <= len(shore["geometry"]["coordinates"][0]) <= 3001
    assert len(kinds) >= 4
    res = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "make_lakes.py"), "--seed", "3", "--count", "1"]
        + ["--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr
    assert len(list(tmp_path.glob("lake_3_000.geojson"))) == 1


def test_marina_and_zigzag_ingredients():
    mk = _make_lakes()
    rng = np.random.default_rng(11)
    lake = mk.Lake(rng, 0)
    lake.extent, lake.spacing = 1500.0, 2.0
    lake.shoreline(arms=0)
    lake.marina()
    piers = [d for d in lake.dead if d[0].startswith("pier")]
    assert 10 <= len(piers) <= 30 and any(n.startswith("marina") for n, _ in lake.targets)
    lake.zigzag()
    zig = [t for n, t in lake.targets if n.startswith("zigzag")]
    assert zig and len(zig[0].exterior.coords) >= 1500


# --------------------------------------------------------------------------- the planner on it


def _plan_checked(doc, tmp_path, k):
    m = load_mission(write(tmp_path, doc, f"lake{k}.geojson"))
    plan = plan_mission(m)
    s = m.safety_distance
    path = LineString(plan.path)
    inner = LineString(plan.path[1:-1]) if plan.stats["home_clearance_m"] < s else path
    assert m.water.covers(path), m.name
    assert m.water.boundary.distance(inner) >= s - 1e-3, m.name
    if m.dead_zones:
        assert m.obstacles.distance(inner) >= s - 1e-3, m.name
    assert plan.stats["turns"] == count_reversals(plan.path, plan.lane_spacing)
    assert hairpins(plan.path) == [], m.name  # no leg shorter than the hull at a reversal
    return plan


@pytest.mark.parametrize("k", [0, 1, 2])
def test_generated_lake_plans_safely_and_sweeps_the_target(lakes, tmp_path, k):
    """Lake 2 fell short (0.987) while the smoothed headland laps were drawn on the
    decomposition outline, ~0.2 m inside the lane region's edge; they follow the piece now.
    Lake 1 (a narrow arm between jagged shores at w/2 < s) swept 0.986 until the last laps
    followed the piece itself (``candidates.SMOOTH_RADII``'s 0)."""
    plan = _plan_checked(lakes[k][0], tmp_path, k)
    assert plan.stats["swept_fraction"] >= 0.99, plan.mission.name


# --------------------------------------------------------------------------- turns


@given(st.integers(2, 30), st.floats(8.0, 200.0), st.floats(1.5, 5.0))
def test_a_boustrophedon_has_one_reversal_per_u_turn(lanes, length, w):
    assert count_reversals(boustrophedon(lanes, max(length, 3.5 * w), w), w) == lanes - 1


def test_an_out_and_back_excursion_counts_and_a_gentle_loop_does_not():
    w = 2.0
    # out and back along a boundary from a lane end: the boat reverses twice
    spike = np.array([(0, 0), (50, 0), (54, 1), (50, 0), (50, 2), (100, 2)], float)
    assert count_reversals(spike, w) == 2
    u_turn = np.array([(0, 0), (50, 0), (50, 2), (0, 2)], float)
    assert count_reversals(u_turn, w) == 1
    t = np.linspace(0, 2 * math.pi, 400)
    circle = np.column_stack([30 * np.cos(t), 30 * np.sin(t)])
    assert count_reversals(circle, w) == 0
    assert count_reversals(np.zeros((1, 2)), w) == 0


# --------------------------------------------------------------------------- the choice


def _cand(name, turns, length, coverage):
    return Candidate(name, [], turns, length, coverage)


def test_choice_is_turns_then_length_at_the_coverage_target():
    low = _cand("msa", 5, 10.0, COVERAGE_TARGET - 0.01)
    grid = _cand("grid", 8, 100.0, 0.999)
    short = _cand("sweep", 8, 90.0, COVERAGE_TARGET)
    assert choose([low, grid]) is grid  # fewer turns but under the target: never chosen
    assert choose([low, grid, short]) is short  # same turns, shorter
    assert choose([low]) is low  # none reaches the target: the best coverage
    # none reaches it: the fewest turns within COVERAGE_SLACK of the best coverage
    best = _cand("grid", 150, 100.0, COVERAGE_TARGET - 0.002)
    close = _cand("grid", 89, 100.0, COVERAGE_TARGET - 0.002 - 0.5 * COVERAGE_SLACK)
    far = _cand("grid", 20, 100.0, COVERAGE_TARGET - 0.002 - 2.0 * COVERAGE_SLACK)
    assert choose([best, close, far]) is close


# --------------------------------------------------------------------------- bad input


def _cli(*args):
    return subprocess.run(
        [sys.executable, str(PLAN), *args], capture_output=True, text=True, timeout=120
    )


def test_tiny_or_oversized_lane_spacing_is_refused_with_one_line(tmp_path):
    path = write(tmp_path, mission_doc())
    for spacing, why in (("0.001", "under the minimum"), ("0.15", "under the minimum")):
        res = _cli(str(path), "--out", str(tmp_path / "o"), "--lane-spacing", spacing)
        assert res.returncode == 2 and why in res.stderr
        assert len(res.stderr.strip().splitlines()) == 1
    big = mission_doc(
        shore=rect(-4000, -4000, 4000, 4000),
        targets=[rect(-3900, -3900, 3900, 3900)],
        home=(0.0, -3950.0),
    )
    with pytest.raises(PlanningError, match="budget"):
        plan_mission(load_mission(write(tmp_path, big, "big.geojson")), lane_spacing=0.3)


def test_target_inside_a_dead_zone_is_named_and_warned(tmp_path):
    doc = mission_doc(
        targets=[rect(-60, -20, -20, 20), rect(20, -20, 40, 0)],
        dead_zones=[rect(15, -25, 45, 5)],
    )
    out = tmp_path / "o"
    res = _cli(str(write(tmp_path, doc)), "--out", str(out), "--no-png")
    assert res.returncode == 0, res.stderr
    assert "t1" in res.stderr and "warning" in res.stderr
    stats = json.loads((out / "plan.json").read_text())
    assert stats["unreachable_targets"] == ["t1"]
    gj = json.loads((out / "plan.geojson").read_text())
    path = next(f for f in gj["features"] if f["properties"]["role"] == "path")
    assert len(path["geometry"]["coordinates"]) >= 2


def test_nothing_cleanable_at_all_still_writes_a_valid_line(tmp_path):
    doc = mission_doc(targets=[rect(20, -20, 40, 0)], dead_zones=[rect(15, -25, 45, 5)])
    out = tmp_path / "o"
    res = _cli(str(write(tmp_path, doc)), "--out", str(out), "--no-png")
    assert res.returncode == 0, res.stderr
    gj = json.loads((out / "plan.geojson").read_text())
    path = next(f for f in gj["features"] if f["properties"]["role"] == "path")
    assert path["geometry"]["type"] == "LineString"
    assert len(path["geometry"]["coordinates"]) >= 2
