"""The avoidance layer never stands still for good beside an object it has passed: moving away
from it passes it on no side, so keeping the episode's side cannot make stopping cheaper.

Found in the pond test's scene (a buoy on the second lane, the way home past it): the boat came
round the buoy, stopped 3 m from it with the way home clear, and stood there until the run's
time ran out (in process, seed 2; over DDS on a loaded machine)."""

from __future__ import annotations

import json
import pathlib

import numpy as np

from usv_control.avoidance import Avoidance, AvoidanceConfig, Track

DATA = pathlib.Path(__file__).resolve().parents[1] / "data"


def test_moving_away_from_a_passed_buoy_beats_standing_still():
    av = Avoidance(AvoidanceConfig())
    t = 140.0
    # The buoy 4 m east-north-east, not yet settled as still (its speed estimate just flickered).
    av.tracker.tracks = [Track(np.array([11.0, -3.35]), np.zeros(2), 0.55, t, seen=900)]
    av.tracker.last_update = av.last_scan = t
    # Mid-episode: avoiding, the buoy chosen to pass on our left, stopped the last cycle.
    av.active, av._side, av._previous, av._last_active = True, 1.0, np.zeros(2), t - 0.04
    position = np.array([7.42, -5.27])
    desired = np.array([-0.47, 0.37])  # the way home: north-west, away from the buoy
    path_ahead = np.linspace([6.38, -4.12], [0.42, -3.43], 13)
    res = av.step(t, position, np.zeros(2), desired, float(np.arctan2(*desired[::-1])), 72.3,
                  path_ahead=path_ahead)  # fmt: skip
    assert np.hypot(*res.velocity) > 0.1, res.message
    assert res.velocity @ (np.array([11.0, -3.35]) - position) < 0.0  # away from the buoy


def test_the_pond_buoy_scene_finishes_in_process(tmp_path):
    """The full loop (hull, lidar, follower with the layer, re-clean) on the pond test's
    scene, the seed that stood still before."""
    from usv_bringup.obstacle_run import run_mission
    from usv_common.mission_header import read_header
    from usv_common.water import read_water
    from usv_planner.api import plan_mission_file
    from usv_sim.obstacles import parse_obstacles

    doc = json.loads((DATA / "small_pond.geojson").read_text())
    (target,) = [f for f in doc["features"] if f["properties"]["role"] == "target"]
    for point in target["geometry"]["coordinates"][0]:
        point[1] = min(point[1], 37.45899099)
    mission = tmp_path / "pond.geojson"
    mission.write_text(json.dumps(doc))
    header, water = read_water(mission)
    plan = plan_mission_file(mission)
    lat, lon = read_header(mission).frame.to_geodetic(11.0, -3.35)
    buoy = {"type": "Feature", "geometry": {"type": "Point", "coordinates": [lon, lat]},
            "properties": {"name": "buoy", "kind": "buoy", "radius_m": 0.5}}  # fmt: skip
    doc_obstacles = json.dumps({"type": "FeatureCollection", "features": [buoy]})
    obstacles = parse_obstacles(doc_obstacles, "buoy", header, water)
    r = run_mission(plan, water, obstacles, seed=2, time_limit=700.0)
    assert r["completed"], r["closest_approach"]
    assert r["collisions"] == 0 and r["min_obstacle_clearance_m"] >= 2.0
