"""ROS helpers of the driver nodes: diagnostic_msgs from plain values, publishing from threads."""

from __future__ import annotations

from collections.abc import Mapping

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue


def status(
    name: str, hardware_id: str, level: int, message: str, values: Mapping[str, object]
) -> DiagnosticStatus:
    """One DiagnosticStatus; ``values`` are shown as strings (floats to 3 decimals)."""
    return DiagnosticStatus(
        level=bytes([int(level)]),
        name=name,
        message=message,
        hardware_id=hardware_id,
        values=[
            KeyValue(key=k, value=f"{v:.3f}" if isinstance(v, float) else str(v))
            for k, v in values.items()
        ],
    )


def array(stamp, statuses: list[DiagnosticStatus]) -> DiagnosticArray:
    msg = DiagnosticArray()
    msg.header.stamp = stamp
    msg.status = statuses
    return msg


def publish_from_thread(node, publisher, msg) -> bool:
    """Publish from a reader thread; False (silently) once the node's context has shut down.

    The reader threads of the drivers outlive the executor by a few milliseconds at shutdown.
    """
    if not node.context.ok():
        return False
    try:
        publisher.publish(msg)
    except Exception:  # noqa: BLE001 - rclpy raises RCLError/RuntimeError when shut down
        if node.context.ok():
            raise
        return False
    return True
