"""max_command_lead: the simulator waits for the control loop instead of outrunning it, and
runs on when the controller is gone (a dead node must not freeze the world)."""

import time

import pytest
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock

from support.nodes import DATUM_PARAMS
from usv_common import topics
from usv_common.ros.qos import COMMAND
from usv_msgs.msg import ThrusterCommand

pytestmark = pytest.mark.ros


def test_sim_time_waits_for_commands_then_runs_on_without_them(node_process, ros_node):
    clock = []
    ros_node.create_subscription(
        Clock, topics.CLOCK, lambda m: clock.append(m.clock.sec + 1e-9 * m.clock.nanosec), 10
    )
    pub = ros_node.create_publisher(ThrusterCommand, topics.THRUSTER_COMMAND, COMMAND)
    node_process(
        "usv_sim",
        "simulator",
        params={
            **DATUM_PARAMS,
            "real_time_factor": 2.0,
            "max_command_lead": 0.1,
            "lead_wait_timeout": 2.0,
            "enable_imu": False,
            "enable_gps": False,
        },
    )
    assert ros_node.spin_until(lambda: clock and clock[-1] >= 0.5, timeout=20.0)
    # Stamped 0.5 s ahead, so that the hold point lies ahead of the sim even if delivery is slow.
    stamp = clock[-1] + 0.5
    command = ThrusterCommand(force=[0.0] * 4)
    command.header.stamp.sec, command.header.stamp.nanosec = int(stamp), int((stamp % 1) * 1e9)
    pub.publish(command)
    # Within the wait timeout sim time stops at the newest command's stamp + the lead ...
    ros_node.spin_until(lambda: False, timeout=1.2)  # free-running: 2.4 s of sim time
    assert stamp + 0.05 <= clock[-1] <= stamp + 0.1 + 1e-6, (stamp, clock[-1])
    held = clock[-1]
    # ... and after it (no command for 2 s wall) the simulator runs on at its factor.
    assert ros_node.spin_until(lambda: clock[-1] > held + 1.0, timeout=5.0)


def test_sim_runs_in_real_time_until_the_first_estimate(node_process, ros_node):
    """With lead_estimate_topic, the estimator's start-up costs its wall time of drift, not
    factor times that; once estimates flow the factor is back."""
    clock = []  # (sim s, wall s)
    ros_node.create_subscription(
        Clock,
        topics.CLOCK,
        lambda m: clock.append((m.clock.sec + 1e-9 * m.clock.nanosec, time.monotonic())),
        10,
    )
    pub = ros_node.create_publisher(Odometry, topics.ODOMETRY, COMMAND)
    node_process(
        "usv_sim",
        "simulator",
        params={
            **DATUM_PARAMS,
            "real_time_factor": 10.0,
            "max_command_lead": 0.1,
            "lead_wait_timeout": 0.5,
            "lead_estimate_topic": topics.ODOMETRY,
            "enable_imu": False,
            "enable_gps": False,
        },
    )
    assert ros_node.spin_until(lambda: clock and clock[-1][0] > 0.2, timeout=20.0)
    s0, w0 = clock[-1]
    ros_node.spin_until(lambda: False, timeout=1.5)
    s1, w1 = clock[-1]
    assert (s1 - s0) / (w1 - w0) < 1.5, (s0, s1, w1 - w0)  # about real time, not 10x
    # One estimate: the sim holds at its stamp + the lead, then (no estimate for the wait
    # timeout) runs on at 10x: the start-up pace is over.
    odom = Odometry()
    odom.header.stamp.sec, odom.header.stamp.nanosec = int(s1), int((s1 % 1) * 1e9)
    pub.publish(odom)
    assert ros_node.spin_until(lambda: clock[-1][0] > s1 + 5.0, timeout=3.0), clock[-1]


def test_lead_parameters_are_validated(node_process):
    proc = node_process("usv_sim", "simulator", params={"max_command_lead": -1.0})
    deadline = time.monotonic() + 15.0
    while proc.alive() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert proc.stop() == 2 and "max_command_lead" in proc.output()
