"""Node ``ekf``: IMU + RTK GPS -> nav_msgs/Odometry in ``map`` (and map -> base_link on TF).

Subscribes ``imu/data`` (sensor_msgs/Imu) and ``gps/fix`` (sensor_msgs/NavSatFix) with
sensor-data QoS; publishes ``odometry/filtered`` (frame ``map``, child ``base_link``, pose
covariance from the filter, twist in base_link) at ``publish_rate_hz`` in the samples' time (sim
time with ``use_sim_time``): right after the sample whose stamp reaches the next period, so the
rate holds however fast ``/clock`` runs (a wall or ROS timer lags behind a 1 kHz ``/clock``) and
the output carries no extra latency; nothing is published while no sample arrives. Where
``tf2_ros`` is importable (on the boat), also the map -> base_link transform.
``/diagnostics`` at 1 Hz: initialised or not, age of the last GPS fix used, sample counts.

The filter and every rule about which sample is used live in :mod:`usv_estimation.estimator`;
this node converts messages, keeps the clock, and logs drops (throttled, per kind of fault).
"""

from __future__ import annotations

# First, before rclpy: from here a Ctrl-C during start-up is a clean stop (usv_common.ros).
import usv_common.ros  # noqa: F401

# isort: split
import math
import re
import time
from dataclasses import dataclass, field

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import QoSProfile
from sensor_msgs.msg import Imu, NavSatFix

from usv_common import frames, topics
from usv_common.geodesy import LocalFrame
from usv_common.mission_header import map_origin
from usv_common.ros import cdr
from usv_common.ros.clock import now_ns
from usv_common.ros.node import main_for
from usv_common.ros.params import ConfigError, declare_config
from usv_common.ros.qos import COMMAND, SENSOR
from usv_estimation.ekf_core import EkfConfig
from usv_estimation.estimator import Estimator, OdometryEstimate, Outcome
from usv_estimation.reorder import ImuClockedMerge
from usv_estimation.validation import GpsSample, ImuSample

try:  # on the boat (apt ROS); not available as a wheel here
    from tf2_ros import TransformBroadcaster
except ImportError:  # pragma: no cover - depends on the installation
    TransformBroadcaster = None

_NUMBERS = re.compile(r"[-+]?\d[\d.e+-]*|nan|inf")
#: Seconds between two warnings of the same kind (stream, outcome, fault).
WARN_THROTTLE_S = 5.0
#: Sensor-data QoS (best effort, volatile) with a deeper queue: a simulator that catches up after
#: a stall publishes its samples in bursts (at a real-time factor of 10, 100 IMU samples are
#: 0.1 s of wall time), and every one of them is worth integrating.
SENSOR_BURST = QoSProfile(
    history=SENSOR.history,
    depth=200,
    reliability=SENSOR.reliability,
    durability=SENSOR.durability,
)


@dataclass
class EkfNodeConfig:
    """Node-level parameters (the filter's own are :class:`EkfConfig`)."""

    mission_file: str = field(
        default="", metadata={"doc": "GeoJSON mission whose usv.datum is the map origin (wins)"}
    )
    datum: list[float] = field(
        default_factory=list,
        metadata={"doc": "map origin [lat, lon], deg, without a mission_file; [] = unset"},
    )
    publish_rate_hz: float = field(default=25.0, metadata={"doc": "odometry rate, Hz (stamp grid)"})
    publish_tf: bool = field(
        default=True, metadata={"doc": "broadcast map -> base_link (when tf2_ros is installed)"}
    )
    map_frame: str = field(default=frames.MAP, metadata={"doc": "odometry frame_id"})
    base_frame: str = field(default=frames.BASE_LINK, metadata={"doc": "odometry child_frame_id"})
    fix_hold_s: float = field(
        default=0.5,
        metadata={
            "doc": "a fix stamped ahead of the newest IMU sample waits for the IMU to reach it, "
            "at most this long (stamp time); the IMU passes at once, s"
        },
    )

    def __post_init__(self) -> None:
        if not 0.0 < self.fix_hold_s <= 5.0:
            raise ValueError(f"fix_hold_s must be in (0, 5] s, got {self.fix_hold_s}")
        if not (0.0 < self.publish_rate_hz <= 1000.0):
            raise ValueError(f"publish_rate_hz must be in (0, 1000], got {self.publish_rate_hz}")
        if not self.map_frame or not self.base_frame:
            raise ValueError("map_frame and base_frame must be non-empty")


def _time_parts(seconds: float) -> tuple[int, int]:
    """A stamp (s) as builtin_interfaces/Time's (sec, nanosec)."""
    sec = math.floor(seconds)
    return int(sec), min(int(round((seconds - sec) * 1e9)), 999_999_999)


def _to_time(msg_stamp, seconds: float) -> None:
    msg_stamp.sec, msg_stamp.nanosec = _time_parts(seconds)


def imu_sample(data: bytes) -> ImuSample:
    """A serialized sensor_msgs/Imu -> ImuSample (orientation None when its covariance[0] is -1,
    REP-145). Read from the bytes (usv_common.ros.cdr): no Imu object per sample. ValueError
    for bytes that are not an Imu."""
    f = cdr.imu(data)
    ocov = np.array(f.orientation_covariance)
    return ImuSample(
        stamp=f.stamp,
        angular_velocity=np.array(f.angular_velocity),
        linear_acceleration=np.array(f.linear_acceleration),
        orientation=None if ocov[0] == -1.0 else np.array(f.orientation),
        angular_velocity_covariance=np.array(f.angular_velocity_covariance),
        linear_acceleration_covariance=np.array(f.linear_acceleration_covariance),
        orientation_covariance=ocov,
    )


def gps_sample(data: bytes) -> GpsSample:
    """A serialized sensor_msgs/NavSatFix -> GpsSample, read from the bytes
    (usv_common.ros.cdr). ValueError for bytes that are not a NavSatFix."""
    f = cdr.nav_sat_fix(data)
    return GpsSample(
        stamp=f.stamp,
        latitude=f.latitude,
        longitude=f.longitude,
        altitude=f.altitude,
        status=f.status,
        position_covariance=np.array(f.position_covariance),
        covariance_type=f.position_covariance_type,
    )


def map_frame(mission_file: str, datum: list[float]) -> LocalFrame:
    """The map frame (usv_common.mission_header.map_origin); ConfigError (one line) if unset or
    unreadable."""
    try:
        return map_origin(mission_file, datum)[0]
    except ValueError as exc:
        raise ConfigError(f"ekf: {exc}") from None


class EkfNode(Node):
    """Thin shell around :class:`Estimator` (see module docstring)."""

    def __init__(self, **node_options) -> None:
        # node_options: rclpy Node keywords (cli_args, context, ...) when composed in one process
        super().__init__("ekf", **node_options)
        self.cfg = declare_config(self, EkfNodeConfig)
        self.ekf_cfg = declare_config(self, EkfConfig)
        frame = map_frame(self.cfg.mission_file, self.cfg.datum)
        self.estimator = Estimator(self.ekf_cfg, frame)
        self._merge = ImuClockedMerge(self.cfg.fix_hold_s)
        self._last_published: float | None = None
        self._last_warn: dict[str, float] = {}
        self._suppressed: dict[str, int] = {}
        self._resets_seen = 0
        self._was_initialized = False

        self._odom_pub = self.create_publisher(Odometry, topics.ODOMETRY, COMMAND)
        # Published as its bytes (odometry_bytes): no Odometry object to convert per estimate.
        self._odom_encoder = cdr.odometry_encoder(self.cfg.map_frame, self.cfg.base_frame)
        self._diag_pub = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        self._tf = (
            TransformBroadcaster(self)
            if self.cfg.publish_tf and TransformBroadcaster is not None
            else None
        )
        # Raw: the IMU's and the fix's fields are read from the bytes (imu_sample, gps_sample),
        # no message object each.
        self.create_subscription(Imu, topics.IMU, self._on_imu, SENSOR_BURST, raw=True)
        self.create_subscription(NavSatFix, topics.GPS_FIX, self._on_gps, SENSOR_BURST, raw=True)
        self._period = 1.0 / self.cfg.publish_rate_hz
        self.create_timer(1.0, self._publish_diagnostics)
        tf_state = "on" if self._tf else "off"
        if self.cfg.publish_tf and TransformBroadcaster is None:
            tf_state = "off (tf2_ros not installed)"
        self.get_logger().info(
            f"ekf: datum ({frame.datum_lat:.7f}, {frame.datum_lon:.7f}), lever arm "
            f"{self.ekf_cfg.gps_lever_arm} m, odometry at {self.cfg.publish_rate_hz:g} Hz, "
            f"tf {tf_state}"
        )

    # -- input ---------------------------------------------------------------------------------
    def _now(self) -> float | None:
        ns = now_ns(self.get_clock())
        return ns * 1e-9 if ns > 0 else None

    def _on_imu(self, data: bytes) -> None:
        try:
            sample = imu_sample(data)
        except (ValueError, TypeError, IndexError) as exc:
            self._report(Outcome("invalid", f"imu: cannot read message: {exc}"), "imu")
            return
        self._feed(self._merge.imu(sample.stamp, sample))

    def _on_gps(self, data: bytes) -> None:
        try:
            sample = gps_sample(data)
        except (ValueError, TypeError, IndexError) as exc:
            self._report(Outcome("invalid", f"gps: cannot read message: {exc}"), "gps")
            return
        self._feed(self._merge.fix(sample.stamp, sample))

    def _feed(self, due: list[tuple[str, float, object]]) -> None:
        """Samples the merge releases, into the filter in stamp order."""
        now = self._now()
        for kind, _, sample in due:
            if kind == "imu":
                self._report(self.estimator.add_imu(sample, now), "imu")
            else:
                self._report(self.estimator.add_gps(sample, now), "gps")

    def _report(self, outcome: Outcome, stream: str) -> None:
        if self.estimator.resets != self._resets_seen:
            self._resets_seen = self.estimator.resets
            self._last_published = None
            self.get_logger().warning(
                "clock jumped back or no sample for max_gap_s: filter restarted"
            )
        self._publish()
        if self.estimator.initialized and not self._was_initialized:
            od = self.estimator.odometry()
            self.get_logger().info(
                f"initialised at ({od.x:.2f}, {od.y:.2f}) m, yaw {math.degrees(od.yaw):.1f} deg"
            )
        self._was_initialized = self.estimator.initialized
        if outcome.status in ("used", "waiting"):
            return
        if outcome.status == "reanchored":
            self.get_logger().warning(outcome.reason)
            return
        # One throttle per kind of fault: the reason without its numbers.
        key = f"{stream}:{outcome.status}:" + _NUMBERS.sub("#", outcome.reason)
        now = time.monotonic()
        if now - self._last_warn.get(key, -math.inf) < WARN_THROTTLE_S:
            self._suppressed[key] = self._suppressed.get(key, 0) + 1
            return
        more = self._suppressed.pop(key, 0)
        self._last_warn[key] = now
        suffix = f" (+{more} more like it in the last {WARN_THROTTLE_S:g} s)" if more else ""
        # rclpy fixes the severity per call site: one call per severity.
        if outcome.status == "no_fix":
            self.get_logger().info(f"no fix: {outcome.reason}{suffix}")
        elif outcome.status == "gated":
            self.get_logger().warning(f"rejected outlier: {outcome.reason}{suffix}")
        else:
            self.get_logger().warning(f"dropped: {outcome.reason}{suffix}")

    # -- output --------------------------------------------------------------------------------
    def _publish(self) -> None:
        """Publish if the filter time has reached the next output period (stamp time)."""
        est = self.estimator
        last = self._last_published
        # sample_time: the filter's time with the IMU samples it defers (predict_period_s).
        if not est.initialized or (
            last is not None and est.sample_time < last + 0.999 * self._period
        ):
            return
        od = est.odometry()
        # Keep the schedule on the period grid so the rate does not drift with the IMU phase.
        self._last_published = (
            od.stamp
            if last is None or od.stamp > last + 2 * self._period
            else (last + self._period)
        )
        self._odom_pub.publish(self.odometry_bytes(od))
        if self._tf is not None:
            self._tf.sendTransform(self.transform_msg(od))

    def odometry_msg(self, od: OdometryEstimate, msg: Odometry | None = None) -> Odometry:
        """``od`` as a message: ``msg`` refilled (every field is set) or a new one."""
        msg = Odometry() if msg is None else msg
        _to_time(msg.header.stamp, od.stamp)
        msg.header.frame_id = self.cfg.map_frame
        msg.child_frame_id = self.cfg.base_frame
        p = msg.pose.pose
        p.position.x, p.position.y, p.position.z = od.x, od.y, 0.0
        q = frames.rpy_to_quaternion(od.roll, od.pitch, od.yaw)
        p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = q
        # float64 arrays are taken as they are; a list is checked element by element.
        msg.pose.covariance = np.asarray(od.pose_covariance, dtype=np.float64)
        t = msg.twist.twist
        t.linear.x, t.linear.y = od.body_velocity
        t.angular.x, t.angular.y, t.angular.z = od.body_rates
        msg.twist.covariance = np.asarray(od.twist_covariance, dtype=np.float64)
        return msg

    def odometry_bytes(self, od: OdometryEstimate) -> bytes:
        """``od`` as the serialized nav_msgs/Odometry (the message ``odometry_msg`` builds)."""
        return self._odom_encoder.encode(
            *_time_parts(od.stamp),
            od.x,
            od.y,
            0.0,
            *frames.rpy_to_quaternion(od.roll, od.pitch, od.yaw),
            *np.asarray(od.pose_covariance, dtype=np.float64).tolist(),
            *od.body_velocity,
            0.0,
            *od.body_rates,
            *np.asarray(od.twist_covariance, dtype=np.float64).tolist(),
        )

    def transform_msg(self, od: OdometryEstimate) -> TransformStamped:
        tf = TransformStamped()
        _to_time(tf.header.stamp, od.stamp)
        tf.header.frame_id = self.cfg.map_frame
        tf.child_frame_id = self.cfg.base_frame
        tf.transform.translation.x, tf.transform.translation.y = od.x, od.y
        q = frames.rpy_to_quaternion(od.roll, od.pitch, od.yaw)
        r = tf.transform.rotation
        r.x, r.y, r.z, r.w = q
        return tf

    def _publish_diagnostics(self) -> None:
        est = self.estimator
        now = self._now()
        if now is not None:  # fixes held for an IMU that stopped together with the GPS
            self._feed(self._merge.expire(now))
        status = DiagnosticStatus(name=f"{self.get_name()}: state estimation", hardware_id="ekf")
        gps_age = (
            now - est.last_gps_time if now is not None and est.last_gps_time is not None else None
        )
        if not est.initialized:
            status.level, status.message = DiagnosticStatus.WARN, "waiting for IMU and GPS fix"
        elif gps_age is not None and gps_age > 2.0:
            status.level = DiagnosticStatus.WARN
            status.message = f"dead reckoning: no GPS fix used for {gps_age:.1f} s"
        else:
            status.level, status.message = DiagnosticStatus.OK, "tracking"
        values = {"initialized": str(est.initialized)}
        if gps_age is not None:
            values["last_gps_fix_age_s"] = f"{gps_age:.2f}"
        od = est.odometry()
        if od is not None:
            cov = od.pose_covariance
            values["position_sigma_m"] = f"{math.sqrt(max(cov[0], cov[7])):.3f}"
            values["yaw_sigma_deg"] = f"{math.degrees(math.sqrt(cov[35])):.2f}"
        values.update({f"samples_{k}": str(v) for k, v in sorted(est.counts.items())})
        values["fixes_waiting_for_imu_max"] = str(self._merge.held_max)
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(msg)


main = main_for(EkfNode)
