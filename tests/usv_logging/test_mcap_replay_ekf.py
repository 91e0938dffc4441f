"""A bag written by an independent writer (rosbags, rosbag2 layout, mcap storage) replays into
the real EKF (usv_estimation ``ekf``, use_sim_time on our /clock) and gives the same odometry as
the same samples published live."""

from __future__ import annotations

import time

import numpy as np
import pytest

from support.mcap_testdata import T0, sensor_run, write_bag_rosbags
from support.nodes import CONFIG, DATUM_PARAMS
from usv_common.ros import qos

pytestmark = pytest.mark.ros

DURATION = 3.0


def _odometry_sink(ros_node):
    from nav_msgs.msg import Odometry

    out: dict[float, tuple[float, float, float, float]] = {}

    def on_odom(m):
        t = round(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, 6)
        q = m.pose.pose.orientation
        yaw = 2.0 * np.arctan2(q.z, q.w)
        out[t] = (m.pose.pose.position.x, m.pose.pose.position.y, yaw, m.twist.twist.linear.x)

    sub = ros_node.create_subscription(Odometry, "odometry/filtered", on_odom, qos.COMMAND)
    return out, sub


def _start_ekf(node_process, ros_node):
    ekf = node_process(
        "usv_estimation",
        "ekf",
        params_files=[CONFIG / "ekf.yaml"],
        params={"use_sim_time": True, **DATUM_PARAMS},
    )
    assert ros_node.spin_until(
        lambda: (
            ros_node.count_subscribers("imu/data") > 0
            and ros_node.count_subscribers("gps/fix") > 0
            and ros_node.count_publishers("odometry/filtered") > 0
        ),
        timeout=30.0,
    ), ekf.output()[-3000:]
    return ekf


def test_rosbags_bag_replays_into_ekf_like_live(tmp_path, node_process, ros_node):
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu, NavSatFix

    events = sensor_run(duration=DURATION)

    # Live: the test publishes the samples, and /clock at each IMU sample, at their pace.
    live, sub = _odometry_sink(ros_node)
    ekf = _start_ekf(node_process, ros_node)
    pubs = {
        "imu/data": ros_node.create_publisher(Imu, "imu/data", qos.SENSOR),
        "gps/fix": ros_node.create_publisher(NavSatFix, "gps/fix", qos.SENSOR),
    }
    clock_pub = ros_node.create_publisher(Clock, "/clock", 10)
    assert ros_node.spin_until(
        lambda: all(p.get_subscription_count() > 0 for p in pubs.values()), timeout=20.0
    )
    ros_node.spin_until(lambda: False, timeout=0.5)
    wall0 = time.monotonic()
    for t, topic, msg in events:
        while time.monotonic() < wall0 + (t - T0):
            ros_node.executor_.spin_once(timeout_sec=0.0005)
        if topic == "imu/data":
            c = Clock()
            c.clock = msg.header.stamp
            clock_pub.publish(c)
        pubs[topic].publish(msg)
    ros_node.spin_until(lambda: False, timeout=0.5)
    out = ekf.output()
    assert ekf.stop() == 0, out
    for p in (*pubs.values(), clock_pub):
        ros_node.destroy_publisher(p)
    ros_node.destroy_subscription(sub)

    # Replay: the same samples, written by rosbags, played by mcap_replay into a fresh EKF.
    bag = write_bag_rosbags(tmp_path / "rosbags_run", events)
    replayed, _ = _odometry_sink(ros_node)
    ekf2 = _start_ekf(node_process, ros_node)
    rep = node_process(
        "usv_logging",
        "mcap_replay",
        params={"bag": str(bag), "wait_for_subscribers": 2, "delay": 0.5},
    )
    assert ros_node.spin_until(lambda: not rep.alive(), timeout=30.0), rep.output()
    ros_node.spin_until(lambda: False, timeout=0.5)
    rep_out = rep.output()
    assert rep.stop() == 0, rep_out
    assert f"replay done: {len(events)} messages" in rep_out, rep_out
    out2 = ekf2.output()
    assert ekf2.stop() == 0, out2

    common = sorted(set(live) & set(replayed))
    assert len(live) > 50 and len(replayed) > 50, (len(live), len(replayed))  # 3 s at 25 Hz
    # Most outputs fall on the same filter times (the EKF stamps odometry with its filter time).
    assert len(common) >= 0.8 * min(len(live), len(replayed)), (len(common), len(live))
    a = np.array([live[t] for t in common])
    b = np.array([replayed[t] for t in common])
    dist = np.hypot(a[:, 0] - b[:, 0], a[:, 1] - b[:, 1])
    # The same samples with the same stamps and the same /clock give the same estimate: most
    # outputs agree to float noise. Under load a best-effort sample can still reach the EKF
    # after the next one or be dropped (SENSOR QoS, live and replayed alike); the filter then
    # differs by a few millimetres at most, far below the GPS noise (2 cm).
    assert np.median(dist) < 1e-4, np.median(dist)
    assert dist.max() < 0.01, dist.max()
    assert np.max(np.abs(a[:, 2] - b[:, 2])) < 1e-4  # yaw, rad
    assert np.max(np.abs(a[:, 3] - b[:, 3])) < 0.01  # forward speed, m/s
    # And the filter did something: the boat moved ~1.5 m east-north-east.
    assert 0.7 < np.hypot(a[-1, 0], a[-1, 1]) < 2.0
