"""ROS 2 node ``manoeuvre``: plays the identification manoeuvre on ``thrusters/command``.

Runs INSTEAD of the follower and the allocator (``scripts/mission.sh --identify``; on the boat
with the bridge, under RC supervision). After ``start_delay`` s of node time (the EKF settles)
it publishes the forces of usv_control.manoeuvre.SEQUENCES[``sequence``] (default the
shipped IDENTIFICATION_SEQUENCE) at ``rate_hz``, logs each step, then commands zero thrust
and logs that the manoeuvre is done.
"""

from __future__ import annotations

# First, before rclpy: from here a Ctrl-C during start-up is a clean stop (usv_common.ros).
import usv_common.ros  # noqa: F401

# isort: split
from dataclasses import dataclass, field

from rclpy.node import Node

from usv_common import frames, topics
from usv_common.ros.node import main_for
from usv_common.ros.params import declare_config
from usv_common.ros.qos import COMMAND
from usv_control.manoeuvre import DEFAULT_SEQUENCE, SEQUENCES, ManoeuvrePlayer
from usv_msgs.msg import ThrusterCommand


@dataclass(frozen=True)
class ManoeuvreConfig:
    rate_hz: float = field(default=25.0, metadata={"doc": "command rate, Hz (node clock)"})
    start_delay: float = field(
        default=5.0, metadata={"doc": "s of node time before the first step (EKF settling)"}
    )
    sequence: str = field(
        default=DEFAULT_SEQUENCE,
        metadata={"doc": f"the steps flown: one of {sorted(SEQUENCES)} (usv_control.manoeuvre)"},
    )

    def __post_init__(self) -> None:
        if not 0.0 < self.rate_hz <= 200.0:
            raise ValueError(f"rate_hz must be in (0, 200], got {self.rate_hz}")
        if self.start_delay < 0.0:
            raise ValueError(f"start_delay must be >= 0 s, got {self.start_delay}")
        if self.sequence not in SEQUENCES:
            raise ValueError(f"sequence must be one of {sorted(SEQUENCES)}, got {self.sequence!r}")


class ManoeuvreNode(Node):
    def __init__(self, **node_options) -> None:
        super().__init__("manoeuvre", **node_options)
        self.cfg = declare_config(self, ManoeuvreConfig)
        self.player = ManoeuvrePlayer(SEQUENCES[self.cfg.sequence])
        self.pub = self.create_publisher(ThrusterCommand, topics.THRUSTER_COMMAND, COMMAND)
        self._start: float | None = None
        self._step = None
        self._done = False
        self.create_timer(1.0 / self.cfg.rate_hz, self._tick)
        self.get_logger().info(
            f"identification manoeuvre '{self.cfg.sequence}': {len(self.player.sequence)} steps, "
            f"{self.player.duration:.0f} s, starting {self.cfg.start_delay:g} s after the clock"
        )

    def _tick(self) -> None:
        now = self.get_clock().now()
        t = now.nanoseconds * 1e-9
        if t <= 0.0:
            return  # no sim clock yet
        if self._start is None:
            self._start = t + self.cfg.start_delay
        elapsed = t - self._start
        step = self.player.step_at(elapsed)
        if step is not self._step:
            self._step = step
            if step is not None:
                self.get_logger().info(f"step '{step.name}': {list(step.forces)} N")
            elif elapsed >= self.player.duration and not self._done:
                self._done = True
                self.get_logger().info("manoeuvre done: thrust zero")
        msg = ThrusterCommand()
        msg.header.stamp = now.to_msg()
        msg.header.frame_id = frames.BASE_LINK
        msg.force = [float(f) for f in self.player.forces_at(elapsed)]
        self.pub.publish(msg)


main = main_for(ManoeuvreNode)
