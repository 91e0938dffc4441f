"""Every usv_msgs interface crosses a process boundary over Fast DDS intact."""

import os
import pathlib
import signal
import subprocess
import sys

import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy

import usv_msgs.msg
import usv_msgs.srv
from support.echo_node import MESSAGE_TYPES
from support.messages import populated

pytestmark = pytest.mark.ros
ECHO = pathlib.Path(__file__).resolve().parents[1] / "support" / "echo_node.py"


@pytest.fixture
def echo_process():
    proc = subprocess.Popen(
        [sys.executable, str(ECHO)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)},
        text=True,
    )
    assert proc.stdout.readline().strip() == "echo ready"
    yield proc
    proc.send_signal(signal.SIGINT)
    assert proc.wait(10) == 0


def test_every_message_type_round_trips_between_processes(echo_process, ros_node):
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    received = {}
    publishers = {}
    for name in MESSAGE_TYPES:
        cls = getattr(usv_msgs.msg, name)
        publishers[name] = ros_node.create_publisher(cls, f"roundtrip/{name}", qos)
        ros_node.create_subscription(
            cls, f"roundtrip/{name}/echo", lambda m, n=name: received.setdefault(n, m), qos
        )
    sent = {name: populated(getattr(usv_msgs.msg, name), seed=5) for name in MESSAGE_TYPES}

    def publish_missing():
        for name in MESSAGE_TYPES:
            if name not in received:
                publishers[name].publish(sent[name])
        return len(received) == len(MESSAGE_TYPES)

    assert ros_node.spin_until(publish_missing, timeout=20.0), f"echoed only {sorted(received)}"
    for name in MESSAGE_TYPES:
        assert received[name] == sent[name], name
    # The populated plan really carries nested content (cells, segments, path poses).
    plan = received["CoveragePlan"]
    assert len(plan.cells) == 2 and len(plan.cells[0].polygon) == 2
    assert len(plan.path.poses) == 2 and plan.path.poses[1].pose.position.x != 0.0


def test_plan_mission_service_round_trips(echo_process, ros_node):
    client = ros_node.create_client(usv_msgs.srv.PlanMission, "roundtrip/plan_mission")
    assert ros_node.spin_until(lambda: client.service_is_ready(), timeout=20.0)
    request = usv_msgs.srv.PlanMission.Request(mission_file="lake.geojson", lane_spacing=2.5)
    future = client.call_async(request)
    assert ros_node.spin_until(future.done, timeout=10.0)
    response = future.result()
    assert response.success and response.message == "lake.geojson"
    assert response.plan.lane_spacing == 2.5


def test_enumeration_constants_are_distinct():
    states = [
        getattr(usv_msgs.msg.FollowerStatus, n)
        for n in dir(usv_msgs.msg.FollowerStatus)
        if n.startswith("STATE_")
    ]
    kinds = [
        getattr(usv_msgs.msg.PathSegment, n)
        for n in dir(usv_msgs.msg.PathSegment)
        if n.startswith("TYPE_")
    ]
    assert len(states) == len(set(states)) == 7  # with PAUSED and RETURNING (operator)
    assert len(kinds) == len(set(kinds)) == 3
    assert usv_msgs.msg.ThrusterPwm.PULSE_NEUTRAL_US == 1500
