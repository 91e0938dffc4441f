"""ROS 2 node ``operator_station``: the operator's web page, served from the boat (or sim host).

    ros2 run usv_bringup operator_station --ros-args -p mission_file:=lake.geojson -p port:=8080

A thin shell around usv_bringup.operator_core.Station and usv_bringup.operator_http: this
module converts messages and calls services; the state and the HTTP interface live there.

Subscribes ``odometry/filtered`` (pose, speed), ``follower/status``, ``coverage/plan`` (the plan
the follower has, e.g. the one planned at start), ``/diagnostics`` (link and
sensor health), ``battery`` (sensor_msgs/BatteryState, if published) and ``/rosout`` (warnings
and errors of every node become lines in the page's event log). Plans through the planner's
``coverage/plan_mission`` service (publish = true, so the follower gets the plan; with the
follower's ``wait_for_start`` it waits for the operator's start); sends the operator's commands
to the follower's ``follower/command`` service; on ``stop`` it also publishes
``thrusters/stop`` = true (the bridge goes neutral even if the follower does not answer) and
releases it (false) on the next start, resume or return home.

The access token (``token``; empty: one is generated) is printed in the log with the page's
address. The server binds to ``host`` (127.0.0.1 by default; the boat's address on the boat).
"""

from __future__ import annotations

# First, before rclpy: from here a Ctrl-C during start-up is a clean stop (usv_common.ros).
import usv_common.ros  # noqa: F401

# isort: split
import math
import os
import threading
from dataclasses import dataclass, field

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import Log
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import BatteryState
from std_msgs.msg import Bool

from usv_bringup.operator_core import BackendError, PlanView, Station
from usv_bringup.operator_http import TOKEN_ENV, OperatorServer, ServerConfig
from usv_common import frames, topics
from usv_common.frames import quaternion_to_yaw
from usv_common.ros.node import main_for
from usv_common.ros.params import ConfigError, declare_config
from usv_common.ros.qos import COMMAND, LATCHED, SENSOR
from usv_msgs.msg import CoveragePlan, FollowerStatus, PathSegment
from usv_msgs.srv import FollowerCommand, PlanMission

SEGMENT_KINDS = {
    PathSegment.TYPE_LANE: "lane",
    PathSegment.TYPE_TURN: "turn",
    PathSegment.TYPE_TRANSIT: "transit",
}
ROSOUT_LEVELS = {30: "WARN", 40: "ERROR", 50: "ERROR"}
#: Nodes whose /rosout lines are not events: this node's own (the station logs its events).
_OWN_LOGGER = "operator_station"


@dataclass
class OperatorConfig:
    host: str = field(
        default="127.0.0.1",
        metadata={"doc": "address the page is served on (the boat's address on the boat)"},
    )
    port: int = field(default=8080, metadata={"doc": "HTTP port; 0 picks a free one"})
    token: str = field(
        default="",
        metadata={"doc": "access token for commands and edits; empty: $USV_OPERATOR_TOKEN or new"},
    )
    open_viewing: bool = field(
        default=True, metadata={"doc": "the page and state are open to view without the token"}
    )
    stream_hz: float = field(default=5.0, metadata={"doc": "live updates per second, Hz"})
    tile_url: str = field(
        default="", metadata={"doc": "optional map tiles ({z}/{x}/{y}); empty: the lake only"}
    )
    mission_file: str = field(default="", metadata={"doc": "mission GeoJSON shown at start"})
    save_dir: str = field(
        default="",
        metadata={"doc": "where saved missions go; empty: $ROS_HOME/usv_missions"},
    )
    plan_timeout: float = field(default=300.0, metadata={"doc": "planner answer limit, s"})
    command_timeout: float = field(default=5.0, metadata={"doc": "follower answer limit, s"})

    def __post_init__(self) -> None:
        if not 0 <= self.port <= 65535:
            raise ValueError(f"port must be in [0, 65535], got {self.port}")
        for name in ("plan_timeout", "command_timeout"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be > 0 s, got {value}")


def plan_view_of_msg(msg: CoveragePlan) -> PlanView:
    """PlanView of a usv_msgs/CoveragePlan (the plan.json figures from its statistics)."""
    cells = [
        {
            "id": int(c.id),
            "polygon": [[round(p.x, 3), round(p.y, 3)] for p in c.polygon],
            "sweep_angle": c.sweep_angle,
            "lane_count": int(c.lane_count),
            "visit_order": int(c.visit_order),
        }
        for c in msg.cells
    ]
    path = [[round(p.pose.position.x, 3), round(p.pose.position.y, 3)] for p in msg.path.poses]
    segments = [
        {
            "kind": SEGMENT_KINDS.get(s.type, "transit"),
            "cell": int(s.cell_id),
            "start": int(s.start_index),
            "end": int(s.end_index),
        }
        for s in msg.segments
    ]
    stats = {
        "mission": msg.mission_name,
        "cells": len(msg.cells),
        "turns": int(msg.turns),
        "length_m": round(msg.length, 2),
        "lane_length_m": round(msg.lane_length, 2),
        "transit_length_m": round(msg.transit_length, 2),
        "swept_fraction": round(msg.swept_fraction, 4),
        "planning_time_s": round(msg.planning_time, 3),
        "lane_spacing_m": msg.lane_spacing,
        "unreachable_targets": list(msg.unreachable_targets),
    }
    return PlanView(cells, path, segments, stats)


class OperatorStation(Node):
    def __init__(self, **node_options) -> None:
        # node_options: rclpy Node keywords (cli_args, context, ...) when composed in one process
        super().__init__("operator_station", **node_options)
        self.cfg = declare_config(self, OperatorConfig)
        try:
            server_cfg = ServerConfig(
                host=self.cfg.host,
                port=self.cfg.port,
                token=self.cfg.token or os.environ.get(TOKEN_ENV, ""),
                open_viewing=self.cfg.open_viewing,
                stream_hz=self.cfg.stream_hz,
                tile_url=self.cfg.tile_url,
            )
        except ValueError as exc:
            raise ConfigError(f"operator_station: {exc}") from None
        save_dir = self.cfg.save_dir or os.path.join(
            os.environ.get("ROS_HOME", os.path.expanduser("~/.ros")), "usv_missions"
        )
        self.station = Station(self, self.cfg.mission_file, save_dir)
        self.plan_client = self.create_client(PlanMission, topics.PLAN_MISSION_SERVICE)
        self.command_client = self.create_client(FollowerCommand, topics.FOLLOWER_COMMAND_SERVICE)
        self.stop_pub = self.create_publisher(Bool, topics.STOP, COMMAND)
        self.create_subscription(Odometry, topics.ODOMETRY, self.on_odometry, COMMAND)
        self.create_subscription(FollowerStatus, topics.FOLLOWER_STATUS, self.on_status, COMMAND)
        self.create_subscription(CoveragePlan, topics.COVERAGE_PLAN, self.on_plan, LATCHED)
        self.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self.on_diagnostics, 10)
        self.create_subscription(BatteryState, topics.BATTERY, self.on_battery, SENSOR)
        rosout = QoSProfile(
            depth=100,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.VOLATILE,
        )
        self.create_subscription(Log, topics.ROSOUT, self.on_log, rosout)
        try:
            self.server = OperatorServer(self.station, server_cfg, log=self._http_log)
        except OSError as exc:
            raise ConfigError(
                f"operator_station: cannot serve on {self.cfg.host}:{self.cfg.port}: "
                f"{exc.strerror or exc}"
            ) from None
        self.server.start()
        self.get_logger().info(
            f"operator station on {self.server.url}?token={self.server.token} "
            f"(viewing {'open' if self.cfg.open_viewing else 'needs the token'}; "
            f"saved missions in {save_dir})"
        )

    def _http_log(self, text: str) -> None:
        self.get_logger().debug(text)

    # ------------------------------------------------------------------ Backend (HTTP threads)
    def _call(self, client, request, timeout: float, what: str):
        if not client.service_is_ready():
            raise BackendError(f"{what} is not available ({client.srv_name})")
        done = threading.Event()
        future = client.call_async(request)
        future.add_done_callback(lambda _: done.set())
        if not done.wait(timeout):
            client.remove_pending_request(future)
            raise BackendError(f"{what} did not answer within {timeout:g} s")
        result = future.result()
        if result is None:
            raise BackendError(f"{what} failed: {future.exception()}")
        return result

    def plan(self, mission_path: str) -> PlanView:
        request = PlanMission.Request(mission_file=mission_path, publish=True)
        answer = self._call(self.plan_client, request, self.cfg.plan_timeout, "the planner")
        if not answer.success:
            raise BackendError(answer.message)
        return plan_view_of_msg(answer.plan)

    def command(self, command: str, home_path: np.ndarray | None) -> str:
        request = FollowerCommand.Request(command=command)
        if home_path is not None:
            request.path.header.frame_id = frames.MAP
            for x, y in np.asarray(home_path).reshape(-1, 2):
                pose = PoseStamped()
                pose.header.frame_id = frames.MAP
                pose.pose.position.x, pose.pose.position.y = float(x), float(y)
                pose.pose.orientation.w = 1.0
                request.path.poses.append(pose)
        if command == "stop":
            self.stop_pub.publish(Bool(data=True))  # neutral at the bridge, whatever follows
        try:
            answer = self._call(
                self.command_client, request, self.cfg.command_timeout, "the path follower"
            )
        except BackendError as exc:
            if command == "stop":
                return f"thrusters neutral (thrusters/stop); {exc}"
            raise
        if not answer.success:
            raise BackendError(answer.message)
        if command in ("start", "resume", "return_home"):
            self.stop_pub.publish(Bool(data=False))
        return answer.message

    # ------------------------------------------------------------------ subscriptions
    def on_odometry(self, msg: Odometry) -> None:
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        tw = msg.twist.twist.linear
        yaw = quaternion_to_yaw(q.x, q.y, q.z, q.w)
        self.station.on_pose(p.x, p.y, yaw, math.hypot(tw.x, tw.y))

    def on_status(self, msg: FollowerStatus) -> None:
        self.station.on_follower_status(
            msg.state, msg.progress, msg.cross_track_error, msg.path_length, msg.message
        )

    def on_plan(self, msg: CoveragePlan) -> None:
        if msg.path.poses:
            self.station.set_plan(plan_view_of_msg(msg), announced=True)

    def on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            level = status.level if isinstance(status.level, int) else ord(status.level)
            self.station.on_diagnostic(status.name, level, status.message)

    def on_battery(self, msg: BatteryState) -> None:
        self.station.on_battery(msg.voltage, msg.percentage, msg.present)

    def on_log(self, msg: Log) -> None:
        level = ROSOUT_LEVELS.get(int(msg.level))
        if level is None or msg.name.endswith(_OWN_LOGGER):
            return
        self.station.event(level, f"{msg.name}: {msg.msg}")

    def on_shutdown(self) -> None:
        self.server.close()


main = main_for(OperatorStation)
