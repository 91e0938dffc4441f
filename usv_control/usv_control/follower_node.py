"""ROS 2 node ``path_follower``: plan + odometry -> body wrench, on each odometry (sim time aware).

Subscribes ``coverage/plan`` (usv_msgs/CoveragePlan, latched) or, with ``path_source: path``,
``coverage/path`` (nav_msgs/Path, latched), and ``odometry/filtered`` (nav_msgs/Odometry, pose
in map, twist in base_link). A control cycle runs on each odometry message (at most ``rate_hz``
by the odometry stamps) and publishes ``cmd_wrench`` (geometry_msgs/WrenchStamped, base_link)
stamped with the time it was computed for (the odometry stamp, or the node clock if later):
no timer phase between the estimate and the command, and no dependence on how finely /clock
ticks. ``follower/status`` (usv_msgs/FollowerStatus) follows at ``status_rate_hz`` and at once
on every change of state or message. A ``watchdog_hz`` timer on the node clock runs the cycle
when no odometry has come since its last tick, so the zero wrench and the status still flow.
With the avoidance layer on, ``scan`` feeds it, and the still objects it has seen go out on
``avoidance/still_objects`` (usv_msgs/ObstacleArray, map, latched) when they change: what the
mission runner's re-clean plan keeps clear of.

Zero wrench, with the reason in the status, when: no path yet (IDLE), the path is unusable
(FAULT), no odometry yet, odometry older than ``odom_timeout`` (node clock), its position
standard deviation above ``max_position_std``, or its values not finite (STOPPED). A new plan
replaces the current one and the boat restarts from its start (or, with ``wait_for_start``,
waits IDLE for the start command). The ``follower/command`` service (usv_msgs/FollowerCommand:
start, pause, resume, return_home, stop; the operator station's) acts on the running follower
(usv_control.follower.command_follower). The algorithms live in usv_control.follower; this
module only converts messages and keeps time.
"""

from __future__ import annotations

# First, before rclpy: from here a Ctrl-C during start-up is a clean stop (usv_common.ros).
import usv_common.ros  # noqa: F401

# isort: split
import bisect
import math
import time
from dataclasses import dataclass, field

import numpy as np
from builtin_interfaces.msg import Time as TimeMsg
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from nav_msgs.msg import Path as PathMsg
from rclpy.node import Node
from rclpy.time import Time
from sensor_msgs.msg import LaserScan

from usv_common import frames, topics
from usv_common.frames import body_to_map, quaternion_to_yaw
from usv_common.ros import cdr
from usv_common.ros.clock import now_ns
from usv_common.ros.node import main_for
from usv_common.ros.params import ConfigError, declare_config
from usv_common.ros.qos import COMMAND, LATCHED, SENSOR
from usv_common.vehicle import VehicleModel
from usv_common.water import read_water
from usv_control.avoidance import Avoidance, AvoidanceConfig, scan_points
from usv_control.follower import (
    FollowerOutput,
    FollowerState,
    PathFollower,
    command_follower,
    predict_pose,
)
from usv_control.gains import FollowerGains
from usv_control.pose_history import AHEAD, PoseHistory
from usv_msgs.msg import CoveragePlan, FollowerStatus, ObstacleArray
from usv_msgs.msg import Obstacle as ObstacleMsg
from usv_msgs.srv import FollowerCommand

#: Seconds (wall) between two logs of the same kind of rejected message.
LOG_PERIOD = 2.0


#: A scan is placed at the pose interpolated at its stamp (usv_control.pose_history); one
#: stamped ahead of the newest odometry waits for it. Two poses further apart than this (s) are
#: an odometry outage, not interpolated over.
SCAN_POSE_MAX_GAP = 0.25


def _stamp_msg(t: float) -> TimeMsg:
    """A builtin_interfaces/Time of ``t`` s (>= 0), without an rclpy Time in between (this runs
    on every odometry message)."""
    if t < 0.0:
        return Time(nanoseconds=round(t * 1e9)).to_msg()  # raises as rclpy does
    sec, nanosec = divmod(round(t * 1e9), 1_000_000_000)
    return TimeMsg(sec=sec, nanosec=nanosec)


@dataclass
class FollowerNodeConfig(FollowerGains):
    """The follower's gains (FollowerGains) plus the node's own parameters."""

    rate_hz: float = field(
        default=25.0,
        metadata={
            "doc": "most control cycles per second, by odometry stamps, Hz",
            "range": (1.0, 200.0),
        },
    )
    watchdog_hz: float = field(
        default=10.0,
        metadata={
            "doc": "node-clock check that cycles (zero wrench, status) without odometry, Hz",
            "range": (0.1, 200.0),
        },
    )
    status_rate_hz: float = field(
        default=10.0,
        metadata={
            "doc": "follower/status rate (and at once on a change of state), Hz; at most rate_hz",
            "range": (0.1, 200.0),
        },
    )
    odom_timeout: float = field(
        default=0.5,
        metadata={
            "doc": "older odometry stops the boat (node clock), s",
            "range": (0.01, 60.0),
        },
    )
    max_position_std: float = field(
        default=0.5,
        metadata={"doc": "larger odometry position std stops the boat, m", "range": (0.01, 100.0)},
    )
    latency_compensation: bool = field(
        default=True,
        metadata={"doc": "predict the odometry pose to now from its stamp (constant velocity)"},
    )
    path_source: str = field(
        default="plan",
        metadata={"doc": "'plan': coverage/plan (CoveragePlan); 'path': nav_msgs/Path"},
    )
    wait_for_start: bool = field(
        default=False,
        metadata={"doc": "a new path waits IDLE for 'start' on follower/command (operator)"},
    )
    mission_file: str = field(
        default="",
        metadata={
            "doc": "mission GeoJSON: the water and dead zones the avoidance layer keeps to "
            "(and the shore it does not take for an obstacle); '' = no map"
        },
    )

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.rate_hz > 0.0:
            raise ValueError(f"rate_hz must be > 0, got {self.rate_hz}")
        if not 0.0 < self.watchdog_hz <= self.rate_hz:
            raise ValueError(
                f"watchdog_hz must be in (0, rate_hz = {self.rate_hz}], got {self.watchdog_hz}"
            )
        if not 0.0 < self.status_rate_hz <= self.rate_hz:
            raise ValueError(
                f"status_rate_hz must be in (0, rate_hz = {self.rate_hz}], "
                f"got {self.status_rate_hz}"
            )
        if not self.odom_timeout > 0.0:
            raise ValueError(f"odom_timeout must be > 0, got {self.odom_timeout}")
        if not self.max_position_std > 0.0:
            raise ValueError(f"max_position_std must be > 0, got {self.max_position_std}")
        if self.path_source not in ("plan", "path"):
            raise ValueError(f"path_source must be 'plan' or 'path', got {self.path_source!r}")


@dataclass(frozen=True)
class _Odom:
    received: float  # s, node clock
    stamp: float  # s, header
    x: float
    y: float
    yaw: float
    vx: float  # m/s, map
    vy: float
    yaw_rate: float
    position_std: float  # m


def _stamp_s(stamp: TimeMsg) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


def _is_base_link(frame_id: str) -> bool:
    return frame_id in ("", frames.BASE_LINK) or frame_id.endswith("/" + frames.BASE_LINK)


def _is_map(frame_id: str) -> bool:
    return frame_id in ("", frames.MAP) or frame_id.endswith("/" + frames.MAP)


class PathFollowerNode(Node):
    def __init__(self, **node_options) -> None:
        # node_options: rclpy Node keywords (cli_args, context, ...) when composed in one process
        super().__init__("path_follower", **node_options)
        self.cfg = declare_config(self, FollowerNodeConfig, on_change=self._retune)
        # The hull model of the feedforward and the saturation check: vehicle.* (e.g. the
        # parameter file scripts/identify.sh writes); unset = usv_common.vehicle's.
        self.vehicle = declare_config(self, VehicleModel, "vehicle.")
        self._poses = PoseHistory(size=100, max_gap=SCAN_POSE_MAX_GAP)  # map poses by stamp
        self._pending_scan: LaserScan | None = None  # stamped ahead of the newest odometry
        self.avoidance = self._avoidance_layer(declare_config(self, AvoidanceConfig, "avoidance."))
        self.follower: PathFollower | None = None
        self.segment_starts: list[int] = []
        self.source_index: np.ndarray | None = None
        self.plan_key: tuple | None = None
        self.odom: _Odom | None = None
        self.last_state: FollowerState | None = None
        self._last_cycle_stamp = -math.inf  # odometry stamp of the last odometry-driven cycle
        self._odometry_cycles = 0  # since the last watchdog tick
        self._last_status: tuple[float, tuple] | None = None  # (control time s, what it said)
        self._last_log: dict[str, float] = {}
        if self.cfg.path_source == "plan":
            self.create_subscription(CoveragePlan, topics.COVERAGE_PLAN, self.on_plan, LATCHED)
            source = topics.COVERAGE_PLAN
        else:
            self.create_subscription(PathMsg, topics.COVERAGE_PATH, self.on_path, LATCHED)
            source = topics.COVERAGE_PATH
        # Raw: the fields are read from the bytes (usv_common.ros.cdr), not from an Odometry
        # object built per estimate (25 a second; its take and conversion were ~70 us each).
        self.create_subscription(Odometry, topics.ODOMETRY, self.on_odometry, COMMAND, raw=True)
        self.wrench_pub = self.create_publisher(WrenchStamped, topics.CMD_WRENCH, COMMAND)
        # Published as its bytes (usv_common.ros.cdr): no WrenchStamped object per cycle.
        self._wrench_encoder = cdr.wrench_stamped_encoder(frames.BASE_LINK)
        self.status_pub = self.create_publisher(FollowerStatus, topics.FOLLOWER_STATUS, COMMAND)
        self.plan_points: np.ndarray | None = None
        self.create_service(FollowerCommand, topics.FOLLOWER_COMMAND_SERVICE, self.on_command)
        self.create_timer(1.0 / self.cfg.watchdog_hz, self.on_watchdog)
        self.get_logger().info(
            f"path_follower: on odometry (<= {self.cfg.rate_hz:g} Hz), path from {source}, "
            f"eta {self.cfg.eta:g} m/s,"
            f" k_f {self.cfg.k_f:g}, corner radius {self.cfg.corner_radius:g} m"
        )

    def _avoidance_layer(self, cfg: AvoidanceConfig) -> Avoidance | None:
        """The avoidance layer (usv_control.avoidance) on ``scan``, with the mission's water."""
        if not cfg.enabled:
            return None
        water = None
        if self.cfg.mission_file:
            try:
                _, water = read_water(self.cfg.mission_file)
            except ValueError as exc:
                raise ConfigError(f"path_follower: parameter 'mission_file': {exc}") from None
        self.create_subscription(LaserScan, topics.SCAN, self.on_scan, SENSOR)
        self._still_pub = self.create_publisher(
            ObstacleArray, topics.AVOIDANCE_STILL_OBJECTS, LATCHED
        )
        self._still_sent = np.zeros((0, 3))
        return Avoidance(cfg, water)

    def _publish_still(self, stamp: TimeMsg) -> None:
        """The layer's still objects on avoidance/still_objects when they change (> 0.2 m)."""
        still = self.avoidance.still_objects()
        sent = self._still_sent
        if still.shape == sent.shape and (len(still) == 0 or np.abs(still - sent).max() < 0.2):
            return
        self._still_sent = still
        msg = ObstacleArray()
        msg.header.stamp = stamp
        msg.header.frame_id = frames.MAP
        for i, (x, y, r) in enumerate(still):
            o = ObstacleMsg(id=f"still_{i}", kind="still", radius=float(r))
            o.position.x, o.position.y = float(x), float(y)
            msg.obstacles.append(o)
        self._still_pub.publish(msg)

    def on_scan(self, msg: LaserScan) -> None:
        """A scan in base_link (or avoidance.laser_frame at avoidance.laser_pose)."""
        cfg = self.avoidance.config
        frame = msg.header.frame_id
        if _is_base_link(frame):
            pose = (0.0, 0.0, 0.0)
        elif cfg.laser_frame and (
            frame == cfg.laser_frame or frame.endswith("/" + cfg.laser_frame)
        ):
            pose = tuple(cfg.laser_pose)
        else:
            self._throttled("scan_frame", f"scan rejected: frame '{frame}' (base_link expected)")
            return
        if (
            not len(self._poses)
            or not math.isfinite(msg.angle_increment)
            or msg.angle_increment == 0
        ):
            return
        self._place_scan(msg, pose)

    def _place_scan(self, msg: LaserScan, laser_pose: tuple[float, float, float]) -> None:
        """Observe ``msg`` from the boat's pose at its stamp (see usv_control.pose_history):
        interpolated between the odometry around it, or, if it is newer than the newest
        odometry, once odometry reaches it (only the newest such scan waits)."""
        stamp = _stamp_s(msg.header.stamp)
        at = self._poses.pose_at(stamp)
        if at == AHEAD:
            self._pending_scan = msg
            return
        if at is None:
            self._throttled(
                "scan_pose", "scan rejected: no odometry around its stamp (older, or an outage)"
            )
            return
        x, y, yaw = at
        points = scan_points(
            np.asarray(msg.ranges, np.float32), msg.angle_min, msg.angle_increment,
            msg.range_min, msg.range_max, laser_pose,
        )  # fmt: skip
        self.avoidance.observe(stamp, points, (x, y, yaw))
        self._publish_still(msg.header.stamp)

    def _retune(self, cfg: FollowerNodeConfig) -> None:
        """A live parameter change (``ros2 param set``): the next cycle uses it."""
        self.cfg = cfg
        if self.follower is not None:
            self.follower.retune(cfg)
        self.get_logger().info(
            f"gains changed: eta {cfg.eta:g} m/s, k_f {cfg.k_f:g}, k_p {cfg.k_p:g}, "
            f"k_p_psi {cfg.k_p_psi:g}"
        )

    # ------------------------------------------------------------------ helpers
    def _now(self) -> float:
        return now_ns(self.get_clock()) * 1e-9

    def _throttled(self, key: str, text: str) -> None:
        """Warn at most once per LOG_PERIOD (wall) per kind of problem."""
        now = time.monotonic()
        if now - self._last_log.get(key, -math.inf) >= LOG_PERIOD:
            self._last_log[key] = now
            self.get_logger().warning(text)

    # ------------------------------------------------------------------ inputs
    def on_plan(self, msg: CoveragePlan) -> None:
        starts = [int(seg.start_index) for seg in msg.segments]
        self._new_path(msg.path, f"plan '{msg.mission_name}'", starts)

    def on_path(self, msg: PathMsg) -> None:
        self._new_path(msg, "path", [])

    def _new_path(self, path: PathMsg, what: str, segment_starts: list[int]) -> None:
        if not _is_map(path.header.frame_id):
            self.follower = PathFollower([], self.cfg, self.vehicle)
            self.follower.reject(f"{what} is in frame '{path.header.frame_id}', not map")
            self.plan_key = None
            self.get_logger().error(self.follower.fault)
            return
        points = np.array([[p.pose.position.x, p.pose.position.y] for p in path.poses], float)
        points = points.reshape(-1, 2)
        key = (path.header.stamp.sec, path.header.stamp.nanosec, points.tobytes())
        if key == self.plan_key:
            return  # the same plan delivered again (latched re-delivery): keep going
        self.plan_key = key
        self.plan_points = points
        try:
            self.follower = PathFollower(
                points, self.cfg, self.vehicle, wait_for_start=self.cfg.wait_for_start
            )
        except (ValueError, ArithmeticError) as exc:  # the core reports bad paths; belt and braces
            self.follower = PathFollower([], self.cfg, self.vehicle)
            self.follower.reject(f"{what} unusable: {exc}")
        self.segment_starts = sorted(segment_starts)
        ref = self.follower.path
        if ref is None:
            self.get_logger().error(f"{what} rejected: {self.follower.fault}")
            return
        self.source_index = ref.source_index
        self.get_logger().info(
            f"new {what}: {len(points)} points, {ref.length:.1f} m; following from its start"
            f" (corners rounded within {ref.corner_deviation:.3f} m)"
        )

    def on_odometry(self, data: bytes) -> None:
        """A serialized nav_msgs/Odometry (map -> base_link) from the estimator."""
        try:
            msg = cdr.odometry(data)
        except ValueError as exc:
            self._throttled("odom_bytes", f"odometry rejected: not a nav_msgs/Odometry ({exc})")
            return
        (px, py, _), (qx, qy, qz, qw) = msg.position, msg.orientation
        vx_body, vy_body, _ = msg.linear
        yaw_rate = msg.angular[2]
        values = (px, py, qx, qy, qz, qw, vx_body, vy_body, yaw_rate)
        if not all(math.isfinite(v) for v in values):
            self._throttled("odom_nan", "odometry rejected: not finite")
            self.odom = None
            return
        if not 0.5 < qx * qx + qy * qy + qz * qz + qw * qw < 1.5:
            self._throttled("odom_quat", "odometry rejected: orientation quaternion not unit")
            self.odom = None
            return
        if not _is_map(msg.frame_id) or not _is_base_link(msg.child_frame_id):
            self._throttled(
                "odom_frame",
                f"odometry rejected: frames '{msg.frame_id}' -> '{msg.child_frame_id}'"
                " (expected map -> base_link)",
            )
            return
        cov = msg.pose_covariance
        var = max(cov[0], cov[7])
        if not math.isfinite(var):
            self._throttled("odom_cov", "odometry rejected: covariance not finite")
            self.odom = None
            return
        stamp = msg.stamp
        if self.odom is not None and stamp < self.odom.stamp:
            self._throttled("odom_order", "odometry rejected: older than the previous message")
            return
        yaw = quaternion_to_yaw(qx, qy, qz, qw)
        if not self._poses.add(stamp, px, py, yaw):  # time went back (a new run): start over
            self._poses.clear()
            self._poses.add(stamp, px, py, yaw)
        pending = self._pending_scan
        if pending is not None and self._poses.pose_at(_stamp_s(pending.header.stamp)) != AHEAD:
            self._pending_scan = None
            self.on_scan(pending)
        # twist in base_link (nav_msgs convention); the follower works in map
        vx, vy = body_to_map(yaw, vx_body, vy_body)
        self.odom = _Odom(
            received=self._now(),
            stamp=stamp,
            x=px,
            y=py,
            yaw=yaw,
            vx=vx,
            vy=vy,
            yaw_rate=yaw_rate,
            position_std=math.sqrt(max(var, 0.0)),
        )
        if stamp - self._last_cycle_stamp >= 0.999 / self.cfg.rate_hz:
            self._last_cycle_stamp = stamp
            self._odometry_cycles += 1
            self.control(self.odom.received)

    def on_command(
        self, request: FollowerCommand.Request, response: FollowerCommand.Response
    ) -> FollowerCommand.Response:
        """An operator's command (usv_control.follower.command_follower); logged either way."""
        odom = self.odom
        pose = (odom.x, odom.y, odom.yaw) if odom is not None else None
        home = [[p.pose.position.x, p.pose.position.y] for p in request.path.poses]
        if home and not _is_map(request.path.header.frame_id):
            response.success = False
            response.message = f"path in frame '{request.path.header.frame_id}', not map"
        else:
            home_xy = np.array(home, dtype=float).reshape(-1, 2) if home else None
            result = command_follower(
                self.follower, request.command, pose, self.plan_points, home_xy
            )
            self.follower = result.follower
            response.success = result.accepted
            response.message = result.message
        text = f"command {request.command!r}: {response.message}"
        # Separate call sites: rclpy refuses a severity change at one call site.
        if response.success:
            self.get_logger().info(text)
        else:
            self.get_logger().warning(text)
        return response

    # ------------------------------------------------------------------ control cycle
    def on_watchdog(self) -> None:
        """Cycle on the node clock only when no odometry drove one since the last tick."""
        if self._odometry_cycles == 0:
            self.control(self._now())
        self._odometry_cycles = 0

    def control(self, now: float) -> None:
        """One cycle at node-clock time ``now`` (s): wrench, status, logs."""
        t = self._control_time(now)
        out = self._cycle(now, t)
        stamp = _stamp_msg(t)
        fx, fy, mz = (float(v) for v in out.wrench)
        self.wrench_pub.publish(
            self._wrench_encoder.encode(stamp.sec, stamp.nanosec, fx, fy, 0.0, 0.0, 0.0, mz)
        )
        self._log_transition(out)
        if self._status_due(t, out):
            self._publish_status(stamp, out)

    def _status_due(self, t: float, out: FollowerOutput) -> bool:
        """At status_rate_hz of control time ``t`` (s), and at once when state or message change."""
        said = (out.state, out.done, out.message)
        last = self._last_status
        if (
            last is not None
            and last[1] == said
            and 0.0 <= t - last[0] < 0.999 / self.cfg.status_rate_hz
        ):
            return False
        self._last_status = (t, said)
        return True

    def _publish_status(self, stamp: TimeMsg, out: FollowerOutput) -> None:
        status = FollowerStatus()
        status.header.stamp = stamp
        status.header.frame_id = frames.MAP
        status.state = int(out.state)
        status.done = bool(out.done)
        status.cross_track_error = float(out.cross_track_error)
        status.along_track = float(out.along_track)
        status.path_length = float(out.path_length)
        status.progress = float(out.progress)
        status.segment_index = self._segment_index(out.waypoint)
        status.yaw_error = float(out.yaw_error)
        status.speed = float(out.speed)
        status.message = out.message
        self.status_pub.publish(status)

    def _control_time(self, now: float) -> float:
        """The time a cycle computes for (s): the odometry stamp, or ``now`` if later."""
        odom = self.odom
        return max(now, odom.stamp) if odom is not None else now

    def _cycle(self, now: float, t: float) -> FollowerOutput:
        f = self.follower
        if f is None:
            source = (
                topics.COVERAGE_PLAN if self.cfg.path_source == "plan" else topics.COVERAGE_PATH
            )
            return FollowerOutput(
                wrench=np.zeros(3),
                cross_track_error=0.0,
                along_track=0.0,
                progress=0.0,
                done=False,
                state=FollowerState.IDLE,
                message=f"waiting for a path on {source}",
            )
        f.avoidance = self.avoidance  # also on followers made by commands (return home, ...)
        odom = self.odom
        if odom is None:
            return f.halt("no valid odometry on " + topics.ODOMETRY)
        age = now - odom.received
        if abs(age) > self.cfg.odom_timeout:
            return f.halt(f"odometry stale: {age:.2f} s old (limit {self.cfg.odom_timeout:g} s)")
        if odom.position_std > self.cfg.max_position_std:
            return f.halt(
                f"odometry too uncertain: position std {odom.position_std:.2f} m"
                f" (limit {self.cfg.max_position_std:g} m)"
            )
        x, y, yaw = odom.x, odom.y, odom.yaw
        if self.cfg.latency_compensation:
            # Stamps and now are on the same clock (sim time with use_sim_time).
            latency = min(t - odom.stamp, self.cfg.odom_timeout)
            x, y, yaw = predict_pose(x, y, yaw, odom.vx, odom.vy, odom.yaw_rate, latency)
        return f.update(t, x, y, yaw, odom.vx, odom.vy, odom.yaw_rate)

    def _segment_index(self, waypoint: int) -> int:
        if not self.segment_starts or self.source_index is None:
            return 0
        original = int(self.source_index[min(waypoint, len(self.source_index) - 1)])
        return max(0, bisect.bisect_right(self.segment_starts, original) - 1)

    def _log_transition(self, out: FollowerOutput) -> None:
        # Log state changes (not every new figure in the same state's message).
        if out.state == self.last_state:
            return
        self.last_state = out.state
        text = f"{out.state.name}: {out.message}"
        if out.state in (FollowerState.STOPPED, FollowerState.FAULT):
            self.get_logger().warning(text)
        else:
            self.get_logger().info(text)


main = main_for(PathFollowerNode)
