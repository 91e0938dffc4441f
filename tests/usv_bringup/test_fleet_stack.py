"""The fleet's node graph (usv_bringup.fleet_stack) and the separation figures of its
evaluation (usv_bringup.fleet_evaluate): pure, no ROS graph."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from support.nodes import MISSIONS
from usv_bringup import fleet_stack
from usv_bringup.fleet_evaluate import min_separation, separation_violations
from usv_bringup.stack import StackOptions


def test_every_boat_gets_its_stack_under_its_namespace(tmp_path):
    options = StackOptions(mission_file=str(MISSIONS / "01_convex_rect.geojson"))
    homes = [(0.0, 0.0), (5.0, 0.0), (0.0, 5.0)]
    nodes = fleet_stack.fleet_nodes(options, homes, tmp_path)
    labels = [fleet_stack.label(n) for n in nodes]
    assert labels[:2] == ["mcap_recorder", "simulator"]  # the recorder first: it misses nothing
    for b in ("boat1", "boat2", "boat3"):
        for name in fleet_stack.BOAT_NODES:
            assert f"{b}.{name}" in labels
    assert "coverage_planner" not in labels and labels[-1] == fleet_stack.COORDINATOR
    sim = nodes[1]
    assert sim.params["boats"] == ["boat1", "boat2", "boat3"]
    assert sim.params["boat_homes"] == [0.0, 0.0, 5.0, 0.0, 0.0, 5.0]
    assert "thrusters_fail_at" not in sim.params  # no fault injected
    failing = fleet_stack.fleet_nodes(options, homes, tmp_path, {"boat2": 40.0})
    assert failing[1].params["thrusters_fail_at"] == [-1.0, 40.0, -1.0]
    bridges = [n for n in nodes if n.name == "teensy_bridge"]
    assert len({n.params["device"] for n in bridges}) == 3  # one stand-in each
    topics = nodes[0].params["topics"]
    assert "/boat3/sim/ground_truth" in topics and "/boat1/thrusters/command" in topics
    assert not any(t == "/clock" for t in topics)
    # The boat's parameter files, under /** so that the namespaced node gets them.
    ekf = next(n for n in nodes if fleet_stack.label(n) == "boat2.ekf")
    assert ekf.remaps["__ns"] == "/boat2"
    (merged,) = ekf.params_files
    doc = yaml.safe_load(open(merged))
    assert list(doc) == ["/**"] and doc["/**"]["ros__parameters"]


def test_separation_is_measured_at_common_instants():
    t = np.arange(0.0, 10.0, 0.05)
    a = np.column_stack([t, t, np.zeros_like(t)])
    b = np.column_stack([t, 10.0 - t, np.full_like(t, 2.0)])  # passes a at t = 5, 2 m apart
    c = np.column_stack([t + 0.025, t, np.zeros_like(t)])  # never at a common instant
    d, when, pair = min_separation({"boat1": a, "boat2": b})
    assert (
        d == pytest.approx(2.0, abs=1e-6) and when == pytest.approx(5.0) and pair == "boat1-boat2"
    )
    assert min_separation({"boat1": a, "boat3": c})[0] == np.inf
    assert separation_violations({"boat1": a, "boat2": b}, 3.0) > 0
    assert separation_violations({"boat1": a, "boat2": b}, 1.9) == 0


@pytest.mark.parametrize(
    "extra",
    [
        ["--battery-wh", "20"],
        ["--reserve", "30"],
        ["--obstacles", "random:3"],
        ["--operator", "8080"],
    ],
)
def test_a_fleet_refuses_what_it_does_not_run_with_one_line(extra, capsys):
    from usv_bringup.mission_runner import parse_args

    with pytest.raises(SystemExit) as exc:
        parse_args(["--boats", "2", *extra])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert extra[0] in err and "--boats N > 1 runs without" in err
    assert parse_args(["--boats", "1", *extra[:1], *extra[1:]]).boats == 1  # one boat: as today


def test_bench_fleet_reads_a_failure_or_refuses_it(monkeypatch):
    import importlib.util

    from support.nodes import ROOT

    spec = importlib.util.spec_from_file_location("bench_fleet", ROOT / "scripts/bench_fleet.py")
    monkeypatch.syspath_prepend(str(ROOT / "scripts"))  # its benchref
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    assert bench.parse_failure("2@120") == {2: (120.0, "follower")}
    assert bench.parse_failure("1@0:thrusters") == {1: (0.0, "thrusters")}
    for bad in ("2", "x@1", "2@-1", "5@10", "2@inf", "2@10:sunk", "@"):
        with pytest.raises(ValueError, match="--fail-boat"):
            bench.parse_failure(bad)
    # "Noticed within 5 s": 5.0 s after (in floats 5.000000000000007) meets it, 5.01 does not.
    assert 66.9 - 61.9 > 5.0 and not bench._late(66.9 - 61.9, 5.0) and not bench._late(4.99, 5.0)
    assert bench._late(5.01, 5.0)


def test_mission_sh_reads_the_boat_to_kill_or_refuses_it(capsys):
    from usv_bringup.fleet_run import parse_kill
    from usv_bringup.mission_runner import parse_args

    assert parse_kill("2@60", 3) == ("boat2", 60.0, "follower") and parse_kill(None, 2) is None
    assert parse_kill("1@5.5:thrusters", 2) == ("boat1", 5.5, "thrusters")
    for bad in ("3@10", "0@10", "2", "x@1", "2@-1", "2@nan", "2@inf", "@", "2@10:sunk"):
        with pytest.raises(ValueError, match="--fail-boat"):
            parse_kill(bad, 2)
    with pytest.raises(SystemExit) as exc:
        parse_args(["--fail-boat", "1@10"])  # one boat: nobody to take its lanes
    assert exc.value.code == 2
    assert "--fail-boat needs --boats" in capsys.readouterr().err.strip().splitlines()[-1]
    assert parse_args(["--boats", "2", "--fail-boat", "2@30"]).fail_boat == "2@30"


def test_the_coordinators_log_gives_the_failed_boats_and_reroutes(tmp_path):
    from usv_bringup.fleet_run import coordinator_events

    log = tmp_path / "stack.log"
    log.write_text(
        "[ERROR] [1.0] [fleet_coordinator]: boat2: failed (no follower status for 2.1 s)\n"
        "[WARN] [2.0] [fleet_coordinator]: boat1: routed round the failed hull (3.5 m clear)\n"
        "[WARN] [3.0] [fleet_coordinator]: boat1: routed round the failed hull (3.5 m clear)\n"
        "[WARN] [9.0] [fleet_coordinator]: boat1: going back for lanes skipped round a failed "
        "hull (now clear of it), 40 m to go\n"
    )
    events = {"failed_boats": ["boat2"], "reroutes": 2, "revisits": 1}
    assert coordinator_events(log) == events
    none = {"failed_boats": [], "reroutes": 0, "revisits": 0}
    assert coordinator_events(tmp_path / "none.log") == none


def test_cleanable_after_a_failure_leaves_out_what_the_3_m_rule_keeps_boats_from():
    from shapely.geometry import LineString, Point

    from usv_bringup.fleet_evaluate import fleet_swept_fraction, unreachable_round
    from usv_planner.api import reachable_area
    from usv_planner.mission import load_mission

    mission = load_mission(MISSIONS / "paper_lake.geojson")
    region = reachable_area(mission, mission.lane_spacing)
    assert unreachable_round(mission, []).is_empty
    # In open water: the disc within 3 m less half a lane (2 m) of the hull.
    inner = np.asarray(region.buffer(-2.5).representative_point().coords[0])
    disc = unreachable_round(mission, [inner])
    assert disc.area == pytest.approx(np.pi * 2.0**2, rel=0.02)
    assert disc.distance(Point(inner)) == 0.0 and disc.hausdorff_distance(Point(inner)) < 2.05
    # Off the lake (a hull adrift out of it): nothing is unreachable.
    far = np.asarray(mission.free_water.bounds[2:]) + 50.0
    assert unreachable_round(mission, [far]).is_empty
    # The swept share is then of the area less the disc: a track round it sweeps all of that.
    round_it = np.asarray(Point(inner).buffer(3.0).exterior.coords)
    near = region.intersection(Point(inner).buffer(4.0))
    assert fleet_swept_fraction(mission, [round_it], disc) > fleet_swept_fraction(
        mission, [round_it]
    )
    assert near.difference(disc).difference(LineString(round_it).buffer(1.0)).area < 0.01


def test_cross_track_is_measured_from_the_plan_in_force_at_each_instant():
    from types import SimpleNamespace

    from usv_bringup.fleet_evaluate import _cross_track
    from usv_control.path import polyline_cross_track

    first = np.array([[0.0, 0.0], [10.0, 0.0]])
    second = np.array([[0.0, 5.0], [10.0, 5.0]])  # a new way from sim 10 s on
    run = SimpleNamespace(plans=[(0.0, first), (10.0, second)], plan_xy=second)
    t = np.array([1.0, 9.0, 11.0, 20.0])
    xy = np.array([[1.0, 0.1], [9.0, -0.1], [3.0, 5.2], [8.0, 4.8]])
    cte = np.abs(_cross_track(run, t, xy, polyline_cross_track))
    assert cte == pytest.approx([0.1, 0.1, 0.2, 0.2], abs=1e-9)
