"""Closed loop over DDS at a fast sim clock: simulator -> path_follower -> thrust_allocator.

Every node runs as its own process with use_sim_time; the simulator publishes /clock at a
real-time factor of 10 and waits for the control loop (``max_command_lead``), as the mission
runs do: without that, on this shared 2-core machine, the Python nodes are at times starved of
CPU for 100-200 ms wall, i.e. 1-2 s of sim time without control. The follower steers on the
simulator's ground truth (remapped onto odometry/filtered), so this checks the control nodes'
timing and plumbing at a fast clock, not the EKF.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from nav_msgs.msg import Path as PathMsg

from support.nodes import CONFIG, DATUM_PARAMS
from usv_common import topics
from usv_common.ros.qos import COMMAND, LATCHED
from usv_control.path import polyline_cross_track
from usv_msgs.msg import FollowerStatus

pytestmark = pytest.mark.ros

POINTS = [(0.0, 0.0), (4.0, 0.0), (4.0, 2.0), (0.0, 2.0)]


def test_nodes_follow_a_path_faster_than_real_time(node_process, ros_node):
    sim_params = {
        **DATUM_PARAMS,
        # calm water (the node's default is the shipped light chop): the loop's own error
        "environment.disturbance_std": [0.0, 0.0, 0.0],
        "environment.disturbance_bound": [0.0, 0.0, 0.0],
        "real_time_factor": 10.0,
        "max_command_lead": 0.1,
        "enable_imu": False,
        "enable_gps": False,
        "wait_for_command_publisher": True,
    }
    node_process("usv_sim", "simulator", params=sim_params)
    node_process("usv_control", "thrust_allocator", params={"use_sim_time": True})
    node_process(
        "usv_control",
        "path_follower",
        params_files=[CONFIG / "follower.yaml"],
        params={"use_sim_time": True, "path_source": "path"},
        remaps={topics.ODOMETRY: topics.GROUND_TRUTH},
    )
    track: list[tuple[float, float]] = []
    status: list[FollowerStatus] = []
    ros_node.create_subscription(
        Odometry,
        topics.GROUND_TRUTH,
        lambda m: track.append((m.pose.pose.position.x, m.pose.pose.position.y)),
        COMMAND,
    )
    ros_node.create_subscription(FollowerStatus, topics.FOLLOWER_STATUS, status.append, COMMAND)
    # The path goes out only once this node hears both the truth and the follower: on a loaded
    # machine discovery can take longer than the whole ~3 s wall-time run.
    assert ros_node.spin_until(lambda: bool(track) and bool(status), 30.0), "no truth or status"
    path = PathMsg()
    path.header.frame_id = "map"
    for x, y in POINTS:
        p = PoseStamped()
        p.pose.position.x, p.pose.position.y = x, y
        path.poses.append(p)
    ros_node.create_publisher(PathMsg, topics.COVERAGE_PATH, LATCHED).publish(path)
    # About 28 s of sim time: a few seconds of wall time.
    assert ros_node.spin_until(lambda: bool(status) and status[-1].done, 60.0), (
        status[-1].message if status else "no status"
    )
    assert status[-1].state == FollowerStatus.STATE_HOLDING
    xy = np.array(track)
    xte = polyline_cross_track(np.array(POINTS), xy)
    assert xte.max() < 0.2, f"cross-track error {xte.max():.3f} m at {xy[xte.argmax()]}"
    # Holding: the boat settles on the end point.
    assert ros_node.spin_until(lambda: math.hypot(*(np.array(track[-1]) - POINTS[-1])) < 0.05, 10.0)
    # Stamped in sim time: more seconds than the test's wall time.
    assert status[-1].header.stamp.sec >= 15
