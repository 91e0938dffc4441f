"""The avoidance layer without ROS: scans with NaN/inf, and closed loops (hull, lidar, obstacles,
follower + avoidance) past a static buoy, a head-on boat, a boat from behind, by the shore, and
a blocked path that is skipped."""

from __future__ import annotations

import json
import math
import types

import numpy as np
import pytest
import shapely

import usv_bringup.obstacle_run as orun
from usv_common.water import WaterMap
from usv_control.avoidance import STILL_SCANS, Avoidance, AvoidanceConfig, scan_points
from usv_sim.obstacles import Obstacle

LONG = WaterMap(np.array([[-60.0, -30.0], [400.0, -30.0], [400.0, 30.0], [-60.0, 30.0]]))
OPEN = WaterMap(np.array([[-20.0, -30.0], [120.0, -30.0], [120.0, 30.0], [-20.0, 30.0]]))


def _plan(path):
    mission = types.SimpleNamespace(home=np.asarray(path[0], float))
    return types.SimpleNamespace(path=np.asarray(path, float), mission=mission, lane_spacing=2.0)


def _run(monkeypatch, water, obstacles, path=((0.0, 0.0), (80.0, 0.0)), **kw):
    monkeypatch.setattr(orun, "swept_fraction", lambda mission, track: 0.0)  # no planner here
    monkeypatch.setattr(orun, "reachable_swept", lambda *args: 0.0)
    return orun.run_mission(_plan(path), water, obstacles, reclean=False, time_limit=300, **kw)


def test_nan_and_inf_ranges_are_no_return():
    r = np.array([np.nan, np.inf, -np.inf, 5.0, 0.1, 40.0], np.float32)
    pts = scan_points(r, -math.pi, math.pi / 3, 0.3, 30.0)
    assert pts.shape == (1, 2)
    av = Avoidance(AvoidanceConfig())
    av.observe(0.0, scan_points(np.full(720, np.nan), -math.pi, math.radians(0.5), 0.3, 30.0),
               (0.0, 0.0, 0.0))  # fmt: skip
    out = av.step(0.05, np.zeros(2), np.array([0.5, 0.0]), np.array([0.5, 0.0]), 0.0, 0.0)
    assert not out.active and np.array_equal(out.velocity, [0.5, 0.0]) and out.yaw == 0.0


@pytest.mark.parametrize(
    "obstacle",
    [
        Obstacle("buoy", "buoy", 0.5, 30.0, 0.0),
        Obstacle("boat", "boat", 1.2, 70.0, 0.0, -1.5, 0.0),  # head-on
        Obstacle("boat", "boat", 1.2, -15.0, 0.5, 2.0, 0.0),  # overtaking from behind
    ],
    ids=["static", "head_on", "from_behind"],
)
def test_keeps_clearance_and_rejoins_the_path(monkeypatch, obstacle):
    # A lake long enough that the boat does not bounce off the far shore and come back: each
    # case is one encounter.
    r = _run(monkeypatch, LONG, [obstacle])
    assert r["completed"] and r["collisions"] == 0, r["closest_approach"]
    assert r["min_obstacle_clearance_m"] >= 2.0, r["closest_approach"]
    assert r["avoidance_events"] >= 1
    if obstacle.kind == "buoy":  # one encounter, one event (debounced)
        assert r["avoidance_events"] == 1
    assert abs(r["track"][-1, 1]) < 0.3  # back on the path at its end
    if obstacle.vx < 0.0:  # head-on: both turn to starboard, i.e. to -y on a path to +x
        first_pass = r["track"][: int(40.0 / 0.05)]
        assert first_pass[:, 1].min() < -1.5 and first_pass[:, 1].max() < 0.5


def test_never_leaves_the_water_while_avoiding(monkeypatch):
    # Shore 3 m left of the path: the way round the buoy is to starboard only.
    narrow = WaterMap(np.array([[-20.0, -30.0], [120.0, -30.0], [120.0, 3.0], [-20.0, 3.0]]))
    r = _run(monkeypatch, narrow, [Obstacle("buoy", "buoy", 0.5, 30.0, 0.0)])
    assert r["completed"] and r["min_obstacle_clearance_m"] >= 2.0
    assert narrow.free(r["track"], 0.5).all()


def test_a_vessel_overtaking_in_a_narrow_channel_is_let_past_on_the_side_with_room(monkeypatch):
    # Encounter seed 1070's second meeting: a 1.5 m boat overtakes from astern at 1.8 m/s,
    # 2.2 m to starboard of the lane, in a channel 5.4 m wide to the south and 7 m to the
    # north. The side of an object is the side it passes on, astern as ahead. (Counted from
    # where it is now, the overtaker astern-right was on the left of a turn to port, whose
    # side the closed-side check then ruled out: the boat squeezed to starboard, 0.88 m.)
    monkeypatch.setattr(orun, "swept_fraction", lambda mission, track: 0.0)
    monkeypatch.setattr(orun, "reachable_swept", lambda *args: 0.0)
    channel = WaterMap(np.array([[-60.0, -5.4], [400.0, -5.4], [400.0, 7.0], [-60.0, 7.0]]))
    boat = Obstacle("boat", "boat", 1.46, -25.0, -2.2, 1.8, 0.08)
    plan = _plan(((0.0, 0.0), (80.0, 0.0)))
    r = orun.run_mission(plan, channel, [boat], reclean=False, time_limit=45.0)
    assert r["collisions"] == 0 and r["min_obstacle_clearance_m"] >= 2.0, r["closest_approach"]
    assert channel.free(r["track"], 0.5).all()
    assert r["track"][:, 1].min() > -1.0  # it never crossed the overtaker's track


# swimmer, head-on, crossing, mix; 1070: a boat head-on in a channel with no room to starboard
# of it (passed to port, early), then overtaking from astern (0.94 m before)
@pytest.mark.parametrize("seed", [901, 902, 903, 906, 1070])
def test_seeded_encounters_keep_clearance(seed):
    # Seeded kinds the hand-made cases above do not cover; the wider corpus (all kinds, many
    # seeds) is scripts/bench_obstacles.py --encounters N.
    r = orun.run_encounter(seed)
    assert r["completed"] and r["collisions"] == 0, (r["kind"], r["closest_approach"])
    assert r["min_obstacle_clearance_m"] >= 2.0, (r["kind"], r["closest_approach"])
    assert r["in_water"], r["kind"]
    assert abs(r["track"][-1, 1]) < 0.3  # back on the lane at its end


def test_encounter_scenes_are_seeded_and_varied():
    a, b = orun.encounter_scene(5), orun.encounter_scene(5)
    assert a.kind == b.kind and a.obstacles == b.obstacles
    kinds = {orun.encounter_scene(s).kind for s in range(len(orun.ENCOUNTERS))}
    assert kinds == set(orun.ENCOUNTERS)
    speeds = {"buoy": (0.0, 0.0), "swimmer": (0.3, 1.0), "boat": (1.0, 2.0), "log": (0.02, 0.15)}
    for s in range(40):
        scene = orun.encounter_scene(s)
        xy = np.array([[o.x, o.y] for o in scene.obstacles])
        assert scene.water.in_water(xy).all() and np.hypot(*xy.T).min() >= 14.9
        for o in scene.obstacles:
            speed = math.hypot(o.vx, o.vy)
            assert speeds[o.kind][0] - 1e-9 <= speed <= speeds[o.kind][1] + 1e-9, o


def test_blocked_path_is_skipped(monkeypatch):
    channel = WaterMap(np.array([[-20.0, -6.0], [120.0, -6.0], [120.0, 6.0], [-20.0, 6.0]]))
    wall = Obstacle("raft", "raft", 4.5, 30.0, 0.0)  # leaves 1.5 m either side: no way round
    cfg = AvoidanceConfig(blocked_time=15.0)
    r = _run(monkeypatch, channel, [wall], avoidance=cfg)
    # No way round and none past it: the boat waits at its clearance; the stretch is skipped.
    assert r["collisions"] == 0 and r["min_obstacle_clearance_m"] >= 2.0
    assert r["skipped_m"] > 8.0


def _longest_lane(plan) -> np.ndarray:
    """The plan's longest lane's points (map m)."""
    lanes = [plan.segment_points(g) for g in plan.segments if g.kind == "lane"]
    return max(lanes, key=lambda p: np.hypot(*(p[-1] - p[0])))


def test_skipped_stretch_is_replanned_by_the_planner():
    from support.nodes import PAPER_LAKE
    from usv_planner.api import plan_mission_file, swept_fraction

    plan = plan_mission_file(PAPER_LAKE)
    stretch = _longest_lane(plan)  # a lane skipped (headland laps and short lanes are tiny)
    again = orun.reclean_plan(plan, [stretch], plan.mission.home)
    assert again is not None and len(again.path) >= 2
    sub = again.mission
    assert swept_fraction(sub, again.path) >= 0.95  # the planner's own figure on the stretch


@pytest.mark.parametrize(
    "content, match",
    [
        ('{"type": "FeatureCollection", "features": [{"type": "Feature", "geometry": '
         '{"type": "Point", "coordinates": [0, 0]}, "properties": {"radius_m": NaN}}]}',
         "NaN is not valid JSON"),
        (None, "radius_m must be > 0"),
        ("random:x", "random:K"),
    ],
)  # fmt: skip
def test_mission_refuses_bad_obstacles_with_one_line(tmp_path, capsys, content, match):
    from support.nodes import ROOT
    from usv_bringup import mission_runner
    from usv_common.mission_header import read_header

    pond = ROOT / "tests" / "data" / "small_pond.geojson"
    if content is None:
        lon, lat = read_header(pond).home_lonlat
        point = {"type": "Point", "coordinates": [lon, lat]}
        feature = {"type": "Feature", "geometry": point, "properties": {"radius_m": -1}}
        content = json.dumps({"type": "FeatureCollection", "features": [feature]})
    spec = content
    if not content.startswith("random:"):
        spec = str(tmp_path / "obstacles.geojson")
        (tmp_path / "obstacles.geojson").write_text(content)
    code = mission_runner.main(["--mission", str(pond), "--out", str(tmp_path / "run"),
                                "--obstacles", spec])  # fmt: skip
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and match in err, err
    assert not (tmp_path / "run").exists() or not any((tmp_path / "run").iterdir())


def test_summary_counts_numbered_avoidance_events_and_skips():
    from usv_bringup.evaluate import obstacle_figures

    said = ["following the path", "avoiding (event 1): 1 object(s)", "following the path",
            "avoiding (event 1): 1 object(s)", "head-on vessel: giving way to starboard "
            "(event 2): 1 object(s)", "path blocked for 40 s: skipped 12.5 m (re-cleaned at "
            "the end)", "following the path"]  # fmt: skip
    run = types.SimpleNamespace(
        status_messages=list(enumerate(said)), track={"ground_truth": []}, obstacles=[],
        truth_yaw=[],
    )  # fmt: skip
    out = obstacle_figures(run)
    assert out["avoidance_events"] == 2 and out["skipped_m"] == 12.5


def _crosses_land(water: WaterMap, a: np.ndarray, b: np.ndarray) -> bool:
    t = np.linspace(0.0, 1.0, 400)[:, None]
    return not water.in_water(a + t * (b - a)).all()


def test_a_skip_behind_an_island_is_replanned_round_it_never_across():
    from support.nodes import MISSIONS
    from usv_common.water import read_water
    from usv_planner.api import plan_mission_file

    lake = MISSIONS / "04_island_hole.geojson"
    _, water = read_water(lake)
    plan = plan_mission_file(lake)
    lanes = [plan.segment_points(g) for g in plan.segments if g.kind == "lane"]
    # The boat at a lane's end, the lane it skipped across the island from there.
    start, lane = next(
        (a[0], b)
        for a in lanes
        for b in reversed(lanes)
        if _crosses_land(water, a[0], 0.5 * (b[0] + b[-1]))
    )
    again = orun.reclean_plan(plan, [lane], start)
    assert again is not None and np.hypot(*(again.path[0] - start)) < 1.0
    seg = np.diff(again.path, axis=0)
    steps = np.maximum(np.ceil(np.hypot(*seg.T) / 0.2), 1).astype(int)
    legs = zip(again.path[:-1], seg, steps, strict=True)
    dense = np.vstack([a + np.linspace(0.0, 1.0, n + 1)[:, None] * d for a, d, n in legs])
    assert water.in_water(dense).all()  # the transit goes round the island, never across


class _Status:
    STATE_FOLLOWING, STATE_HOLDING = 1, 2

    def __init__(self, done: bool, message: str = "") -> None:
        self.done = done
        self.state = self.STATE_HOLDING if done else self.STATE_FOLLOWING
        self.message = message or ("end of path: holding" if done else "following")


def test_the_runner_hands_the_missed_stretches_to_the_follower_once():
    from support.nodes import PAPER_LAKE
    from usv_bringup.reclean_runner import RecleanDriver
    from usv_planner.api import plan_mission_file

    plan = plan_mission_file(PAPER_LAKE)
    sent, said = [], []
    driver = RecleanDriver(plan, lambda p, t: sent.append((p, t)), said.append)
    # The track: the whole path, but its longest lane driven 3 m off to its side (a detour).
    lanes = [g for g in plan.segments if g.kind == "lane"]
    lane = max(lanes, key=lambda g: np.hypot(*(plan.path[g.end] - plan.path[g.start])))
    a, b = plan.path[lane.start], plan.path[lane.end]
    side = np.array([-(b - a)[1], (b - a)[0]]) / np.hypot(*(b - a))
    for k, point in enumerate(plan.path):
        if lane.start <= k <= lane.end:
            point = point + 3.0 * side
        driver.track.add(*point)
    driver.step(_Status(False), 10.0)
    assert driver.phase == "cleaning" and not sent
    driver.step(_Status(True), 20.0)
    assert driver.phase == "sent" and len(sent) == 1 and driver.recleaned_m > 0.0
    driver.step(_Status(True), 25.0)  # the follower has not taken it yet: no end, no resend
    assert driver.phase == "sent" and len(sent) == 1 and not driver.finished
    driver.step(_Status(True), 60.0)  # not taken within SEND_TIMEOUT_S: sent again
    assert len(sent) == 2
    driver.step(_Status(False), 61.0)
    driver.step(_Status(True), 200.0)
    assert driver.finished and len(sent) == 2


def test_a_runner_that_looks_seldom_neither_resends_nor_runs_out_of_time():
    # A starved runner (load 22, nice 19): planning the re-clean took 110 wall s, 1,400 sim s at
    # the factor of 13; it then looked only when the follower had done the re-clean.
    from support.nodes import PAPER_LAKE
    from usv_bringup.reclean_runner import SEND_TIMEOUT_S, RecleanDriver
    from usv_planner.api import plan_mission_file

    plan = plan_mission_file(PAPER_LAKE)
    sent, said = [], []
    driver = RecleanDriver(plan, lambda p, t: sent.append(p), said.append)
    lanes = [g for g in plan.segments if g.kind == "lane"]
    skipped = {k for g in lanes[:2] for k in range(g.start, g.end + 1)}
    for k, point in enumerate(plan.path):
        if k not in skipped:
            driver.track.add(*point)
    end = _Status(True)
    end.path_length = 250.0
    driver.step(end, 300.0)
    assert driver.phase == "sent" and len(sent) == 1
    driver.step(end, 1700.0)  # the first look after planning: no resend, the hold is counted
    assert len(sent) == 1 and driver.planning_hold_s == 1400.0
    assert driver.extra_time_s == driver.recleaned_m / 0.25 + 300.0 + 1400.0
    redone = _Status(True)
    redone.path_length = 49.9  # another path, done: the re-clean was followed in between
    driver.step(redone, 1700.0 + 0.5 * SEND_TIMEOUT_S)
    assert "re-clean round 1 done" in said and not any("has not taken" in m for m in said)
    assert len(sent) == driver.rounds  # a second round is a new plan, never round 1 again


def test_the_runner_ends_at_once_when_nothing_was_missed():
    from support.nodes import PAPER_LAKE
    from usv_bringup.reclean_runner import RecleanDriver
    from usv_planner.api import plan_mission_file

    plan = plan_mission_file(PAPER_LAKE)
    sent = []
    driver = RecleanDriver(plan, lambda p, t: sent.append(p), lambda text: None)
    for x, y in plan.path:
        driver.track.add(x, y)
    driver.track.add(math.nan, 0.0)  # a bad reading is not a point of the track
    driver.step(_Status(True), 20.0)
    assert driver.finished and not sent and driver.recleaned_m == 0.0


def test_a_planner_fault_in_the_reclean_ends_the_run_with_the_reason(monkeypatch):
    import usv_bringup.reclean_runner as rr

    def broken(*args, **kwargs):
        raise KeyError((23, 31))  # a planner fault seen on a re-clean region (pond seed 1801)

    monkeypatch.setattr(rr, "reclean_round", broken)
    said = []
    driver = rr.RecleanDriver(None, lambda p, t: None, said.append)
    driver.track.add(0.0, 0.0)
    driver.track.add(1.0, 0.0)
    driver.step(_Status(True), 20.0)
    assert driver.finished and "KeyError" in driver.error and "not planned" in said[-1]


def _buoy_scans(av, centre, radius, times, pose=(0.0, 0.0, 0.0), velocity=(0.0, 0.0)):
    from usv_sim.lidar import LidarConfig, LidarModel

    cfg = LidarConfig(range_noise_std=0.0, dropout_probability=0.0)
    lidar = LidarModel(cfg, None)
    for t in times:
        c = np.asarray(centre, float) + np.asarray(velocity, float) * t
        ranges = lidar.scan(*pose, c[None, :], np.array([radius]))
        pts = scan_points(ranges, cfg.angle_min, cfg.angle_increment, cfg.range_min,
                          cfg.range_max)  # fmt: skip
        av.observe(t, pts, pose)


def test_still_objects_are_remembered_moving_ones_are_not():
    av = Avoidance(AvoidanceConfig())
    _buoy_scans(av, (8.0, 2.0), 0.5, np.arange(0.0, 5.0, 0.1))
    still = av.still_objects()
    assert len(still) == 1 and np.hypot(*(still[0, :2] - [8.0, 2.0])) < 0.3
    assert 0.3 <= still[0, 2] <= 0.8
    swimmer = Avoidance(AvoidanceConfig())
    _buoy_scans(swimmer, (8.0, -6.0), 0.4, np.arange(0.0, 5.0, 0.1), velocity=(0.0, 0.8))
    assert len(swimmer.still_objects()) == 0


def test_the_blocked_clock_counts_along_one_path():
    # Blocked by a buoy dead ahead for longer than blocked_time: a skip, unless the path
    # changed in between (a new path's progress starts again at 0 m: not "no progress").
    def blocked_after(new_path: bool) -> bool:
        av = Avoidance(AvoidanceConfig(blocked_time=1.0))
        path_a, path_b = object(), object()
        av.follow_path(path_a)
        skip = False
        for k, t in enumerate(np.arange(0.0, 2.0, 0.1)):
            _buoy_scans(av, (4.5, 0.0), 0.5, [t])
            if new_path and k == 8:
                av.follow_path(path_b)
            out = av.step(t, np.zeros(2), np.zeros(2), np.array([0.5, 0.0]), 0.0, 10.0)
            assert out.active
            skip = skip or (out.skip and k < 15)
        return skip

    assert blocked_after(new_path=False)
    assert not blocked_after(new_path=True)


def test_a_reclean_plan_keeps_clear_of_still_objects():
    from support.nodes import PAPER_LAKE
    from usv_planner.api import plan_mission_file

    plan = plan_mission_file(PAPER_LAKE)
    lane = _longest_lane(plan)  # a buoy on it
    buoy = 0.5 * (lane[0] + lane[-1])
    keep = 4.0
    circles = np.array([[buoy[0], buoy[1], keep]])
    again = orun.reclean_plan(plan, [lane], plan.mission.home, circles)
    assert again is not None and len(again.path) >= 2
    seg = np.diff(again.path, axis=0)
    steps = np.maximum(np.ceil(np.hypot(*seg.T) / 0.1), 1).astype(int)
    legs = zip(again.path[:-1], seg, steps, strict=True)
    dense = np.vstack([a + np.linspace(0.0, 1.0, n + 1)[:, None] * d for a, d, n in legs])
    assert np.hypot(*(dense - buoy).T).min() >= keep - 0.05  # lanes and transits keep clear
    # ... and the lane's two ends, either side of the buoy, are both re-cleaned.
    for end in (lane[0], lane[-1]):
        if np.hypot(*(end - buoy)) > keep + 2.0:
            assert np.hypot(*(dense - end).T).min() < 2.0


def test_scans_of_the_mapped_shore_alone_make_no_track():
    # Why a run may skip casting scans while no obstacle is within the lidar's range: the
    # shore's and islands' returns are the map, dropped by the layer.
    from support.nodes import PAPER_LAKE
    from usv_common.water import read_water
    from usv_planner.api import plan_mission_file
    from usv_sim.lidar import LidarConfig, LidarModel

    _, water = read_water(PAPER_LAKE)
    plan = plan_mission_file(PAPER_LAKE)
    cfg = LidarConfig()
    lidar = LidarModel(cfg, water, seed=3)
    av = Avoidance(AvoidanceConfig(), water)
    none = np.zeros((0, 2))
    for k, (x, y) in enumerate(plan.path[:: max(len(plan.path) // 60, 1)]):
        yaw = 0.3 * k
        pts = scan_points(lidar.scan(x, y, yaw, none, np.zeros(0)), cfg.angle_min,
                          cfg.angle_increment, cfg.range_min, cfg.range_max)  # fmt: skip
        av.observe(0.1 * k, pts, (x, y, yaw))
        assert not av.tracker.tracks, (x, y)


def test_a_path_that_keeps_clear_of_a_still_buoy_is_followed_round_it():
    # A lane ends 4.5 m short of a buoy's centre and turns back (a re-clean lane planned round
    # it): Psi's straight run over the whole horizon enters the keep-out (3.6 m round the
    # centre), the path does not. Given the path, Psi stands; without it, the layer steps in.
    buoy = np.array([9.5, 1.0])
    turn = np.linspace(-0.5 * math.pi, 0.5 * math.pi, 15)
    path = np.vstack([
        np.column_stack([np.linspace(0.0, 4.0, 9), np.zeros(9)]),
        np.column_stack([4.0 + np.cos(turn), 1.0 + np.sin(turn)]),
        np.column_stack([np.linspace(4.0, 0.0, 9), np.full(9, 2.0)]),
    ])  # fmt: skip
    assert np.hypot(*(path - buoy).T).min() > 3.9
    position, desired = np.zeros(2), np.array([0.6, 0.0])

    def active(ahead) -> bool:
        av = Avoidance(AvoidanceConfig())
        _buoy_scans(av, buoy, 0.5, np.arange(0.0, 1.0, 0.1))
        return av.step(1.0, position, desired, desired, 0.0, 0.0, path_ahead=ahead).active

    assert not active(path) and active(None)
    # A path into the keep-out is avoided, given or not.
    assert active(np.column_stack([np.linspace(0.0, 9.0, 19), np.linspace(0.0, 1.0, 19)]))


def test_the_missed_region_is_what_the_track_left_unswept_not_the_slivers():
    from support.nodes import PAPER_LAKE
    from usv_planner.api import plan_mission_file

    plan = plan_mission_file(PAPER_LAKE)
    w = plan.lane_spacing
    # The obstacle-free mission's path leaves only slivers (corners): nothing to re-clean.
    assert orun.missed_region(plan.mission, plan.path, w) == []
    # Its longest lane driven 3 m off to one side (a detour): that lane's swath is missed,
    # and so is nothing else.
    lanes = [g for g in plan.segments if g.kind == "lane"]
    lane = max(lanes, key=lambda g: np.hypot(*(plan.path[g.end] - plan.path[g.start])))
    a, b = plan.path[lane.start], plan.path[lane.end]
    side = np.array([-(b - a)[1], (b - a)[0]]) / np.hypot(*(b - a))
    track = plan.path.copy()
    track[lane.start : lane.end + 1] += 3.0 * side
    pieces = orun.missed_region(plan.mission, track, w)
    assert pieces
    middle = shapely.Point(0.5 * (a + b))
    assert any(p.distance(middle) < 0.5 * w for p in pieces)
    assert sum(p.area for p in pieces) < 1.2 * w * np.hypot(*(b - a))
    # Re-planned, it is swept again.
    again = orun.reclean_after(plan, track, track[-1])
    assert again is not None
    assert orun.missed_region(plan.mission, np.vstack([track, again.path]), w) == []


def test_the_runner_replans_what_a_round_missed_while_the_missed_area_shrinks():
    from support.nodes import PAPER_LAKE
    from usv_bringup.reclean_runner import RecleanDriver
    from usv_planner.api import plan_mission_file, swept_fraction

    plan = plan_mission_file(PAPER_LAKE)
    sent = []
    driver = RecleanDriver(plan, lambda p, t: sent.append(p), lambda text: None)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(plan.path, axis=0).T))])
    for point in plan.path[s <= 0.8 * s[-1]]:  # the path's last fifth skipped
        driver.track.add(*point)
    driver.step(_Status(True), 20.0)
    assert driver.phase == "sent" and driver.rounds == 1
    missed = [driver.missed_m2]
    # The boat drives the first round's plan but for its last half (skipped again).
    path = sent[0].path
    for point in path[: len(path) // 2]:
        driver.track.add(*point)
    driver.step(_Status(False), 30.0)
    driver.step(_Status(True), 200.0)
    assert driver.rounds == 2 and len(sent) == 2 and driver.missed_m2 < missed[-1]
    # Each later round driven in full: it ends when nothing is left or nothing is gained.
    t = 200.0
    while not driver.finished:
        missed.append(driver.missed_m2)
        for point in sent[-1].path:
            driver.track.add(*point)
        driver.step(_Status(False), t + 10.0)
        driver.step(_Status(True), t + 200.0)
        t += 200.0
    assert driver.rounds <= orun.RECLEAN_ROUNDS and missed == sorted(missed, reverse=True)
    assert swept_fraction(plan.mission, driver.track.xy) >= 0.985


def test_a_buoy_seen_still_is_kept_the_still_margin_off_not_the_full_one():
    # A lane passing a buoy between the two keep-outs: followed once the buoy has been seen
    # still (its place is known), avoided while it is new.
    cfg = AvoidanceConfig(still_margin=0.3)
    lateral = 0.5 + 0.5 * (cfg.keep_out + cfg.still_keep_out)
    path = np.column_stack([np.linspace(0.0, 12.0, 25), np.zeros(25)])

    def acts(scans: int) -> bool:
        av = Avoidance(cfg)
        _buoy_scans(av, (6.0, lateral), 0.5, 0.1 * np.arange(scans))
        t = 0.1 * scans
        out = av.step(t, np.zeros(2), np.zeros(2), np.array([0.5, 0.0]), 0.0, 0.0, path)
        return out.active

    assert acts(2)
    assert not acts(STILL_SCANS + 5)


def _square_mission(side: float = 40.0, safety: float = 1.0, width: float = 2.0):
    from usv_planner.mission import Mission

    water = shapely.box(0.0, 0.0, side, side)
    return Mission("square", None, width, np.array([2.0, 2.0]), water, (water,), (), water,
                   safety_distance=safety)  # fmt: skip


@pytest.mark.parametrize("safety", [1.0, 0.6])  # shipped (= half the width), and under it
def test_reachable_round_a_buoy_takes_out_only_what_the_clearance_forbids(safety):
    from usv_planner.api import reachable_area

    mission = _square_mission(safety=safety)
    w, clearance = 2.0, 2.0
    buoy = Obstacle("buoy", "buoy", 0.5, 20.0, 20.0)
    forbidden = orun.forbidden_radius(buoy.radius, clearance)
    assert forbidden == pytest.approx(0.5 + 2.0 + 0.32)  # radius + clearance + half the beam
    # A hull abeam of the buoy with its centre that far off keeps exactly the clearance.
    gap = orun.hull_clearance(20.0, 20.0 - forbidden, 0.0, np.array([[20.0, 20.0]]),
                              np.array([0.5]))  # fmt: skip
    assert gap[0] == pytest.approx(clearance)
    # Without obstacles it is the mission's reachable area; with the buoy, that area less the
    # disc the swath cannot reach from outside the forbidden one (forbidden - w/2): no more.
    assert orun.clearance_reachable(mission, np.zeros((0, 3)), w).area == pytest.approx(
        reachable_area(mission, w).area
    )
    region = orun.clearance_reachable(mission, np.array([[20.0, 20.0, forbidden]]), w)
    lost = reachable_area(mission, w).area - region.area
    assert lost == pytest.approx(math.pi * (forbidden - 0.5 * w) ** 2, rel=5e-3)  # 64-gons
    # A track that laps the buoy at the forbidden radius, hull abeam, sweeps all of what is
    # reachable near it: the figure there is 1.
    a = np.linspace(0.0, 2.0 * math.pi, 721)
    lap = np.column_stack([20.0 + forbidden * np.cos(a), 20.0 + forbidden * np.sin(a)])
    near = region.intersection(shapely.Point(20.0, 20.0).buffer(forbidden + 0.5 * w - 0.05))
    swept = shapely.LineString(lap).buffer(0.5 * w).intersection(near).area
    assert swept == pytest.approx(near.area, rel=1e-3)
    # Scoring: a moving obstacle takes nothing out; the static one its disc only.
    boat = Obstacle("boat", "boat", 1.2, 5.0, 5.0, 1.0, 0.0)
    field = types.SimpleNamespace(obstacles=[buoy, boat])
    track = np.vstack([lap, [[20.0, 20.0 - forbidden]]])
    fraction = orun.reachable_swept(mission, track, field, clearance)
    lap_swept = shapely.LineString(lap).buffer(0.5 * w).intersection(region).area
    assert fraction == pytest.approx(lap_swept / region.area, rel=1e-3)


@pytest.mark.parametrize(
    "south, north, boat",
    [
        (-5.4, 6.4, Obstacle("boat", "boat", 1.25, 100.0, 3.0, -1.5, -0.13)),
        (-5.8, 6.0, Obstacle("boat", "boat", 1.4, 100.0, 3.3, -1.7, -0.15)),
    ],
    ids=["wide_north", "tight"],
)
def test_a_head_on_boat_drifting_to_starboard_in_a_channel_is_passed_where_there_is_room(
    monkeypatch, south, north, boat
):
    # A narrow channel (11-12 m) and a boat head-on that drifts across the lane to our
    # starboard side: neither side has room for the full keep-out where it comes abeam, and
    # passing it to starboard anyway squeezed the boat against the south shore (1.36 m and
    # 0.80 m of it before): the side with more room is taken.
    channel = WaterMap(np.array([[-30.0, south], [200.0, south], [200.0, north], [-30.0, north]]))
    r = _run(monkeypatch, channel, [boat], path=((0.0, 0.0), (90.0, 0.0)))
    assert r["completed"] and r["collisions"] == 0, r["closest_approach"]
    assert r["min_obstacle_clearance_m"] >= 2.0, r["closest_approach"]
    assert channel.free(r["track"], 0.5).all()


def test_a_buoy_in_a_channel_is_passed_when_the_boat_is_off_the_lane(monkeypatch):
    # A buoy 0.4 m off the lane in a 10.4 m channel: there is room on either side, but with
    # the boat off the lane the field's velocity leans back toward it, and the sides checked
    # along that slant both ran into the shore: the boat waited beside the buoy for good.
    channel = WaterMap(np.array([[-30.0, -5.1], [200.0, -5.1], [200.0, 5.3], [-30.0, 5.3]]))
    buoy = Obstacle("buoy", "buoy", 0.5, 45.0, 0.45)
    r = _run(monkeypatch, channel, [buoy], path=((0.0, 0.0), (90.0, 0.0)))
    assert r["completed"] and r["collisions"] == 0, r["closest_approach"]
    assert r["min_obstacle_clearance_m"] >= 2.0, r["closest_approach"]
    assert channel.free(r["track"], 0.5).all() and abs(r["track"][-1, 1]) < 0.3
