"""The simulator's world with several hulls (``boats``): each boat's own namespaced topics,
commands to one hull move only that hull, one /clock, an injected thruster failure
(``thrusters_fail_at``) leaves its hull unmoved; bad fleet parameters stop the node."""

from __future__ import annotations

import time

import pytest
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu

from support.nodes import CONFIG, MISSIONS
from usv_common import topics
from usv_common.ros.qos import COMMAND, SENSOR
from usv_msgs.msg import ThrusterCommand

pytestmark = pytest.mark.ros

CALM = {"environment.disturbance_std": [0.0, 0.0, 0.0], "environment.disturbance_bound": [0.0] * 3}
HOMES = [0.0, 0.0, 10.0, 0.0]


def seconds(stamp) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


def test_two_hulls_in_one_world(node_process, ros_node):
    truth: dict[str, list[Odometry]] = {"boat1": [], "boat2": []}
    imu: dict[str, list[Imu]] = {"boat1": [], "boat2": []}
    clock: list[float] = []
    for b in truth:
        ros_node.create_subscription(
            Odometry, f"/{b}/{topics.GROUND_TRUTH}", truth[b].append, COMMAND
        )
        ros_node.create_subscription(Imu, f"/{b}/{topics.IMU}", imu[b].append, SENSOR)
    ros_node.create_subscription(Clock, topics.CLOCK, lambda m: clock.append(seconds(m.clock)), 10)
    push = {
        b: ros_node.create_publisher(ThrusterCommand, f"/{b}/{topics.THRUSTER_COMMAND}", COMMAND)
        for b in truth
    }
    sim = node_process(
        "usv_sim",
        "simulator",
        params_files=[CONFIG / "sim.yaml"],
        params={
            **CALM,
            "real_time_factor": 5.0,
            "mission_file": str(MISSIONS / "01_convex_rect.geojson"),
            "boats": ["boat1", "boat2"],
            "boat_homes": HOMES,
            "thrusters_fail_at": [0.0, -1.0],  # boat1's thrusters dead from the start
        },
    )
    started = lambda: all(truth.values()) and all(imu.values()) and clock  # noqa: E731
    assert ros_node.spin_until(started, timeout=30.0), sim.output()
    first = {b: truth[b][0].pose.pose.position for b in truth}
    assert (first["boat1"].x, first["boat1"].y) == pytest.approx((0.0, 0.0), abs=1e-6)
    assert (first["boat2"].x, first["boat2"].y) == pytest.approx((10.0, 0.0), abs=1e-6)

    def command() -> bool:  # both forward, stamped at the world's time: only boat2 moves
        msg = ThrusterCommand()
        t = clock[-1]
        msg.header.stamp.sec, msg.header.stamp.nanosec = int(t), int((t % 1.0) * 1e9)
        msg.force = [5.0, 5.0, 5.0, 5.0]
        for pub in push.values():
            pub.publish(msg)
        return bool(clock) and clock[-1] >= t0 + 4.0

    t0 = clock[-1]
    assert ros_node.spin_until(command, timeout=60.0), sim.output()
    ros_node.spin_until(lambda: False, timeout=0.5)
    last = {b: truth[b][-1].pose.pose.position for b in truth}
    moved = {b: abs(last[b].x - first[b].x) + abs(last[b].y - first[b].y) for b in truth}
    assert moved["boat2"] > 0.5 and moved["boat1"] < 0.05, moved
    assert "boat1: thrusters failed (injected)" in sim.output()
    # One world on one clock: both hulls stamp on the same sim time grid (compared as sets:
    # a loaded machine may deliver one topic's latest messages later than the other's).
    stamps = {b: {(m.header.stamp.sec, m.header.stamp.nanosec) for m in truth[b]} for b in truth}
    common = stamps["boat1"] & stamps["boat2"]
    assert len(common) >= 0.9 * min(map(len, stamps.values())), {
        b: len(v) for b, v in stamps.items()
    }
    assert sim.alive()


@pytest.mark.parametrize(
    "params, fault",
    [
        ({"boats": ["boat1", "boat2"], "boat_homes": [0.0, 0.0]}, "boat_homes"),
        ({"boats": ["boat1", "boat1"], "boat_homes": HOMES}, "distinct"),
        (
            {"boats": ["boat1", "boat2"], "boat_homes": HOMES, "thrusters_fail_at": [1.0]},
            "thrusters_fail_at",
        ),
    ],
)
def test_bad_fleet_parameters_stop_the_node(node_process, params, fault):
    sim = node_process(
        "usv_sim",
        "simulator",
        params_files=[CONFIG / "sim.yaml"],
        params={"mission_file": str(MISSIONS / "01_convex_rect.geojson"), **params},
    )
    deadline = time.monotonic() + 30.0
    while sim.alive() and time.monotonic() < deadline:
        time.sleep(0.05)
    out = sim.output()
    assert sim.stop() == 2, out
    assert fault in out and "Traceback" not in out, out
