"""path_follower's parameters over real DDS, as ``ros2 param set`` / ``describe`` use them: the
rcl_interfaces SetParameters and DescribeParameters services of the node process.

Speed and gains change live and the next cycles' output shows it; a read-only parameter, a value
of the wrong type and one out of range are refused with the reason and change nothing."""

from __future__ import annotations

import pytest
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import DescribeParameters, GetParameters, SetParameters
from rclpy.parameter import Parameter
from test_control_nodes import Recorder, last_status, make_odom, make_plan, spin_publishing

from support.nodes import CONFIG
from usv_common import topics
from usv_common.ros.qos import COMMAND, LATCHED
from usv_msgs.msg import CoveragePlan, FollowerStatus

pytestmark = pytest.mark.ros


def _call(ros_node, client, request, timeout=10.0):
    assert client.wait_for_service(timeout_sec=timeout)
    future = client.call_async(request)
    assert ros_node.spin_until(future.done, timeout)
    return future.result()


def _set(ros_node, client, name, value):
    request = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
    (result,) = _call(ros_node, client, request).results
    return result


def test_follower_speed_and_gains_change_live_and_bad_values_are_refused(node_process, ros_node):
    from nav_msgs.msg import Odometry

    # Proportional terms only, so that the push is k_p times the velocity error.
    follower = node_process(
        "usv_control",
        "path_follower",
        params_files=[CONFIG / "follower.yaml"],
        params={"k_i": 0.0, "k_d": 0.0, "drag_feedforward": 0.0},
    )
    rec = Recorder(ros_node)
    set_client = ros_node.create_client(SetParameters, "/path_follower/set_parameters")
    get_client = ros_node.create_client(GetParameters, "/path_follower/get_parameters")
    describe = ros_node.create_client(DescribeParameters, "/path_follower/describe_parameters")
    plan_pub = ros_node.create_publisher(CoveragePlan, topics.COVERAGE_PLAN, LATCHED)
    odom_pub = ros_node.create_publisher(Odometry, topics.ODOMETRY, COMMAND)
    plan_pub.publish(make_plan([(0, 0), (0.5, 0), (30, 0), (30, 2), (0, 2)]))

    # At rest on the first lane, facing along it: the surge force asks for the cruise speed.
    def odom():
        return make_odom(ros_node, 5.0, 0.0)

    def steady_force() -> float:
        rec.clear()
        assert spin_publishing(ros_node, odom_pub, odom, lambda: len(rec.wrench) > 10)
        return rec.wrench[-1].wrench.force.x

    assert spin_publishing(
        ros_node, odom_pub, odom, lambda: last_status(rec, FollowerStatus.STATE_FOLLOWING), 15.0
    ), follower.output()
    before = steady_force()
    assert before > 0.0

    # Speed: half the cruise speed, half the velocity error, a smaller push at the next cycles.
    result = _set(ros_node, set_client, "eta", 0.25)
    assert result.successful, result.reason
    slower = steady_force()
    assert 0.0 < slower < 0.75 * before
    # A gain: twice k_p, twice the push for the same error.
    (k_p,) = _call(ros_node, get_client, GetParameters.Request(names=["k_p"])).values
    assert _set(ros_node, set_client, "k_p", 2.0 * k_p.double_value).successful
    assert steady_force() == pytest.approx(2.0 * slower, rel=0.2)

    # Refused, with the reason, and nothing changes.
    refusals = {
        ("rate_hz", 50.0): "read-only",
        ("corner_radius", 0.5): "read-only",
        ("eta", "fast"): "type",
        ("eta", 4): "type",  # an integer for a float, as `ros2 param set eta 4` sends it
        ("eta", 40.0): "out of range",
        ("eta", -0.4): "out of range",
        ("k_p", float("nan")): "range",
        # In range for itself, invalid with the others (the dataclass' own check).
        ("min_speed", 1.0): "min_speed",
    }
    for (name, value), reason in refusals.items():
        result = _set(ros_node, set_client, name, value)
        assert not result.successful, (name, value)
        assert reason in result.reason, (name, value, result.reason)
    values = _call(ros_node, get_client, GetParameters.Request(names=["eta", "rate_hz"])).values
    assert values[0].double_value == 0.25 and values[1].double_value == 25.0

    # `ros2 param describe`: typed (not dynamic), the range, read-only where it cannot change.
    (eta, rate) = _call(
        ros_node, describe, DescribeParameters.Request(names=["eta", "rate_hz"])
    ).descriptors
    assert eta.type == ParameterType.PARAMETER_DOUBLE and not eta.dynamic_typing
    assert (eta.floating_point_range[0].from_value, eta.floating_point_range[0].to_value) == (
        0.01,
        3.0,
    )
    assert not eta.read_only and rate.read_only
    assert "gains changed: eta 0.25" in follower.output()
