"""Synthetic runs for the mcap tests: serialized stack messages and bags written from them.

A run is a list of ``(t, topic, message)`` sorted by t (s of sim time). Bags are written by our
``BagWriter`` or, as the independent writer, by the ``rosbags`` rosbag2 writer.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from support.nodes import DATUM_PARAMS

T0 = 1000.0  # s, sim time of the first sample (not 0: a zero stamp means "no stamp")
DATUM = tuple(DATUM_PARAMS["datum"])  # the thesis lake (the EKF under test is given it)


def stamp(header, t: float) -> None:
    header.stamp.sec = int(math.floor(t))
    header.stamp.nanosec = int(round((t - math.floor(t)) * 1e9)) % 1_000_000_000


def sensor_run(duration: float = 4.0, imu_hz: float = 100.0, gps_hz: float = 10.0, seed: int = 1):
    """IMU and RTK GPS of a boat driving at 0.5 m/s, heading 0.2 rad, with GPS noise.

    Fixes fall 5 ms after an IMU sample, so the order of samples is defined by their stamps.
    """
    from sensor_msgs.msg import Imu, NavSatFix, NavSatStatus

    from usv_common.geodesy import LocalFrame

    rng = np.random.default_rng(seed)
    frame = LocalFrame(*DATUM)
    yaw, speed = 0.2, 0.5
    out = []
    for k in range(int(duration * imu_hz)):
        t = T0 + k / imu_hz
        m = Imu()
        stamp(m.header, t)
        m.header.frame_id = "imu_link"
        m.orientation.z, m.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
        m.orientation_covariance = [1e-4, 0, 0, 0, 1e-4, 0, 0, 0, 1e-4]
        m.angular_velocity_covariance = [1e-6, 0, 0, 0, 1e-6, 0, 0, 0, 1e-6]
        m.linear_acceleration.z = 9.81
        m.linear_acceleration_covariance = [1e-3, 0, 0, 0, 1e-3, 0, 0, 0, 1e-3]
        out.append((t, "imu/data", m))
    for k in range(int(duration * gps_hz)):
        t = T0 + k / gps_hz + 0.005  # the receiver's epochs are not the IMU's
        x = speed * math.cos(yaw) * (t - T0) + rng.normal(0, 0.02)
        y = speed * math.sin(yaw) * (t - T0) + rng.normal(0, 0.02)
        lat, lon = frame.to_geodetic(x, y)
        g = NavSatFix()
        stamp(g.header, t)
        g.header.frame_id = "gps_link"
        g.status.status = NavSatStatus.STATUS_GBAS_FIX
        g.status.service = NavSatStatus.SERVICE_GPS
        g.latitude, g.longitude, g.altitude = float(lat), float(lon), 0.0
        g.position_covariance = [4e-4, 0, 0, 0, 4e-4, 0, 0, 0, 1.6e-3]
        g.position_covariance_type = NavSatFix.COVARIANCE_TYPE_DIAGONAL_KNOWN
        out.append((t, "gps/fix", g))
    out.sort(key=lambda e: (e[0], e[1]))
    return out


def lawnmower(lanes: int = 4, length: float = 10.0, spacing: float = 2.0) -> np.ndarray:
    """A boustrophedon polyline (K, 2) in map, m, starting at the origin."""
    pts = []
    for i in range(lanes):
        xs = (0.0, length) if i % 2 == 0 else (length, 0.0)
        pts += [(xs[0], i * spacing), (xs[1], i * spacing)]
    return np.array(pts, dtype=float)


def evaluation_run(offset: float = 0.1, speed: float = 0.5, rate_hz: float = 20.0):
    """A mission run: plan (CoveragePlan + Path), ground truth and odometry driven ``offset`` m
    left of every lane (so the cross-track error is ``offset`` on lanes), 1 N on each thruster
    at 10 Hz, follower status FOLLOWING then done. Returns (events, plan polyline, track)."""
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry
    from nav_msgs.msg import Path as PathMsg

    from usv_msgs.msg import CoveragePlan, FollowerStatus, ThrusterCommand

    plan_xy = lawnmower()
    # Drive each lane with a constant lateral offset (left of the direction of travel).
    track = []
    for a, b in zip(plan_xy[:-1], plan_xy[1:], strict=True):
        d = (b - a) / np.linalg.norm(b - a)
        n = np.array([-d[1], d[0]])
        steps = max(2, int(np.linalg.norm(b - a) / speed * rate_hz))
        for s in np.linspace(0.0, 1.0, steps, endpoint=False):
            track.append(a + s * (b - a) + offset * n)
    track.append(plan_xy[-1] + offset * n)
    track = np.array(track)
    events = []
    path = PathMsg()
    path.header.frame_id = "map"
    for p in plan_xy:
        ps = PoseStamped()
        ps.pose.position.x, ps.pose.position.y = float(p[0]), float(p[1])
        path.poses.append(ps)
    stamp(path.header, T0)
    plan = CoveragePlan()
    stamp(plan.header, T0)
    plan.header.frame_id = "map"
    plan.mission_name = "01_convex_rect"
    plan.path = path
    plan.length = float(np.sum(np.linalg.norm(np.diff(plan_xy, axis=0), axis=1)))
    plan.turns = 3
    events += [(T0, "coverage/plan", plan), (T0, "coverage/path", path)]
    for k, p in enumerate(track):
        t = T0 + k / rate_hz
        for topic in ("sim/ground_truth", "odometry/filtered"):
            o = Odometry()
            stamp(o.header, t)
            o.header.frame_id, o.child_frame_id = "map", "base_link"
            o.pose.pose.position.x, o.pose.pose.position.y = float(p[0]), float(p[1])
            events.append((t, topic, o))
    t_end = T0 + (len(track) - 1) / rate_hz
    for k in range(int((t_end - T0) * 10) + 1):
        t = T0 + k / 10
        c = ThrusterCommand()
        stamp(c.header, t)
        c.force = [1.0, -1.0, 1.0, -1.0]
        events.append((t, "thrusters/command", c))
        s = FollowerStatus()
        stamp(s.header, t)
        s.state = FollowerStatus.STATE_FOLLOWING
        s.cross_track_error = offset
        events.append((t, "follower/status", s))
    s = FollowerStatus()
    stamp(s.header, t_end)
    s.state, s.done = FollowerStatus.STATE_HOLDING, True
    events.append((t_end, "follower/status", s))
    events.sort(key=lambda e: e[0])
    return events, plan_xy, track


def type_name(msg) -> str:
    """``pkg/msg/Type`` of a generated message instance."""
    module = type(msg).__module__.split(".")
    return f"{module[0]}/msg/{type(msg).__name__}"


def write_bag(path: Path, events, chunk_size: int = 64 * 1024, **options) -> Path:
    """Write events with our BagWriter (log time = publish time = t); returns the bag dir."""
    from rclpy.serialization import serialize_message

    from usv_logging.mcap_bag import BagWriter, TopicInfo, WriterOptions, qos_dict
    from usv_logging.mcap_schema import MessageDefinitionSource

    defs = MessageDefinitionSource()
    bag = BagWriter(path, WriterOptions(chunk_size=chunk_size, fsync=False, **options))
    for t, topic, msg in events:
        name = "/" + topic
        if not bag.has_topic(name):
            tn = type_name(msg)
            latched = topic.startswith("coverage/")
            bag.add_topic(
                TopicInfo(
                    name,
                    tn,
                    defs.full_text(tn),
                    (qos_dict(durability="transient_local" if latched else "volatile"),),
                )
            )
        bag.write(name, serialize_message(msg), int(round(t * 1e9)), int(round(t * 1e9)))
    bag.close()
    return path


def write_bag_rosbags(path: Path, events) -> Path:
    """Write events with the independent ``rosbags`` rosbag2 writer (mcap storage, v9)."""
    from rclpy.serialization import serialize_message
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {}
        for t, topic, msg in events:
            if topic not in conns:
                conns[topic] = writer.add_connection("/" + topic, type_name(msg), typestore=store)
            writer.write(conns[topic], int(round(t * 1e9)), serialize_message(msg))
    return path
