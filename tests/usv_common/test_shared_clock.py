"""Nodes hosted in one process share one /clock subscription (usv_common.ros.node)."""

from __future__ import annotations

import time

import pytest

pytestmark = pytest.mark.ros


def _clock_subscriptions(node) -> int:
    return sum(1 for s in node.subscriptions if s.topic_name == "/clock")


def test_sim_time_nodes_share_the_first_ones_clock_subscription():
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock as ClockMsg

    from usv_common.ros.node import share_sim_clock

    context = rclpy.Context()
    rclpy.init(context=context)
    sim = [Parameter("use_sim_time", value=True)]
    try:
        nodes = [
            rclpy.create_node(name, context=context, parameter_overrides=sim)
            for name in ("first", "second", "third")
        ]
        wall = rclpy.create_node("wall", context=context)
        before = [_clock_subscriptions(n) for n in nodes + [wall]]
        assert before == [1, 1, 1, 0]

        assert share_sim_clock(nodes + [wall]) == 2
        assert [_clock_subscriptions(n) for n in nodes + [wall]] == [1, 0, 0, 0]
        assert share_sim_clock(nodes + [wall]) == 0  # idempotent

        # One /clock message moves every sim-time node's clock; the wall node keeps wall time.
        executor = SingleThreadedExecutor(context=context)
        for n in nodes + [wall]:
            executor.add_node(n)
        pub = wall.create_publisher(ClockMsg, "/clock", 10)
        msg = ClockMsg()
        msg.clock.sec, msg.clock.nanosec = 1234, 500_000_000
        expected = 1234_500_000_000
        deadline = time.monotonic() + 60.0  # discovery on a loaded machine
        while time.monotonic() < deadline:
            if all(n.get_clock().now().nanoseconds == expected for n in nodes):
                break
            pub.publish(msg)
            executor.spin_once(timeout_sec=0.05)
        assert [n.get_clock().now().nanoseconds for n in nodes] == [expected] * 3
        assert wall.get_clock().now().nanoseconds > 10 * expected  # system time, 2026
        executor.shutdown()
    finally:
        rclpy.shutdown(context=context)


def test_a_single_sim_time_node_keeps_its_own_subscription():
    import rclpy
    from rclpy.parameter import Parameter

    from usv_common.ros.node import share_sim_clock

    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        only = rclpy.create_node(
            "only", context=context, parameter_overrides=[Parameter("use_sim_time", value=True)]
        )
        assert share_sim_clock([only, rclpy.create_node("wall", context=context)]) == 0
        assert _clock_subscriptions(only) == 1
    finally:
        rclpy.shutdown(context=context)
