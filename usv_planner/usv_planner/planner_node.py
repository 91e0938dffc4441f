"""``coverage_planner``: plans coverage missions; publishes the plan (latched) in ``map``.

Parameters (``PlannerConfig``): mission_file, lane_spacing (<= 0: the file's), safety_distance.
Plans the parameter's mission at start (if set) and on every ``PlanMission`` request at
``usv_common.topics.PLAN_MISSION_SERVICE``; publishes usv_msgs/CoveragePlan on coverage/plan and
nav_msgs/Path on coverage/path with transient-local QoS, so a late joiner gets the last plan.
A bad mission or request gets success = false and a one-line message; the node keeps running.
"""

from __future__ import annotations

# First, before rclpy: from here a Ctrl-C during start-up is a clean stop (usv_common.ros).
import usv_common.ros  # noqa: F401

# isort: split
import math
from dataclasses import dataclass, field

import numpy as np
from geometry_msgs.msg import Point, PoseStamped
from nav_msgs.msg import Path
from rclpy.node import Node

from usv_common import frames, topics
from usv_common.ros import qos
from usv_common.ros.node import main_for
from usv_common.ros.params import declare_config
from usv_msgs.msg import CoverageCell, CoveragePlan, PathSegment
from usv_msgs.srv import PlanMission
from usv_planner.api import Plan, PlanningError, plan_mission_file
from usv_planner.mission import DEFAULT_SAFETY_DISTANCE, MissionError

_SEGMENT_TYPES = {
    "lane": PathSegment.TYPE_LANE,
    "turn": PathSegment.TYPE_TURN,
    "transit": PathSegment.TYPE_TRANSIT,
}


@dataclass
class PlannerConfig:
    mission_file: str = field(
        default="", metadata={"doc": "mission GeoJSON planned at start; empty: wait for requests"}
    )
    lane_spacing: float = field(
        default=0.0, metadata={"doc": "lane spacing w, m; <= 0: the mission file's"}
    )
    safety_distance: float = field(
        default=DEFAULT_SAFETY_DISTANCE,
        metadata={"doc": "m the boat's centre keeps from land, islands and dead zones"},
    )

    def __post_init__(self) -> None:
        if not (math.isfinite(self.safety_distance) and self.safety_distance >= 0.0):
            raise ValueError(f"safety_distance must be >= 0 m, got {self.safety_distance}")


def path_message(xy: np.ndarray, header) -> Path:
    """nav_msgs/Path of a polyline (N, 2) m; pose orientation = direction of travel."""
    msg = Path(header=header)
    d = np.diff(xy, axis=0)
    yaw = np.arctan2(d[:, 1], d[:, 0]) if len(d) else np.zeros(0)
    yaw = np.concatenate([yaw, yaw[-1:]]) if len(yaw) else np.zeros(len(xy))
    for (x, y), psi in zip(xy, yaw, strict=True):
        pose = PoseStamped(header=header)
        pose.pose.position.x, pose.pose.position.y = float(x), float(y)
        q = frames.yaw_to_quaternion(float(psi))
        o = pose.pose.orientation
        o.x, o.y, o.z, o.w = q
        msg.poses.append(pose)
    return msg


def plan_to_msg(plan: Plan, header) -> CoveragePlan:
    """usv_msgs/CoveragePlan of a plan (map frame)."""
    m = plan.mission
    st = plan.stats
    msg = CoveragePlan(header=header)
    msg.mission_name = m.name
    msg.datum_latitude = m.frame.datum_lat
    msg.datum_longitude = m.frame.datum_lon
    msg.lane_spacing = plan.lane_spacing
    msg.home = Point(x=float(m.home[0]), y=float(m.home[1]), z=0.0)
    for cell in plan.cells:
        ring = np.asarray(cell.polygon.exterior.coords)[:-1]
        msg.cells.append(
            CoverageCell(
                id=cell.id,
                region_id=cell.region_id,
                polygon=[Point(x=float(x), y=float(y), z=0.0) for x, y in ring],
                sweep_angle=float(cell.sweep_angle),
                altitude=float(cell.altitude),
                lane_count=int(cell.lane_count),
                visit_order=int(cell.visit_order),
            )
        )
    for seg in plan.segments:
        msg.segments.append(
            PathSegment(
                type=_SEGMENT_TYPES[seg.kind],
                cell_id=int(seg.cell_id),
                start_index=int(seg.start),
                end_index=int(seg.end),
                length=float(seg.length),
            )
        )
    msg.path = path_message(plan.path, header)
    msg.length = float(st["length_m"])
    msg.lane_length = float(st["lane_length_m"])
    msg.transit_length = float(st["transit_length_m"])
    msg.turns = int(st["turns"])
    msg.swept_fraction = float(st["swept_fraction"])
    msg.planning_time = float(st["cpu_s"])
    msg.unreachable_targets = list(plan.unreachable_targets)
    return msg


def summary(plan: Plan) -> str:
    st = plan.stats
    text = (
        f"planned '{plan.mission.name}': {st['cells']} cells, {st['turns']} turns, "
        f"{st['length_m']:.1f} m (lanes {st['lane_length_m']:.1f} m), swept "
        f"{st['swept_fraction']:.4f}, {st['cpu_s']:.3f} s CPU"
    )
    if plan.unreachable_targets:
        text += f"; unreachable: {', '.join(plan.unreachable_targets)}"
    return text


class CoveragePlannerNode(Node):
    def __init__(self, **node_options) -> None:
        # node_options: rclpy Node keywords (cli_args, context, ...) when composed in one process
        super().__init__("coverage_planner", **node_options)
        self.config = declare_config(self, PlannerConfig)
        self.plan_pub = self.create_publisher(CoveragePlan, topics.COVERAGE_PLAN, qos.LATCHED)
        self.path_pub = self.create_publisher(Path, topics.COVERAGE_PATH, qos.LATCHED)
        self.service = self.create_service(
            PlanMission, topics.PLAN_MISSION_SERVICE, self._on_request
        )
        if self.config.mission_file:
            ok, message, _ = self.plan_and_publish(
                self.config.mission_file, self.config.lane_spacing, None, publish=True
            )
            if not ok:
                self.get_logger().error(f"cannot plan the start mission: {message}")
        else:
            self.get_logger().info("no mission_file: waiting for plan requests")

    def plan_and_publish(
        self, path: str, lane_spacing: float, start_xy, publish: bool
    ) -> tuple[bool, str, CoveragePlan | None]:
        try:
            plan = plan_mission_file(
                path,
                lane_spacing if lane_spacing > 0 else None,
                start_xy,
                self.config.safety_distance,
            )
        except (MissionError, PlanningError) as exc:
            return False, str(exc), None
        header = CoveragePlan().header
        header.frame_id = frames.MAP
        header.stamp = self.get_clock().now().to_msg()
        msg = plan_to_msg(plan, header)
        text = summary(plan)
        self.get_logger().info(text)
        if publish:
            self.plan_pub.publish(msg)
            self.path_pub.publish(msg.path)
        return True, text, msg

    def _on_request(self, request: PlanMission.Request, response: PlanMission.Response):
        path = request.mission_file or self.config.mission_file
        if not path:
            response.success = False
            response.message = "no mission_file in the request and none configured"
            self.get_logger().warning(f"plan request rejected: {response.message}")
            return response
        if not math.isfinite(request.lane_spacing):
            response.success = False
            response.message = f"lane_spacing must be finite, got {request.lane_spacing}"
            self.get_logger().warning(f"plan request rejected: {response.message}")
            return response
        start = None
        if request.use_start_pose:
            start = np.array([request.start_x, request.start_y])
            if not np.all(np.isfinite(start)):
                response.success = False
                response.message = "start pose must be finite"
                self.get_logger().warning(f"plan request rejected: {response.message}")
                return response
        lane_spacing = (
            request.lane_spacing if request.lane_spacing > 0 else self.config.lane_spacing
        )
        try:
            ok, message, msg = self.plan_and_publish(path, lane_spacing, start, request.publish)
        except Exception as exc:  # keep serving: one bad request must not end the node
            ok, message, msg = False, f"internal planner error: {type(exc).__name__}: {exc}", None
        response.success = ok
        response.message = message.splitlines()[0] if message else ""
        if msg is not None:
            response.plan = msg
        if not ok:
            self.get_logger().warning(f"plan request rejected: {response.message}")
        return response


main = main_for(CoveragePlannerNode)
