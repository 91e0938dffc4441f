"""Reading a node's clock in a hot callback.

``Clock.now()`` builds an rclpy ``Time`` (argument checks, a new C++ time point) for every read;
the recorder reads its clock for every message it records, the EKF, the follower and the
allocator for every message they take. ``now_ns`` reads the same clock without that object:
about half the cost (rclpy on this machine: ~6 us instead of ~11 us per read).
"""

from __future__ import annotations

from rclpy.clock import Clock


def now_ns(clock: Clock) -> int:
    """``clock.now().nanoseconds``: the clock's time now (ns; ROS time under use_sim_time)."""
    with clock.handle:
        return clock.handle.get_now().nanoseconds
