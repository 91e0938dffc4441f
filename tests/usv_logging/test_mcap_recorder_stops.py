"""However the recorder is stopped, its bag opens with rosbags (as ``ros2 bag`` would open it):
SIGINT once, twice (a terminal's Ctrl-C under launch), during start-up, SIGTERM, and SIGKILL.

What it holds is every message from the first one recorded on, in order and without a gap, up
to the moment of the stop: a clean stop loses nothing that was written, SIGKILL only the open
chunk (messages that arrived in the last ``flush_interval``; their age bound is tested on the
writer itself in test_mcap_bag_crash.py)."""

from __future__ import annotations

import os
import signal

import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader

pytestmark = pytest.mark.ros

STOPS = {
    "sigint": (signal.SIGINT,),
    "sigint_twice": (signal.SIGINT, signal.SIGINT),
    "sigterm": (signal.SIGTERM,),
    "sigkill": (signal.SIGKILL,),
    "sigint_during_start_up": (signal.SIGINT,),
}


def _values(bag) -> list[float]:
    with Reader(bag) as plain:  # the rosbag2 directory reader: metadata.yaml and the files
        if not plain.connections:
            return []  # nothing subscribed yet (AnyReader refuses a bag without types)
    with AnyReader([bag]) as r:
        return [
            float(r.deserialize(raw, c.msgtype).force[0])
            for c, _, raw in r.messages()
            if c.topic == "/thrusters/command"
        ]


@pytest.mark.parametrize("stop", list(STOPS))
def test_bag_opens_with_rosbags_after_any_stop(stop, tmp_path, node_process, ros_node):
    from usv_msgs.msg import ThrusterCommand

    bag = tmp_path / "bag"
    # Reliable with a deep history: no message is dropped on the way, even on a loaded machine,
    # so any gap would be the recorder's.
    reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    pub = ros_node.create_publisher(ThrusterCommand, "thrusters/command", reliable)
    rec = node_process(
        "usv_logging",
        "mcap_recorder",
        params={"output": str(bag), "discovery_period": 0.2, "topics": ["thrusters/command"]},
    )
    sent = 0

    def publish_for(seconds: float, until=lambda: False) -> bool:
        nonlocal sent

        def step() -> bool:
            nonlocal sent
            pub.publish(ThrusterCommand(force=[float(sent), 0.0, 0.0, 0.0]))
            sent += 1
            return until()

        return ros_node.spin_until(step, seconds)

    if stop == "sigint_during_start_up":
        # The bag exists (the node is being built), nothing is subscribed yet.
        assert publish_for(30.0, lambda: (bag / "metadata.yaml").exists()), rec.output()
    else:
        assert rec.wait_for_output("recording /thrusters/command", 30.0), rec.output()
        assert publish_for(10.0, lambda: pub.get_subscription_count() > 0)
        # Recording: what it wrote is already readable, before any stop.
        assert publish_for(30.0, lambda: len(_values(bag)) > 20), rec.output()
        publish_for(0.3)
    for i, sig in enumerate(STOPS[stop]):
        if i:
            publish_for(0.05)
        os.killpg(rec.pid, sig)
    assert publish_for(30.0, lambda: not rec.alive()), rec.output()
    out = rec.output()
    code = rec.stop()
    assert code == (-signal.SIGKILL if stop == "sigkill" else 0), out
    assert "Traceback" not in out

    values = _values(bag)
    if stop == "sigint_during_start_up":
        assert values == [] or values == [values[0] + k for k in range(len(values))]
        return
    assert values, out
    # From the first recorded message on: each one, in order, no gap.
    assert values == [values[0] + k for k in range(len(values))]
    assert values[-1] < sent
