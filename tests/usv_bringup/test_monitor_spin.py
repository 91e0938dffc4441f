"""mission_runner.Monitor.spin_for ends its period while messages keep coming.

The EventsExecutor does not honour a spin's timeout while its queue never runs dry (the ground
truth at 20 Hz of sim time, at 25x, once a run is done): the runner then saw the end seconds
late while the simulation ran on. In a child process, so that a spin that never returns fails
the test instead of hanging it."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

pytestmark = pytest.mark.ros

FLOOD = textwrap.dedent(
    """
    import time
    from std_msgs.msg import Empty
    from usv_bringup.mission_runner import Monitor

    monitor = Monitor("spin_for_flood")
    node = monitor.node
    pub = node.create_publisher(Empty, "~/flood", 10)
    count = [0]

    def on_message(_msg):  # each message publishes the next: the queue never runs dry
        count[0] += 1
        pub.publish(Empty())

    node.create_subscription(Empty, "~/flood", on_message, 10)
    deadline = time.monotonic() + 60.0  # discovery on a loaded machine
    while count[0] == 0 and time.monotonic() < deadline:
        pub.publish(Empty())
        monitor.spin_for(0.05)
    assert count[0] > 0, "no message"
    for _ in range(3):  # each period ends although the flood goes on
        before = count[0]
        monitor.spin_for(0.1)
        assert count[0] > before
    monitor.close()
    print("ok", flush=True)
    """
)


def test_spin_for_returns_while_a_flood_of_messages_keeps_the_executor_busy():
    try:
        done = subprocess.run(
            [sys.executable, "-c", FLOOD], capture_output=True, text=True, timeout=120.0
        )
    except subprocess.TimeoutExpired:
        pytest.fail("Monitor.spin_for never returned while messages kept coming")
    assert done.stdout.strip() == "ok", done.stderr[-2000:]
