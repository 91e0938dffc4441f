"""ROS 2 node ``thrust_allocator``: ``cmd_wrench`` -> ``thrusters/command`` (N per thruster).

Each valid geometry_msgs/WrenchStamped (frame base_link; force.x, force.y, torque.z used)
is allocated at once (usv_control.allocation: null space first, then direction-preserving
scaling within the forward/reverse limits) and published as usv_msgs/ThrusterCommand in the
thruster order of usv_common.vehicle, with the wrench's stamp (the node clock if unstamped).
A wrench that is not finite or not in base_link gives zero thrust at once, and so does one
stamped more than ``wrench_timeout`` away from now (an unstamped one is accepted); when no valid
wrench has come for ``wrench_timeout`` (node clock, so sim time with ``use_sim_time``) a
watchdog publishes zero thrust at ``watchdog_hz``.
"""

from __future__ import annotations

# First, before rclpy: from here a Ctrl-C during start-up is a clean stop (usv_common.ros).
import usv_common.ros  # noqa: F401

# isort: split
import math
import time
from dataclasses import dataclass, field

import numpy as np
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node

from usv_common import frames, topics
from usv_common.ros import cdr
from usv_common.ros.clock import now_ns
from usv_common.ros.node import main_for
from usv_common.ros.params import declare_config
from usv_common.ros.qos import COMMAND
from usv_common.vehicle import VehicleModel
from usv_control.allocation import ThrustAllocator
from usv_msgs.msg import ThrusterCommand

#: Seconds (wall) between two logs of the same kind of problem.
LOG_PERIOD = 2.0


@dataclass
class AllocatorConfig:
    wrench_timeout: float = field(
        default=0.5,
        metadata={"doc": "no valid wrench for this long -> zero thrust (node clock), s"},
    )
    watchdog_hz: float = field(
        default=10.0, metadata={"doc": "rate of the zero-thrust watchdog check, Hz"}
    )

    def __post_init__(self) -> None:
        if not self.wrench_timeout > 0.0:
            raise ValueError(f"wrench_timeout must be > 0, got {self.wrench_timeout}")
        if not self.watchdog_hz > 0.0:
            raise ValueError(f"watchdog_hz must be > 0, got {self.watchdog_hz}")


class ThrustAllocatorNode(Node):
    def __init__(self, **node_options) -> None:
        # node_options: rclpy Node keywords (cli_args, context, ...) when composed in one process
        super().__init__("thrust_allocator", **node_options)
        self.cfg = declare_config(self, AllocatorConfig)
        # vehicle.*: the thruster geometry, limits and gains (scripts/identify.sh's file).
        self.vehicle = declare_config(self, VehicleModel, "vehicle.")
        self.allocator = ThrustAllocator(self.vehicle)
        self.last_valid: float | None = None
        self.timed_out = True
        self._last_log: dict[str, float] = {}
        self.pub = self.create_publisher(ThrusterCommand, topics.THRUSTER_COMMAND, COMMAND)
        # Published as its bytes (usv_common.ros.cdr): no ThrusterCommand object per command.
        self._command_encoder = cdr.thruster_command_encoder(
            frames.BASE_LINK, self.allocator.matrix.shape[1]
        )
        # Raw: the wrench is read from the bytes (usv_common.ros.cdr), no WrenchStamped object
        # (four nested messages) per command.
        self.create_subscription(
            WrenchStamped, topics.CMD_WRENCH, self.on_wrench, COMMAND, raw=True
        )
        self.create_timer(1.0 / self.cfg.watchdog_hz, self.on_watchdog)
        veh = self.vehicle
        self.get_logger().info(
            f"thrust_allocator: {veh.thruster_count} thrusters, limits -{veh.max_reverse_thrust:g}"
            f" / +{veh.max_forward_thrust:g} N, wrench timeout {self.cfg.wrench_timeout:g} s"
        )

    def _now(self) -> float:
        return now_ns(self.get_clock()) * 1e-9

    def _throttled(self, key: str, text: str, level: str = "warning") -> None:
        now = time.monotonic()
        if now - self._last_log.get(key, -math.inf) >= LOG_PERIOD:
            self._last_log[key] = now
            # rclpy ties a severity to each logging call site: one site per severity.
            if level == "info":
                self.get_logger().info(text)
            else:
                self.get_logger().warning(text)

    def _publish(self, forces: np.ndarray, stamp: tuple[int, int] | None = None) -> None:
        """``stamp`` (sec, nanosec): the wrench's (the command is for the time the wrench was
        computed for); None (watchdog, rejections): the node clock."""
        if stamp is None:
            stamp = divmod(now_ns(self.get_clock()), 1_000_000_000)
        self.pub.publish(
            self._command_encoder.encode(*stamp, *np.asarray(forces, dtype=float).tolist())
        )

    def _zero(self) -> None:
        self._publish(np.zeros(self.allocator.matrix.shape[1]))

    def on_wrench(self, data: bytes) -> None:
        try:
            msg = cdr.wrench_stamped(data)
        except ValueError as exc:
            self._throttled("bytes", f"wrench rejected: unreadable ({exc}); zero thrust")
            self._zero()
            return
        frame = msg.frame_id
        if not (frame in ("", frames.BASE_LINK) or frame.endswith("/" + frames.BASE_LINK)):
            self._throttled("frame", f"wrench rejected: frame '{frame}' is not base_link")
            self._zero()
            return
        stamp = msg.stamp
        now = self._now()
        age = now - stamp
        if stamp > 0.0 and abs(age) > self.cfg.wrench_timeout:  # unstamped (0) is accepted
            self._throttled("old", f"wrench rejected: stamped {age:.2f} s from now; zero thrust")
            self._zero()
            return
        res = self.allocator.allocate(np.array([msg.force[0], msg.force[1], msg.torque[2]]))
        if not res.valid:
            self._throttled("nan", "wrench rejected: not finite; zero thrust")
            self._zero()
            return
        self.last_valid = now
        if self.timed_out:
            self.timed_out = False
            self.get_logger().info("wrench commands arriving: allocating")
        if res.saturated:
            self._throttled(
                "sat",
                f"thrust saturated: delivering {100 * res.scale:.0f} % of the demanded wrench",
                "info",
            )
        self._publish(res.forces, cdr.header_time(data) if stamp > 0.0 else None)

    def on_watchdog(self) -> None:
        now = self._now()
        stale = self.last_valid is None or abs(now - self.last_valid) > self.cfg.wrench_timeout
        if stale:
            if not self.timed_out:
                self.timed_out = True
                self.get_logger().warning(
                    f"no valid wrench for {self.cfg.wrench_timeout:g} s: zero thrust"
                )
            self._zero()


main = main_for(ThrustAllocatorNode)
