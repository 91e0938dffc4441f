"""The simulator's battery over real DDS: sensor_msgs/BatteryState on `battery`, the recharge
service refused away from home and accepted there, bad battery parameters."""

from __future__ import annotations

import math
import time

import pytest
from nav_msgs.msg import Odometry
from sensor_msgs.msg import BatteryState
from std_srvs.srv import Trigger

from support.nodes import CONFIG, MISSIONS
from usv_common import topics
from usv_common.ros.qos import COMMAND
from usv_msgs.msg import ThrusterCommand

pytestmark = pytest.mark.ros

CALM = {"environment.disturbance_std": [0.0, 0.0, 0.0], "environment.disturbance_bound": [0.0] * 3}
LAKE = {"mission_file": str(MISSIONS / "paper_lake.geojson")}


def call(ros_node, client, timeout: float = 5.0):
    future = client.call_async(Trigger.Request())
    assert ros_node.spin_until(future.done, timeout)
    return future.result()


def test_battery_state_drains_and_recharges_only_at_home(node_process, ros_node):
    got: list[BatteryState] = []
    ros_node.create_subscription(BatteryState, topics.BATTERY, got.append, COMMAND)
    pub = ros_node.create_publisher(ThrusterCommand, topics.THRUSTER_COMMAND, COMMAND)
    sim = node_process(
        "usv_sim",
        "simulator",
        params_files=[CONFIG / "sim.yaml"],
        params={
            **CALM,
            **LAKE,
            "real_time_factor": 10.0,
            "battery_wh": 2.0,
            "recharge_radius": 0.5,
        },
    )
    assert ros_node.spin_until(lambda: len(got) >= 4, 20.0), sim.output()
    first = got[0]
    assert first.header.frame_id == "base_link" and first.present
    assert first.power_supply_technology == BatteryState.POWER_SUPPLY_TECHNOLOGY_LION
    assert first.current < 0.0  # ROS convention: discharging is negative
    assert 0.0 < got[-1].percentage < first.percentage <= 1.0
    assert first.design_capacity == pytest.approx(2.0 / 14.8)
    assert 12.0 < got[-1].voltage < 16.8

    # Drive away from home (5 N forward on every thruster), then ask for a recharge: refused.
    client = ros_node.create_client(Trigger, topics.BATTERY_RECHARGE_SERVICE)
    assert client.wait_for_service(timeout_sec=5.0)
    truth: list[Odometry] = []
    ros_node.create_subscription(Odometry, topics.GROUND_TRUTH, truth.append, COMMAND)
    assert ros_node.spin_until(lambda: bool(truth), 10.0)
    home = truth[0].pose.pose.position
    away = lambda: math.hypot(  # noqa: E731
        truth[-1].pose.pose.position.x - home.x, truth[-1].pose.pose.position.y - home.y
    )
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline and away() < 2.0:
        msg = ThrusterCommand()
        msg.header.stamp = truth[-1].header.stamp
        msg.force = [5.0] * 4
        pub.publish(msg)
        ros_node.spin_until(lambda: False, 0.02)
    assert away() >= 2.0, sim.output()
    reply = call(ros_node, client)
    assert not reply.success and "from home" in reply.message, reply.message
    # Thrust drains faster than the hotel load alone did before it.
    assert got[-1].percentage < first.percentage, sim.output()
    assert sim.alive()


def test_recharge_at_home_refills(node_process, ros_node):
    got: list[BatteryState] = []
    ros_node.create_subscription(BatteryState, topics.BATTERY, got.append, COMMAND)
    sim = node_process(
        "usv_sim",
        "simulator",
        params_files=[CONFIG / "sim.yaml"],
        params={**CALM, **LAKE, "real_time_factor": 10.0, "battery_wh": 1.0},
    )
    assert ros_node.spin_until(lambda: len(got) >= 2 and got[-1].percentage < 0.97, 30.0)
    client = ros_node.create_client(Trigger, topics.BATTERY_RECHARGE_SERVICE)
    assert client.wait_for_service(timeout_sec=5.0)
    reply = call(ros_node, client)
    assert reply.success, reply.message
    n = len(got)
    assert ros_node.spin_until(lambda: len(got) > n + 1, 10.0)
    assert max(m.percentage for m in got[n:]) > 0.99, sim.output()


@pytest.mark.parametrize("params", [{"battery_wh": float("nan")}, {"battery_initial_soc": 1.5}])
def test_bad_battery_parameters_exit_with_a_one_line_error(node_process, params):
    sim = node_process("usv_sim", "simulator", params={**LAKE, **params})
    deadline = time.monotonic() + 10.0
    while sim.alive() and time.monotonic() < deadline:
        time.sleep(0.05)
    out = sim.output()
    assert sim.stop() == 2, out
    assert "battery" in out and "Traceback" not in out, out
