"""path_follower and thrust_allocator as their own processes, over real DDS (short runs)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, WrenchStamped
from nav_msgs.msg import Odometry
from nav_msgs.msg import Path as PathMsg
from rclpy.duration import Duration
from rosgraph_msgs.msg import Clock

from support.nodes import CONFIG
from usv_common import topics
from usv_common.ros.qos import COMMAND, LATCHED
from usv_common.vehicle import DEFAULT_VEHICLE
from usv_control.follower import FollowerState
from usv_msgs.msg import CoveragePlan, FollowerStatus, PathSegment, ThrusterCommand

pytestmark = pytest.mark.ros


def test_core_states_match_the_message_constants():
    for state in FollowerState:
        assert getattr(FollowerStatus, f"STATE_{state.name}") == int(state)


def make_path(points, frame="map") -> PathMsg:
    msg = PathMsg()
    msg.header.frame_id = frame
    for x, y in points:
        p = PoseStamped()
        p.header.frame_id = frame
        p.pose.position.x, p.pose.position.y = float(x), float(y)
        p.pose.orientation.w = 1.0
        msg.poses.append(p)
    return msg


def make_plan(points, frame="map") -> CoveragePlan:
    plan = CoveragePlan()
    plan.header.frame_id = frame
    plan.mission_name = "test"
    plan.path = make_path(points, frame)
    n = len(points)
    for i, (kind, start, end) in enumerate(
        [(PathSegment.TYPE_TRANSIT, 0, 1), (PathSegment.TYPE_LANE, 1, n - 1)] if n >= 3 else []
    ):
        seg = PathSegment(type=kind, cell_id=-1 if i == 0 else 0, start_index=start, end_index=end)
        plan.segments.append(seg)
    return plan


def make_odom(node, x, y, yaw=0.0, u=0.0, std=0.02, stamp=None) -> Odometry:
    msg = Odometry()
    msg.header.frame_id = "map"
    msg.child_frame_id = "base_link"
    msg.header.stamp = stamp if stamp is not None else node.get_clock().now().to_msg()
    msg.pose.pose.position.x, msg.pose.pose.position.y = float(x), float(y)
    msg.pose.pose.orientation.z = math.sin(yaw / 2)
    msg.pose.pose.orientation.w = math.cos(yaw / 2)
    cov = [0.0] * 36
    cov[0] = cov[7] = std * std
    msg.pose.covariance = cov
    msg.twist.twist.linear.x = float(u)
    return msg


class Recorder:
    def __init__(self, node):
        self.status: list[FollowerStatus] = []
        self.wrench: list[WrenchStamped] = []
        self.command: list[ThrusterCommand] = []
        node.create_subscription(
            FollowerStatus, topics.FOLLOWER_STATUS, self.status.append, COMMAND
        )
        node.create_subscription(WrenchStamped, topics.CMD_WRENCH, self.wrench.append, COMMAND)
        node.create_subscription(
            ThrusterCommand, topics.THRUSTER_COMMAND, self.command.append, COMMAND
        )

    def clear(self):
        self.status.clear()
        self.wrench.clear()
        self.command.clear()


def spin_publishing(node, pub, make, predicate, timeout=8.0):
    """Spin, publishing ``make()`` on ``pub`` every 20 ms, until ``predicate()``."""
    timer = node.create_timer(0.02, lambda: pub.publish(make()))
    try:
        return node.spin_until(predicate, timeout)
    finally:
        node.destroy_timer(timer)


def last_status(rec, state=None):
    if not rec.status:
        return None
    s = rec.status[-1]
    return s if state is None or s.state == state else None


def test_follower_node_follows_stops_on_stale_nan_or_uncertain_odometry(node_process, ros_node):
    rec = Recorder(ros_node)
    follower = node_process(
        "usv_control", "path_follower", params_files=[CONFIG / "gains_sim.yaml"]
    )
    plan_pub = ros_node.create_publisher(CoveragePlan, topics.COVERAGE_PLAN, LATCHED)
    odom_pub = ros_node.create_publisher(Odometry, topics.ODOMETRY, COMMAND)
    assert ros_node.spin_until(lambda: last_status(rec, FollowerStatus.STATE_IDLE), 15.0)
    assert "waiting for a path" in rec.status[-1].message
    plan_pub.publish(make_plan([(0, 0), (0.5, 0), (20, 0), (20, 2), (0, 2)]))
    # No odometry yet: stopped, zero wrench.
    assert ros_node.spin_until(lambda: last_status(rec, FollowerStatus.STATE_STOPPED), 5.0)
    assert "no valid odometry" in rec.status[-1].message

    # Boat on the first lane, 0.2 m right of it, facing east: pushes forward and to the left.
    def odom():
        return make_odom(ros_node, 2.0, -0.2)

    assert spin_publishing(
        ros_node, odom_pub, odom, lambda: last_status(rec, FollowerStatus.STATE_FOLLOWING)
    )
    rec.clear()
    spin_publishing(ros_node, odom_pub, odom, lambda: len(rec.status) > 5)
    s = rec.status[-1]
    assert s.cross_track_error == pytest.approx(-0.2, abs=1e-6)
    assert s.along_track == pytest.approx(2.0, abs=1e-6)
    assert s.segment_index == 1 and 0 < s.progress < 0.1 and not s.done
    w = rec.wrench[-1]
    assert w.header.frame_id == "base_link"
    assert w.wrench.force.x > 0 and w.wrench.force.y > 0
    # Odometry stops: stale within odom_timeout (0.5 s) -> zero wrench.
    assert ros_node.spin_until(lambda: last_status(rec, FollowerStatus.STATE_STOPPED), 3.0)
    assert "stale" in rec.status[-1].message
    ros_node.spin_until(lambda: False, 0.2)
    assert rec.wrench[-1].wrench.force.x == 0.0 and rec.wrench[-1].wrench.torque.z == 0.0
    # Position too uncertain -> stopped.
    assert spin_publishing(
        ros_node,
        odom_pub,
        lambda: make_odom(ros_node, 2.0, -0.2, std=2.0),
        lambda: last_status(rec) is not None and "too uncertain" in rec.status[-1].message,
    )

    # An unset (zero) orientation -> rejected, stopped.
    def unset_orientation():
        msg = make_odom(ros_node, 2.0, -0.2)
        msg.pose.pose.orientation.w = 0.0
        return msg

    assert spin_publishing(
        ros_node,
        odom_pub,
        unset_orientation,
        lambda: last_status(rec) is not None and "no valid odometry" in rec.status[-1].message,
    )
    assert spin_publishing(
        ros_node, odom_pub, odom, lambda: last_status(rec, FollowerStatus.STATE_FOLLOWING)
    )
    # NaN odometry -> rejected, stopped.
    assert spin_publishing(
        ros_node,
        odom_pub,
        lambda: make_odom(ros_node, math.nan, 0.0),
        lambda: last_status(rec) is not None and "no valid odometry" in rec.status[-1].message,
    )
    ros_node.spin_until(lambda: False, 0.2)  # the wrench of that cycle may trail its status
    assert rec.wrench[-1].wrench.force.x == 0.0
    # Good odometry again: following again.
    assert spin_publishing(
        ros_node, odom_pub, odom, lambda: last_status(rec, FollowerStatus.STATE_FOLLOWING)
    )
    out = follower.output()
    assert "rejected: not finite" in out and "not unit" in out and "Traceback" not in out
    assert follower.alive()


@pytest.mark.parametrize(
    "points,frame,reason",
    [([(1.0, 2.0)], "map", "1 point"), ([], "map", "empty"), ([(0, 0), (5, 0)], "odom", "frame")],
)
def test_follower_node_reports_an_unusable_path(node_process, ros_node, points, frame, reason):
    rec = Recorder(ros_node)
    proc = node_process(
        "usv_control",
        "path_follower",
        params_files=[CONFIG / "gains_experiment.yaml"],
        params={"path_source": "path"},
    )
    pub = ros_node.create_publisher(PathMsg, topics.COVERAGE_PATH, LATCHED)
    pub.publish(make_path(points, frame))
    assert ros_node.spin_until(lambda: last_status(rec, FollowerStatus.STATE_FAULT), 15.0)
    assert reason in rec.status[-1].message
    rec.wrench.clear()
    assert ros_node.spin_until(lambda: len(rec.wrench) > 0, 3.0)
    assert rec.wrench[-1].wrench.force.x == 0.0 and rec.wrench[-1].wrench.force.y == 0.0
    assert "k_f 4," in proc.output()  # the '/**/path_follower' section of the file applied


def test_follower_node_runs_on_sim_time(node_process, ros_node):
    rec = Recorder(ros_node)
    node_process("usv_control", "path_follower", params={"use_sim_time": True, "rate_hz": 50.0})
    clock_pub = ros_node.create_publisher(Clock, topics.CLOCK, 10)
    plan_pub = ros_node.create_publisher(CoveragePlan, topics.COVERAGE_PLAN, LATCHED)
    odom_pub = ros_node.create_publisher(Odometry, topics.ODOMETRY, COMMAND)
    plan_pub.publish(make_plan([(0, 0), (0.5, 0), (20, 0)]))
    sim = {"t": 100.0}

    def stamp():
        from builtin_interfaces.msg import Time

        sec = int(sim["t"])
        return Time(sec=sec, nanosec=int(round((sim["t"] - sec) * 1e9)))

    def tick(with_odom=True):
        # 10x faster than wall: 0.2 s of sim time per 20 ms tick.
        sim["t"] += 0.2
        clock_pub.publish(Clock(clock=stamp()))
        if with_odom:
            odom_pub.publish(make_odom(ros_node, 2.0, 0.1, stamp=stamp()))

    timer = ros_node.create_timer(0.02, tick)
    assert ros_node.spin_until(lambda: last_status(rec, FollowerStatus.STATE_FOLLOWING), 15.0)
    s = rec.status[-1]
    # Stamped with sim time, not wall time: a time this test's /clock has shown. (Not "within
    # 2 s of the newest clock": at 10x a 0.2 s wall delay on a loaded machine is 2 s of sim.)
    stamped = s.header.stamp.sec + s.header.stamp.nanosec * 1e-9
    assert 100.0 <= stamped <= sim["t"] + 1e-6, (stamped, sim["t"])
    assert abs(stamped * 5 - round(stamped * 5)) < 1e-6  # on the 0.2 s grid of the clocks sent
    ros_node.destroy_timer(timer)
    # Sim time runs on without odometry: stale after 0.5 s of *sim* time.
    timer = ros_node.create_timer(0.02, lambda: tick(with_odom=False))
    assert ros_node.spin_until(lambda: last_status(rec, FollowerStatus.STATE_STOPPED), 5.0)
    assert "stale" in rec.status[-1].message
    ros_node.destroy_timer(timer)


def test_allocator_node_allocates_and_zeroes_bad_or_stale_wrenches(node_process, ros_node):
    rec = Recorder(ros_node)
    alloc = node_process("usv_control", "thrust_allocator", params={"wrench_timeout": 1.0})
    pub = ros_node.create_publisher(WrenchStamped, topics.CMD_WRENCH, COMMAND)
    b = DEFAULT_VEHICLE.thruster_matrix

    def wrench(fx, fy, tz, frame="base_link", age=0.0):
        msg = WrenchStamped()
        msg.header.frame_id = frame
        msg.header.stamp = (ros_node.get_clock().now() - Duration(seconds=age)).to_msg()
        msg.wrench.force.x, msg.wrench.force.y, msg.wrench.torque.z = fx, fy, tz
        return msg

    # Idle: the watchdog publishes zero thrust.
    assert ros_node.spin_until(lambda: len(rec.command) > 0, 15.0)
    assert list(rec.command[-1].force) == [0.0] * 4

    def nonzero():
        return rec.command and any(f != 0.0 for f in rec.command[-1].force)

    assert spin_publishing(ros_node, pub, lambda: wrench(5.0, 2.0, 0.5), nonzero)
    f = np.array(rec.command[-1].force)
    np.testing.assert_allclose(b @ f, [5.0, 2.0, 0.5], atol=1e-9)
    assert rec.command[-1].header.frame_id == "base_link"
    # A wrench far beyond the thrusters: limits respected, direction kept.
    rec.clear()
    spin_publishing(ros_node, pub, lambda: wrench(500.0, 0.0, 0.0), lambda: len(rec.command) > 3)
    f = np.array(rec.command[-1].force)
    assert f.max() <= DEFAULT_VEHICLE.max_forward_thrust + 1e-9
    d = b @ f
    assert d[0] > 30 and abs(d[1]) < 1e-9 and abs(d[2]) < 1e-9
    ros_node.spin_until(lambda: False, 0.3)  # drain
    # NaN wrench or the wrong frame: zero at once (well before the 1 s watchdog).
    bad_wrenches = (
        wrench(math.nan, 0.0, 0.0),
        wrench(1.0, 0.0, 0.0, frame="map"),
        wrench(1.0, 0.0, 0.0, age=10.0),
    )
    for bad in bad_wrenches:
        pub.publish(wrench(5.0, 0.0, 0.0))
        assert ros_node.spin_until(nonzero, 3.0)
        pub.publish(bad)
        assert ros_node.spin_until(lambda: not nonzero(), 0.5)
    # Stale: valid wrench once, then silence -> the watchdog zeroes within the timeout.
    pub.publish(wrench(5.0, 0.0, 0.0))
    assert ros_node.spin_until(nonzero, 3.0)
    assert ros_node.spin_until(lambda: not nonzero(), 3.0)
    out = alloc.output()
    assert "not finite" in out and "not base_link" in out and "stamped 10." in out
    assert "Traceback" not in out


def call(ros_node, client, request, timeout=10.0):
    assert client.wait_for_service(timeout_sec=timeout)
    future = client.call_async(request)
    assert ros_node.spin_until(future.done, timeout)
    return future.result()


def test_follower_node_waits_for_start_and_obeys_operator_commands(node_process, ros_node):
    from usv_msgs.srv import FollowerCommand

    rec = Recorder(ros_node)
    node_process(
        "usv_control",
        "path_follower",
        params_files=[CONFIG / "gains_sim.yaml"],
        params={"wait_for_start": True},
    )
    client = ros_node.create_client(FollowerCommand, topics.FOLLOWER_COMMAND_SERVICE)
    plan_pub = ros_node.create_publisher(CoveragePlan, topics.COVERAGE_PLAN, LATCHED)
    odom_pub = ros_node.create_publisher(Odometry, topics.ODOMETRY, COMMAND)
    plan_pub.publish(make_plan([(0, 0), (0.5, 0), (20, 0), (20, 2), (0, 2)]))

    def odom():
        return make_odom(ros_node, 2.0, -0.2)

    waiting = lambda: (s := last_status(rec, FollowerStatus.STATE_IDLE)) and "start" in s.message  # noqa: E731
    assert spin_publishing(ros_node, odom_pub, odom, waiting)
    assert not any(w.wrench.force.x for w in rec.wrench[-3:])
    assert call(ros_node, client, FollowerCommand.Request(command="start")).success
    assert spin_publishing(
        ros_node, odom_pub, odom, lambda: last_status(rec, FollowerStatus.STATE_FOLLOWING)
    )
    answer = call(ros_node, client, FollowerCommand.Request(command="pause"))
    assert answer.success and "paused at (2.0, -0.2)" in answer.message
    assert spin_publishing(
        ros_node, odom_pub, odom, lambda: last_status(rec, FollowerStatus.STATE_PAUSED)
    )
    answer = call(ros_node, client, FollowerCommand.Request(command="warp"))
    assert not answer.success and "unknown command" in answer.message
    assert call(ros_node, client, FollowerCommand.Request(command="stop")).success
    assert spin_publishing(
        ros_node, odom_pub, odom, lambda: last_status(rec, FollowerStatus.STATE_STOPPED)
    )
    rec.clear()
    spin_publishing(ros_node, odom_pub, odom, lambda: len(rec.wrench) > 3)
    assert all(w.wrench.force.x == 0 and w.wrench.torque.z == 0 for w in rec.wrench)
    home = FollowerCommand.Request(command="return_home", path=make_path([(2, -0.2), (0, -1)]))
    answer = call(ros_node, client, home)
    assert answer.success and "returning home" in answer.message
    assert spin_publishing(
        ros_node, odom_pub, odom, lambda: last_status(rec, FollowerStatus.STATE_RETURNING)
    )
    bad = FollowerCommand.Request(command="return_home", path=make_path([(0, 0), (1, 1)], "odom"))
    assert not call(ros_node, client, bad).success
