"""usv_control.pose_history: a scan is placed at the pose of its own stamp, interpolated, and
one stamped ahead of the odometry waits for it (the follower node's scan handling)."""

import math

import pytest

from usv_control.pose_history import AHEAD, PoseHistory


def test_interpolates_position_and_yaw_the_short_way_round():
    h = PoseHistory()
    h.add(10.0, 0.0, 0.0, math.pi - 0.1)
    h.add(10.2, 2.0, -1.0, -math.pi + 0.1)  # through +-pi: 0.2 rad of turn, not 6.08
    x, y, yaw = h.pose_at(10.05)
    assert (x, y) == pytest.approx((0.5, -0.25))
    assert math.remainder(yaw - (math.pi - 0.05), math.tau) == pytest.approx(0.0, abs=1e-12)
    assert h.pose_at(10.2) == (2.0, -1.0, -math.pi + 0.1)  # an exact stamp: that pose


def test_ahead_older_and_outage_are_told_apart():
    h = PoseHistory(max_gap=0.25)
    assert h.pose_at(1.0) is None  # nothing yet
    h.add(1.0, 0.0, 0.0, 0.0)
    h.add(1.04, 0.04, 0.0, 0.0)
    h.add(2.0, 1.0, 0.0, 0.0)  # an odometry outage of 0.96 s
    assert h.pose_at(2.01) == AHEAD
    assert h.pose_at(0.99) is None
    assert h.pose_at(1.5) is None  # inside the outage: not interpolated over
    assert h.pose_at(float("nan")) is None
    assert h.pose_at(1.02) == pytest.approx((0.02, 0.0, 0.0))


def test_refuses_older_poses_and_keeps_the_last_size():
    h = PoseHistory(size=3)
    for i in range(5):
        assert h.add(float(i), float(i), 0.0, 0.0)
    assert not h.add(3.5, 0.0, 0.0, 0.0) and not h.add(float("inf"), 0.0, 0.0, 0.0)
    assert len(h) == 3 and h.newest_stamp == 4.0
    assert h.pose_at(1.5) is None  # dropped
    h.add(4.0, 9.0, 9.0, 0.0)  # the same stamp again: the newer reading replaces it
    assert h.pose_at(4.0) == (9.0, 9.0, 0.0)
    with pytest.raises(ValueError):
        PoseHistory(size=1)


def _odometry_bytes(stamp: float, x: float, yaw: float) -> bytes:
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message

    msg = Odometry()
    msg.header.frame_id, msg.child_frame_id = "map", "base_link"
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(stamp), round((stamp % 1) * 1e9)
    msg.pose.pose.position.x = x
    msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    msg.pose.covariance[0] = msg.pose.covariance[7] = 1e-4
    return serialize_message(msg)


@pytest.mark.ros
def test_follower_node_sees_a_scan_from_the_pose_at_its_stamp():
    """A scan stamped between two odometry messages is seen from the interpolated pose; one
    stamped ahead of the newest waits for the odometry that reaches it."""
    import rclpy
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import LaserScan

    from usv_control.follower_node import PathFollowerNode

    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = PathFollowerNode(
            context=context, parameter_overrides=[Parameter("avoidance.enabled", value=True)]
        )
        seen = []
        node.avoidance.observe = lambda stamp, points, pose: seen.append((stamp, pose))
        scan = LaserScan()
        scan.header.frame_id = "base_link"
        scan.angle_min, scan.angle_increment = -math.pi, math.radians(0.5)
        scan.range_min, scan.range_max = 0.1, 30.0
        scan.ranges = [float("inf")] * 720

        def scan_at(stamp: float) -> LaserScan:
            scan.header.stamp.sec, scan.header.stamp.nanosec = int(stamp), round((stamp % 1) * 1e9)
            return scan

        node.on_odometry(_odometry_bytes(100.0, 0.0, 0.0))
        node.on_scan(scan_at(100.06))  # ahead of the newest odometry: waits
        assert seen == []
        node.on_odometry(_odometry_bytes(100.04, 0.4, 0.2))
        assert seen == []  # still ahead
        node.on_odometry(_odometry_bytes(100.08, 0.8, 0.4))
        assert len(seen) == 1
        stamp, (x, y, yaw) = seen[0]
        assert stamp == pytest.approx(100.06)
        assert (x, y, yaw) == pytest.approx((0.6, 0.0, 0.3), abs=1e-6)
        node.on_scan(scan_at(100.02))  # behind the newest: placed at once, interpolated
        assert seen[-1][1] == pytest.approx((0.2, 0.0, 0.1), abs=1e-6)
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
