"""usv_common.ros.node.run_nodes stops on SIGINT while its executor is never idle.

The EventsExecutor does not honour a spin slice's timeout while events keep coming: a stack
whose simulation never waits for wall time (the lockstep's own pace) must still see a stop
request and exit 0, as an idle one does."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

pytestmark = pytest.mark.ros

BUSY = textwrap.dedent(
    """
    import sys
    from rclpy.node import Node
    from std_msgs.msg import Empty
    from usv_common.ros.node import run_nodes

    class Busy(Node):
        # Each message's callback publishes the next one: the queue never runs dry.
        def __init__(self):
            super().__init__("busy_stack")
            self.pub = self.create_publisher(Empty, "~/ping", 10)
            self.create_subscription(Empty, "~/ping", self.on_ping, 10)
            self.count = 0
            self.kick = self.create_timer(0.05, lambda: self.count or self.pub.publish(Empty()))

        def on_ping(self, _msg):
            self.count += 1
            if self.count == 2000:
                print("busy", flush=True)
            self.pub.publish(Empty())

    sys.exit(run_nodes([Busy]))
    """
)


def test_a_node_that_is_never_idle_stops_cleanly_on_sigint():
    proc = subprocess.Popen(
        [sys.executable, "-c", BUSY], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        assert proc.stdout.readline().strip() == "busy", proc.stderr.read()
        time.sleep(0.3)  # spinning without a pause, well past a slice
        os.kill(proc.pid, signal.SIGINT)
        assert proc.wait(timeout=30.0) == 0, proc.stderr.read()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
