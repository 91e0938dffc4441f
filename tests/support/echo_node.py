"""A separate process that echoes every usv_msgs message type and answers PlanMission.

For each message type T it subscribes ``roundtrip/T`` and republishes what it receives,
unchanged, on ``roundtrip/T/echo``. The PlanMission service answers with the request's
mission_file in ``message`` and lane_spacing in ``plan.lane_spacing``.
"""

import sys

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

import usv_msgs.msg
import usv_msgs.srv
from usv_common.ros import STOP

MESSAGE_TYPES = [
    "ThrusterCommand",
    "ThrusterPwm",
    "CoverageCell",
    "PathSegment",
    "CoveragePlan",
    "FollowerStatus",
]


def main() -> int:
    # As the nodes do (usv_common.ros): a stop signal is recorded, never raised in a callback.
    STOP.install()
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("usv_msgs_echo")
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    keep = []
    for name in MESSAGE_TYPES:
        cls = getattr(usv_msgs.msg, name)
        pub = node.create_publisher(cls, f"roundtrip/{name}/echo", qos)
        keep.append(node.create_subscription(cls, f"roundtrip/{name}", pub.publish, qos))

    def plan(request, response):
        response.success = True
        response.message = request.mission_file
        response.plan.lane_spacing = request.lane_spacing
        return response

    node.create_service(usv_msgs.srv.PlanMission, "roundtrip/plan_mission", plan)
    print("echo ready", flush=True)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while not STOP:
            executor.spin_once(timeout_sec=0.1)
    finally:
        STOP.ignore()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
