"""Sharing a plan among boats (usv_planner.fleet): the exact split against brute force, and
whole plans shared with every lane swept once, each boat from and back to its own home."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from planner_helpers import mission_doc, rect, write
from shapely.geometry import LineString, Point
from shapely.ops import substring

from support.nodes import MISSIONS
from usv_planner import fleet
from usv_planner.api import plan_mission, plan_mission_file
from usv_planner.mission import load_mission


def _random_instance(rng: np.random.Generator, n: int, m: int):
    """Items along a random tour: start/end times and home <-> item costs, seeded."""
    durations = rng.uniform(5.0, 60.0, m)
    gaps = rng.uniform(0.0, 20.0, m)
    t_start = np.cumsum(gaps + np.concatenate(([0.0], durations[:-1])))
    t_end = t_start + durations
    go = rng.uniform(0.0, 80.0, (n, m))
    back = rng.uniform(0.0, 80.0, (n, m))
    return go, back, t_start, t_end


def _brute_force(go, back, t_start, t_end) -> float:
    """Every cut of the tour into at most N contiguous runs, every assignment to boats."""
    n, m = go.shape
    best = np.inf
    for cuts in itertools.combinations_with_replacement(range(m + 1), n - 1):
        bounds = (0, *cuts, m)
        runs = [(bounds[i], bounds[i + 1]) for i in range(n) if bounds[i + 1] > bounds[i]]
        for boats in itertools.permutations(range(n), len(runs)):
            span = max(
                go[k, a] + t_end[b - 1] - t_start[a] + back[k, b - 1]
                for k, (a, b) in zip(boats, runs, strict=True)
            )
            best = min(best, span)
    return best


@pytest.mark.parametrize("seed", range(40))
def test_split_equals_brute_force_optimum(seed):
    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(1, 4)), int(rng.integers(1, 8))
    go, back, ts, te = _random_instance(rng, n, m)
    value, runs = fleet.split_tour(fleet.block_costs(go, back, ts, te))
    assert value == pytest.approx(_brute_force(go, back, ts, te), abs=1e-9)
    # The runs cover the items once, in order, one per boat, and their cost is the value.
    assert [a for _, a, _ in runs][0] == 0 and runs[-1][2] == m
    assert all(runs[i][2] == runs[i + 1][1] for i in range(len(runs) - 1))
    assert len({k for k, _, _ in runs}) == len(runs)
    spans = [go[k, a] + te[b - 1] - ts[a] + back[k, b - 1] for k, a, b in runs]
    assert max(spans) == pytest.approx(value)


def test_more_boats_never_make_it_later():
    rng = np.random.default_rng(7)
    go, back, ts, te = _random_instance(rng, 4, 30)
    spans = [fleet.split_tour(fleet.block_costs(go[:n], back[:n], ts, te))[0] for n in (1, 2, 3, 4)]
    assert all(b <= a + 1e-9 for a, b in zip(spans, spans[1:], strict=False))


def _check_share(plan, share, homes):
    lanes = fleet.lane_items(plan)
    swept = sorted(i for b in share.boats for i in range(*b.lanes))
    assert swept == list(range(len(lanes)))  # every lane once
    space = plan.mission.free_water.buffer(-plan.mission.safety_distance + 0.05)
    for boat, home in zip(share.boats, homes, strict=True):
        assert np.allclose(boat.path[0], home) and np.allclose(boat.path[-1], home)
        if boat.lanes[1] > boat.lanes[0]:
            assert space.buffer(0.05).covers(LineString(boat.path[1:-1]))
            kinds = {s.kind for s in boat.segments}
            assert "lane" in kinds and boat.segments[0].kind == "transit"
            for s in boat.segments:  # segment indices run along the boat's own path
                pts = boat.path[s.start : s.end + 1]
                assert np.hypot(*np.diff(pts, axis=0).T).sum() == pytest.approx(s.length, rel=1e-6)
    assert share.makespan_s == pytest.approx(max(b.duration_s for b in share.boats))


def test_share_of_a_plan_on_the_bundled_rectangle():
    plan = plan_mission_file(MISSIONS / "01_convex_rect.geojson")
    spans = {}
    for n in (1, 2, 3):
        homes = fleet.home_points(plan, n)
        share = fleet.share_plan(plan, homes)
        _check_share(plan, share, homes)
        assert share.exact
        spans[n] = share.makespan_s
    # One boat: the plan itself (the same lanes, transits by the same free water).
    assert spans[1] == pytest.approx(plan.stats["duration_s"], rel=0.03)
    assert spans[2] < 0.65 * spans[1] and spans[3] < 0.5 * spans[1]


@pytest.mark.parametrize("seed", range(6))
def test_share_of_random_lakes_with_islands(tmp_path, seed):
    """Seeded lakes: targets and an island placed at random; homes on the south shore."""
    rng = np.random.default_rng(100 + seed)
    slots = [(-90.0, -35.0), (-30.0, 25.0), (30.0, 85.0)]  # disjoint columns
    targets = []
    for lo, hi in [slots[i] for i in sorted(rng.choice(3, int(rng.integers(1, 4)), False))]:
        x0, y0 = rng.uniform(lo, hi - 10.0), rng.uniform(-20.0, 10.0)
        targets.append(rect(x0, y0, min(hi, x0 + rng.uniform(10, 45)), y0 + rng.uniform(8, 30)))
    ix = rng.uniform(-60, 50)  # an island between home (0, -40) and the targets
    island = rect(ix, -34.0, ix + rng.uniform(4, 20), -27.0)
    doc = mission_doc(targets=targets, islands=[island], spacing=float(rng.uniform(2, 4)))
    mission = load_mission(write(tmp_path, doc))
    plan = plan_mission(mission)
    n = int(rng.integers(2, 5))
    homes = fleet.home_points(plan, n)
    share = fleet.share_plan(plan, homes)
    _check_share(plan, share, homes)
    one = fleet.share_plan(plan, homes[:1]).makespan_s
    assert share.makespan_s <= one + 1e-6


def test_home_points_are_apart_and_in_water():
    plan = plan_mission_file(MISSIONS / "01_convex_rect.geojson")
    homes = fleet.home_points(plan, 4)
    assert np.allclose(homes[0], plan.mission.home)
    gaps = [np.hypot(*(a - b)) for a, b in itertools.combinations(homes, 2)]
    assert min(gaps) >= fleet.HOME_SPACING_M - 1e-9
    assert all(plan.mission.free_water.covers(Point(h)) for h in homes)
    listed = fleet.home_points(plan, 2, listed=[homes[2], homes[3]])
    assert np.allclose(listed, homes[2:4])
    with pytest.raises(ValueError, match="boats must be"):
        fleet.home_points(plan, 5)


def test_usv_home_may_list_the_fleets_homes(tmp_path):
    """``usv.home`` as a list: boat k's home is the k-th (mission_header, the one reader)."""
    from planner_helpers import lonlat

    from usv_common.mission_header import MissionFileError, read_header

    spots = [(0.0, -40.0), (8.0, -40.0), (-8.0, -40.0)]
    doc = mission_doc()
    doc["usv"]["home"] = lonlat(spots)
    path = write(tmp_path, doc)
    header = read_header(path)
    assert header.homes.shape == (3, 2) and np.allclose(header.home, header.homes[0])
    plan = plan_mission(load_mission(path))
    homes = fleet.home_points(plan, 4)  # three listed, the fourth placed 5 m from the rest
    assert np.allclose(homes[:3], spots, atol=1e-3)
    assert min(np.hypot(*(homes[3] - h)) for h in homes[:3]) >= fleet.HOME_SPACING_M - 1e-9
    doc["usv"]["home"] = lonlat([(0.0, -40.0), (0.0, -60.0)])  # the second on land
    with pytest.raises(MissionFileError, match=r"usv.home\[1\] is not in the water"):
        load_mission(write(tmp_path, doc))
    doc["usv"]["home"] = lonlat(spots + spots)
    with pytest.raises(MissionFileError, match="lists 6 homes"):
        read_header(write(tmp_path, doc))


@pytest.mark.parametrize("seed", [1, 3])
def test_transits_keep_clear_of_the_other_boats_homes(tmp_path, seed):
    """A boat waiting at its home is an obstacle no start delay removes: every other boat's
    transits keep the schedule's distance from it (seeded ponds)."""
    from support.fleet_lakes import pond

    plan = plan_mission_file(pond(tmp_path / "pond.geojson", seed))
    for n in (2, 3):
        share = fleet.share_plan(plan, fleet.home_points(plan, n))
        keep = fleet.SEPARATION_M + fleet.SCHEDULE_MARGIN_M
        for boat in share.boats:
            for seg in (s for s in boat.segments if s.kind == "transit"):
                line = LineString(boat.path[seg.start : seg.end + 1])
                for other in share.boats:
                    if other.index != boat.index:
                        # (the discs are polygons: their chords lie 0.5 % inside)
                        assert line.distance(Point(other.home)) >= 0.99 * keep


@pytest.mark.parametrize(("seed", "boats"), [(0, 3), (1, 2), (4, 2)])
def test_a_failed_boats_unswept_lanes_go_to_the_others_clear_of_its_hull(tmp_path, seed, boats):
    from support.fleet_lakes import pond

    plan = plan_mission_file(pond(tmp_path / "pond.geojson", seed))
    share = fleet.share_plan(plan, fleet.home_points(plan, boats))
    lost = max(range(boats), key=lambda k: share.boats[k].lanes[1] - share.boats[k].lanes[0])
    boat = share.boats[lost]
    lane_segs = [s for s in boat.segments if s.kind == "lane"]
    half = lane_segs[len(lane_segs) // 2]
    waypoint = half.start  # on its middle lane: that one and the later ones are unswept
    hull = boat.path[half.start] + 0.3 * (boat.path[half.start + 1] - boat.path[half.start])
    progress = {k: (share.boats[k].home, 0) for k in range(boats)}  # the others not started
    progress[lost] = (hull, waypoint)
    r = fleet.reshare_failed(plan, share, lost, hull, progress)
    u, b = boat.lanes[0] + len(lane_segs) // 2, boat.lanes[1]
    assert r.lanes == tuple(range(u, b))
    lanes = fleet.lane_items(plan)
    assert r.cells == tuple(sorted({lanes[i].cell_id for i in range(u, b)}))
    assert lost not in r.boats and r.boats
    # Each new way sweeps the rest of the boat's own lanes, then some of u..b: u..b once in
    # all (less a lane wholly within the hull's disc, left unswept).
    taken = []
    for k, new in r.boats.items():
        ids = new.plan_lanes()
        assert len(ids) == sum(s.kind == "lane" for s in new.segments)
        assert ids[: len(share.boats[k].plan_lanes())] == share.boats[k].plan_lanes()
        taken += ids[len(share.boats[k].plan_lanes()) :]
    assert len(taken) == len(set(taken)) and set(taken) <= set(range(u, b))
    assert len(taken) >= b - u - 2
    water = plan.mission.free_water
    for k, new in r.boats.items():
        own = share.boats[k]
        assert np.allclose(new.path[0], own.home) and np.allclose(new.path[-1], own.home)
        # Its own lanes first, then the ones it took over, every new path clear of the hull
        # over the next DETOUR_AHEAD_M (farther on the hull may have drifted: KeepClear).
        near = substring(LineString(new.path), 0.0, fleet.DETOUR_AHEAD_M)
        assert near.distance(Point(hull)) >= 0.97 * fleet.FAILED_KEEP_M
        assert water.covers(LineString(new.path))
        assert new.segments[0].start == 0 and new.segments[-1].end == len(new.path) - 1
        assert all(
            a.end == c.start for a, c in zip(new.segments[:-1], new.segments[1:], strict=True)
        )
        lane_len = sum(s.length for s in new.segments if s.kind == "lane")
        own_len = sum(s.length for s in own.segments if s.kind == "lane")
        more = new.plan_lanes()[len(own.plan_lanes()) :]
        taken_len = sum(lanes[i].length for i in more)
        # Lanes through the hull's disc are cut round it: at most its diameter each is lost.
        assert lane_len >= own_len + taken_len - 2 * fleet.FAILED_KEEP_M * (b - u)
    # The rest of a boat's own path starts where it is; a finished boat's rest is that point.
    other = next(iter(r.boats))
    pts, segs = fleet.rest_of_sweep(share.boats[other], 10**6, np.array([1.0, 2.0]))
    assert pts.tolist() == [[1.0, 2.0]] and segs == []
    # Nothing left to sweep (it failed on its way home): nothing to give.
    done = fleet.reshare_failed(plan, share, lost, boat.home, {**progress, lost: (hull, 10**6)})
    assert done.boats == {} and done.lanes == ()


@pytest.mark.parametrize("seed", [0, 2])
def test_a_second_failure_gives_up_the_first_takers_own_lanes_and_those_it_took(tmp_path, seed):
    from support.fleet_lakes import pond

    plan = plan_mission_file(pond(tmp_path / "pond.geojson", seed), 1.0)
    share = fleet.share_plan(plan, fleet.home_points(plan, 3))
    working = [k for k in range(3) if share.boats[k].lanes[1] > share.boats[k].lanes[0]]
    assert len(working) == 3, [b.lanes for b in share.boats]
    first, taker_probe, _ = working
    boat = share.boats[first]
    lane_segs = [s for s in boat.segments if s.kind == "lane"]
    middle = lane_segs[len(lane_segs) // 2]
    hull = boat.path[middle.start]
    progress = {k: (share.boats[k].home, 0) for k in range(3)}
    progress[first] = (hull, middle.start)
    r1 = fleet.reshare_failed(plan, share, first, hull, progress)
    assert r1.boats
    now = fleet.FleetShare(
        [r1.boats.get(k, share.boats[k]) for k in range(3)], 0.0, share.lanes, True
    )
    # The boat that took the most over fails before it has swept any of its new way.
    second = max(r1.boats, key=lambda k: len(r1.boats[k].plan_lanes()))
    assert second != first and second in (taker_probe, working[2])
    taker = now.boats[second]
    at = taker.path[0]
    progress2 = {k: (now.boats[k].path[0], 0) for k in range(3) if k != first}
    r2 = fleet.reshare_failed(plan, now, second, at, progress2)
    # Everything it had left goes on: the rest of its own lanes and the ones it took over.
    assert r2.lanes == tuple(sorted(taker.plan_lanes()))
    assert set(taker.plan_lanes()) - set(share.boats[second].plan_lanes())  # it had taken some
    (third,) = [k for k in range(3) if k not in (first, second)]
    new = r2.boats[third]
    already = now.boats[third].plan_lanes()
    assert new.plan_lanes()[: len(already)] == already
    gone = set(r2.lanes) - set(new.plan_lanes())
    assert len(gone) <= 2, gone  # at most the lanes wholly within the hulls' discs
    water = plan.mission.free_water
    assert water.covers(LineString(new.path))
    assert np.allclose(new.path[-1], share.boats[third].home)


def _boat_on_a_lane(tmp_path):
    """Pond 0, two boats: (plan, the longer share, its middle lane, that lane's two ends)."""
    from support.fleet_lakes import pond

    plan = plan_mission_file(pond(tmp_path / "pond.geojson", 0))
    share = fleet.share_plan(plan, fleet.home_points(plan, 2))
    boat = max(share.boats, key=lambda b: b.length_m)
    lane_segs = [s for s in boat.segments if s.kind == "lane"]
    lane = lane_segs[len(lane_segs) // 2]
    return plan, boat, lane, boat.path[lane.start], boat.path[lane.end]


def test_a_way_is_routed_round_a_drifting_failed_hull_from_where_the_boat_is(tmp_path):
    plan, boat, lane, a, b = _boat_on_a_lane(tmp_path)
    at = a + 0.2 * (b - a)  # the boat, on its lane
    dead = a + 0.6 * (b - a) + np.array([0.0, 0.5])  # a dead hull drifting onto it
    v = np.array([0.0, -0.05])
    drift = fleet.drift_hull(dead, v * fleet.DRIFT_AHEAD_S)
    keep = fleet.KeepClear(plan)
    new = keep.reroutes({"boat": (boat, lane.start, at)}, [(dead, v)])["boat"]
    assert np.allclose(new.path[0], at) and np.allclose(new.path[-1], boat.home)
    assert plan.mission.free_water.covers(LineString(new.path))
    ahead = substring(LineString(new.path), 0.0, fleet.DETOUR_AHEAD_M)
    assert ahead.distance(drift) >= 0.99 * fleet.FAILED_KEEP_M
    # The lanes it had left, in order, less any wholly within the hull's disc.
    left = fleet.unfinished_lanes(boat, lane.start)
    ids = new.plan_lanes()
    assert len(ids) == sum(s.kind == "lane" for s in new.segments)
    assert list(ids) == [i for i in left if i in ids] and len(ids) >= len(left) - 2
    # Clear of it already: nothing to do; nor once the boat is home.
    assert keep.reroutes({"boat": (new, 0, at)}, [(dead, v)]) == {}
    assert keep.reroutes({"boat": (boat, len(boat.path), boat.home)}, [(dead, v)]) == {}
    # Sailed on from vertex to vertex, routed round the hull again wherever its way ahead
    # comes near it (a lane farther on passes it too): it never comes near it, and it sweeps
    # every lane it had left but the ones through the hull's disc.
    way, w, sailed, swept = new, 0, [at], []
    while w < len(way.path) - 1:
        w += 1
        sailed.append(way.path[w])
        lanes = [s for s in way.segments if s.kind == "lane"]
        swept += [i for i, s in zip(way.plan_lanes(), lanes, strict=True) if s.end == w]
        again = keep.reroutes({"boat": (way, w, way.path[w])}, [(dead, v)])
        if again:
            way, w = again["boat"], 0
    assert LineString(sailed).distance(drift) >= 0.97 * fleet.REROUTE_AT_M
    assert np.allclose(sailed[-1], boat.home)
    assert len(set(swept)) >= len(left) - 3


def test_lanes_skipped_round_a_drifting_hull_are_swept_once_it_has_drifted_away(tmp_path):
    plan, boat, lane, a, b = _boat_on_a_lane(tmp_path)
    at, dead, v = a + 0.2 * (b - a), a + 0.6 * (b - a), np.array([0.0, -0.05])
    keep = fleet.KeepClear(plan)
    new = keep.reroutes({"boat": (boat, lane.start, at)}, [(dead, v)])["boat"]
    assert keep.went_back == set() and keep.revisits == 0
    skipped = keep.skipped["boat"]
    assert skipped and all(
        LineString(p).distance(Point(dead)) < fleet.FAILED_KEEP_M for _, _, p in skipped
    )
    cut = sum(LineString(p).length for _, _, p in skipped)
    assert cut >= 2.0 * fleet.SEPARATION_M  # the lane's stretch through the hull's disc
    last = max(s.end for s in new.segments if s.kind == "lane")
    # Still there when the boat has swept the rest: no way back into its disc.
    assert keep.reroutes({"boat": (new, last, new.path[last])}, [(dead, v)]) == {}
    # Drifted away (to the far side of the pond): its way home goes by the skipped stretches.
    away = np.array([-dead[0], -dead[1]])
    assert min(LineString(p).distance(Point(away)) for _, _, p in skipped) > 10.0
    back = keep.reroutes({"boat": (new, last, new.path[last])}, [(away, np.zeros(2))])["boat"]
    assert keep.went_back == {"boat"} and keep.revisits == 1 and keep.skipped["boat"] == []
    assert np.allclose(back.path[0], new.path[last]) and np.allclose(back.path[-1], boat.home)
    assert plan.mission.free_water.covers(LineString(back.path))
    lanes = [s for s in back.segments if s.kind == "lane"]
    assert len(back.plan_lanes()) == len(lanes) >= 1
    swept = LineString(back.path).buffer(0.5 * plan.lane_spacing)
    assert all(swept.covers(LineString(p).buffer(0.4 * plan.lane_spacing)) for _, _, p in skipped)
    # Gone back for once: nothing more to do.
    assert keep.reroutes({"boat": (back, len(back.path), boat.home)}, [(away, np.zeros(2))]) == {}


def test_the_leg_a_boat_is_on_comes_from_its_segment_and_position_not_its_arc_length(tmp_path):
    from support.fleet_lakes import pond

    plan = plan_mission_file(pond(tmp_path / "pond.geojson", 0))
    boat = max(fleet.share_plan(plan, fleet.home_points(plan, 2)).boats, key=lambda b: b.length_m)
    for k, seg in enumerate(boat.segments):
        for leg in range(seg.start, seg.end):
            a, b = boat.path[leg], boat.path[leg + 1]
            if np.hypot(*(b - a)) < 1e-6:
                continue
            mid = 0.5 * (a + b) + np.array([0.05, -0.05])  # off its leg by a tracking error
            assert fleet.waypoint_on(boat, k, mid) == leg
    # Lanes 2 m apart: the segment, not the nearest leg of the whole path, decides.
    lanes = [k for k, s in enumerate(boat.segments) if s.kind == "lane"]
    first, second = (boat.segments[k] for k in lanes[:2])
    on_second = 0.5 * (boat.path[second.start] + boat.path[second.end])
    assert fleet.waypoint_on(boat, lanes[0], on_second) == first.start
    assert fleet.waypoint_on(boat, 10**6, on_second) == second.start  # unknown: the whole path
