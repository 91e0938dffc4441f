"""Obstacles and the lidar without ROS: ray casting, occlusion, REP-117 ranges, obstacle files
and their faults, seeded random scenes, motion that stays in the water."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from support.nodes import PAPER_LAKE
from usv_common.water import (
    WaterMap,
    cast_circles,
    cast_segments,
    distance_to_segments,
    inside_rings,
    read_water,
    ring_segments,
)
from usv_sim.lidar import LidarConfig, LidarModel
from usv_sim.obstacles import (
    Obstacle,
    ObstacleField,
    ObstacleFileError,
    obstacle_source,
    parse_obstacles,
    random_obstacles,
)

SQUARE = np.array([[-10.0, -10.0], [10.0, -10.0], [10.0, 10.0], [-10.0, 10.0]])
ISLAND = np.array([[4.0, -1.0], [6.0, -1.0], [6.0, 1.0], [4.0, 1.0]])
POND = WaterMap(SQUARE, (ISLAND,))
EXACT = LidarConfig(range_noise_std=0.0, dropout_probability=0.0)


def test_geometry_helpers():
    segs = ring_segments((SQUARE,))
    assert inside_rings(np.array([[0.0, 0.0], [11.0, 0.0]]), segs).tolist() == [True, False]
    assert POND.in_water(np.array([[0.0, 0.0], [5.0, 0.0]])).tolist() == [True, False]
    assert distance_to_segments(np.array([[0.0, 0.0]]), segs)[0] == pytest.approx(10.0)
    east = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]])
    assert cast_segments(np.zeros(2), east, POND.land_segments, 30.0) == pytest.approx(
        [4.0, 10.0, 10.0]
    )
    assert cast_segments(np.zeros(2), east, POND.land_segments, 5.0)[1] == math.inf
    # Two circles on one bearing: the nearer occludes the farther.
    r = cast_circles(np.zeros(2), east[:1], np.array([[8.0, 0.0], [3.0, 0.0]]), np.array([1, 0.5]))
    assert r[0] == pytest.approx(2.5)
    assert (
        cast_circles(np.zeros(2), east[1:2], np.array([[3.0, 0.0]]), np.array([0.5]))[0] == math.inf
    )


def test_scan_sees_shore_islands_and_obstacles_in_base_link():
    lidar = LidarModel(EXACT, POND)
    # Boat at the origin heading north (yaw pi/2): the island (east) is to starboard, -90 deg.
    r = lidar.scan(0.0, 0.0, math.pi / 2, np.array([[0.0, 3.0]]), np.array([0.5]))
    assert r.dtype == np.float32 and r.size == 720
    angle = lambda deg: int(round((math.radians(deg) + math.pi) / EXACT.angle_increment))  # noqa: E731
    assert r[angle(0)] == pytest.approx(2.5, abs=1e-4)  # obstacle dead ahead
    assert r[angle(-90)] == pytest.approx(4.0, abs=1e-4)  # island to starboard
    assert r[angle(90)] == pytest.approx(10.0, abs=1e-4)  # west shore to port
    far = LidarModel(LidarConfig(range_max=5.0, range_noise_std=0.0, dropout_probability=0.0), POND)
    assert far.scan(0.0, 0.0, 0.0, np.zeros((0, 2)), np.zeros(0))[angle(90)] == math.inf


def test_noise_and_dropouts_are_seeded_and_nan():
    cfg = LidarConfig(dropout_probability=0.2)
    a = LidarModel(cfg, POND, seed=4).scan(0.0, 0.0, 0.0, np.zeros((0, 2)), np.zeros(0))
    b = LidarModel(cfg, POND, seed=4).scan(0.0, 0.0, 0.0, np.zeros((0, 2)), np.zeros(0))
    assert np.array_equal(a, b, equal_nan=True)
    assert 0.1 < np.isnan(a).mean() < 0.3
    truth = LidarModel(EXACT, POND).scan(0.0, 0.0, 0.0, np.zeros((0, 2)), np.zeros(0))
    ok = ~np.isnan(a)
    assert np.abs(a[ok] - truth[ok]).max() < 0.2  # 0.03 m noise, never a bogus range


def _header():
    from usv_common.mission_header import read_header

    return read_header(PAPER_LAKE)


def _file(props: dict, coordinates=None) -> str:
    header = _header()
    lon, lat = coordinates or header.home_lonlat
    feature = {"type": "Feature", "geometry": {"type": "Point", "coordinates": [lon, lat]},
               "properties": props}  # fmt: skip
    return json.dumps({"type": "FeatureCollection", "features": [feature]}, allow_nan=True)


def test_obstacle_file_is_read_in_map():
    header, water = read_water(PAPER_LAKE)
    text = _file({"name": "b1", "kind": "boat", "radius_m": 1.2, "velocity_mps": [0.5, -1.0],
                  "random_walk_mps": 0.1})  # fmt: skip
    (o,) = parse_obstacles(text, "obs.geojson", header, water)
    assert (o.name, o.kind, o.radius, o.vx, o.vy, o.walk) == ("b1", "boat", 1.2, 0.5, -1.0, 0.1)
    assert (o.x, o.y) == pytest.approx(tuple(header.home), abs=0.01)


@pytest.mark.parametrize(
    "props, coordinates, fault",
    [
        ({"radius_m": float("nan")}, None, "NaN is not valid JSON"),
        ({"radius_m": "big"}, None, "radius_m must be a finite number"),
        ({"radius_m": -1.0}, None, "radius_m must be > 0"),
        ({"radius_m": 1.0, "velocity_mps": [float("inf"), 0]}, None, "not valid JSON"),
        ({"radius_m": 1.0, "velocity_mps": 3}, None, "velocity_mps must be"),
        ({"radius_m": 1.0}, (126.0, 37.0), "km from the datum"),
        ({}, None, "radius_m must be a finite number"),
    ],
)
def test_bad_obstacle_files_are_refused_with_one_line(props, coordinates, fault):
    header, water = read_water(PAPER_LAKE)
    with pytest.raises(ObstacleFileError) as err:
        parse_obstacles(_file(props, coordinates), "obs.geojson", header, water)
    assert fault in str(err.value) and "\n" not in str(err.value)
    assert str(err.value).startswith("obs.geojson")


def test_obstacle_on_land_is_refused():
    header, water = read_water(PAPER_LAKE)
    x, y = water.shore.max(axis=0) + 5.0  # outside the shore's bounding box: land
    lat, lon = header.frame.to_geodetic(x, y)
    with pytest.raises(ObstacleFileError, match="not in the lake's water"):
        parse_obstacles(_file({"radius_m": 1.0}, (float(lon), float(lat))), "o", header, water)


def test_random_scenes_are_seeded_in_the_water_and_away_from_home():
    header, water = read_water(PAPER_LAKE)
    a = obstacle_source("random:10", header, water, seed=5)
    assert a == obstacle_source("random:10", header, water, seed=5)
    assert a != obstacle_source("random:10", header, water, seed=6)
    pts = np.array([[o.x, o.y] for o in a])
    assert water.in_water(pts).all()
    assert (np.hypot(*(pts - header.home).T) >= 15.0).all()
    for spec in ("random:x", "random:-1", "random:999"):
        with pytest.raises(ObstacleFileError, match="random:K"):
            obstacle_source(spec, header, water, 0)


def test_moving_obstacles_stay_in_the_water():
    header, water = read_water(PAPER_LAKE)
    obstacles = random_obstacles(10, water, header.home, seed=2)
    obstacles.append(Obstacle("fast", "boat", 1.0, *header.home, 2.0, 0.0))
    field = ObstacleField(obstacles, water, seed=2)
    moved = field.position.copy()
    for _ in range(3000):  # 300 s at the scan rate: every mover meets the shore
        field.advance(0.1)
        assert water.in_water(field.position).all()
    static = field.walk + np.hypot(*field.velocity.T) == 0.0
    assert np.array_equal(field.position[static], moved[static])
    assert not np.allclose(field.position[~static], moved[~static])


@pytest.mark.ros
def test_simulator_publishes_scan_and_obstacle_truth(node_process, ros_node):
    from sensor_msgs.msg import LaserScan

    from usv_common import topics
    from usv_common.ros.qos import COMMAND, SENSOR
    from usv_msgs.msg import ObstacleArray, ThrusterCommand

    scans, truth = [], []
    ros_node.create_subscription(LaserScan, topics.SCAN, scans.append, SENSOR)
    ros_node.create_subscription(ObstacleArray, topics.OBSTACLES_TRUTH, truth.append, COMMAND)
    ros_node.create_publisher(ThrusterCommand, topics.THRUSTER_COMMAND, COMMAND)
    sim = node_process("usv_sim", "simulator", params={
        "mission_file": str(PAPER_LAKE), "obstacles": "random:5", "obstacle_seed": 3,
        "real_time_factor": 5.0})  # fmt: skip
    assert ros_node.spin_until(lambda: len(scans) >= 3 and len(truth) >= 3, 30.0), sim.output()
    m = scans[-1]
    assert m.header.frame_id == "base_link" and len(m.ranges) == 720
    assert m.angle_increment == pytest.approx(math.radians(0.5))
    assert (m.range_min, m.range_max) == pytest.approx((0.3, 30.0))
    t = [s.header.stamp.sec + 1e-9 * s.header.stamp.nanosec for s in scans]
    # At most one scan in each 0.1 s period of sim time (a scan comes at the first step output
    # of its period, which a loaded machine's batched steps may leave a step late).
    slots = [math.floor(x * 10.0 + 1e-6) for x in t]
    assert all(b > a for a, b in zip(slots, slots[1:], strict=False)), t
    o = truth[-1]
    assert o.header.frame_id == "map" and len(o.obstacles) == 5
    assert {x.kind for x in o.obstacles} <= {"buoy", "swimmer", "boat", "log"}


@pytest.mark.ros
def test_simulator_refuses_a_bad_obstacle_file(node_process, tmp_path):
    import time

    bad = tmp_path / "bad.geojson"
    bad.write_text(_file({"radius_m": -2.0}))
    sim = node_process("usv_sim", "simulator", params={
        "mission_file": str(PAPER_LAKE), "obstacles": str(bad)})  # fmt: skip
    deadline = time.monotonic() + 20.0
    while sim.alive() and time.monotonic() < deadline:
        time.sleep(0.05)
    out = sim.output()
    assert sim.stop() == 2, out
    assert "radius_m must be > 0" in out and "Traceback" not in out, out
