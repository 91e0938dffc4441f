"""pixhawk_imu: Pixhawk MAVLink IMU and attitude -> sensor_msgs/Imu on ``imu/data`` (REP-145).

Reads HIGHRES_IMU (or SCALED_IMU) for angular rate and specific force, ATTITUDE_QUATERNION for
orientation, from a serial device or UDP endpoint (usv_drivers.link). One Imu per IMU sample,
with the latest attitude if it is younger than ``attitude_timeout_s`` (else orientation
covariance[0] = -1: "no orientation", REP-145). Frame ``imu_link``, axes FLU (= base_link),
orientation ENU-referenced, specific force including gravity. Stamped with the node clock at
reception. Requests the message rates on connect (MAV_CMD_SET_MESSAGE_INTERVAL) and sends a
1 Hz heartbeat so the autopilot sees a companion computer.
"""

from __future__ import annotations

# First, before rclpy: from here a Ctrl-C during start-up is a clean stop (usv_common.ros).
import usv_common.ros  # noqa: F401

# isort: split
import threading
import time
from dataclasses import dataclass, field

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import Imu

from usv_common import frames, topics
from usv_common.ros import diagnostics
from usv_common.ros.node import main_for
from usv_common.ros.params import declare_config
from usv_common.ros.qos import COMMAND, SENSOR
from usv_drivers.health import Level
from usv_drivers.imu_convert import frd_to_flu, ned_frd_to_enu_flu, scaled_imu_to_si
from usv_drivers.link import LinkRunner, make_transport
from usv_drivers.mavlink_codec import MavlinkCodec, mavlink

_IMU_MESSAGES = {
    "HIGHRES_IMU": mavlink.MAVLINK_MSG_ID_HIGHRES_IMU,
    "SCALED_IMU": mavlink.MAVLINK_MSG_ID_SCALED_IMU,
}
_HIGHRES_ACC_GYRO = 0b111111  # fields_updated bits: xacc..zacc, xgyro..zgyro


def _three(name: str, values: list[float]) -> None:
    if len(values) != 3 or any(not v >= 0.0 for v in values):
        raise ValueError(f"{name} needs 3 values >= 0, got {values}")


@dataclass
class ImuConfig:
    device: str = field(
        default="/dev/ttyACM1",
        metadata={"doc": "serial device of the Pixhawk, or udpin:HOST:PORT / udpout:HOST:PORT"},
    )
    baud: int = field(default=921600, metadata={"doc": "serial baud rate (USB CDC ignores it)"})
    imu_message: str = field(
        default="HIGHRES_IMU", metadata={"doc": "IMU source: HIGHRES_IMU or SCALED_IMU"}
    )
    source_system: int = field(default=1, metadata={"doc": "Pixhawk sysid (0 = any)"})
    source_component: int = field(default=1, metadata={"doc": "Pixhawk component id (0 = any)"})
    system_id: int = field(default=1, metadata={"doc": "our MAVLink sysid"})
    component_id: int = field(
        default=mavlink.MAV_COMP_ID_ONBOARD_COMPUTER2, metadata={"doc": "our component id"}
    )
    request_rate_hz: float = field(
        default=100.0, metadata={"doc": "rate requested for IMU and attitude, Hz (0: none)"}
    )
    attitude_timeout_s: float = field(
        default=0.1, metadata={"doc": "older attitude is not published, s"}
    )
    orientation_stddev: list[float] = field(
        default_factory=lambda: [0.01, 0.01, 0.03],
        metadata={"doc": "roll, pitch, yaw 1-sigma, rad"},
    )
    angular_velocity_stddev: list[float] = field(
        default_factory=lambda: [0.003, 0.003, 0.003], metadata={"doc": "x, y, z 1-sigma, rad/s"}
    )
    linear_acceleration_stddev: list[float] = field(
        default_factory=lambda: [0.05, 0.05, 0.05], metadata={"doc": "x, y, z 1-sigma, m/s^2"}
    )
    data_timeout_s: float = field(
        default=0.5, metadata={"doc": "diagnostic ERROR after this long without IMU data, s"}
    )
    reconnect_period_s: float = field(default=1.0, metadata={"doc": "device retry period, s"})
    diagnostics_period_s: float = field(default=1.0, metadata={"doc": "/diagnostics period, s"})

    def __post_init__(self) -> None:
        if self.imu_message not in _IMU_MESSAGES:
            raise ValueError(f"imu_message must be one of {sorted(_IMU_MESSAGES)}")
        _three("orientation_stddev", self.orientation_stddev)
        _three("angular_velocity_stddev", self.angular_velocity_stddev)
        _three("linear_acceleration_stddev", self.linear_acceleration_stddev)
        if self.request_rate_hz < 0.0:
            raise ValueError("request_rate_hz must be >= 0")
        for name in (
            "attitude_timeout_s",
            "data_timeout_s",
            "reconnect_period_s",
            "diagnostics_period_s",
        ):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be > 0")
        try:
            make_transport(self.device, self.baud)
        except ValueError as exc:
            raise ValueError(f"device: {exc}") from None


def _diagonal(stddev: list[float]) -> list[float]:
    return np.diag(np.square(stddev)).ravel().tolist()


class PixhawkImu(Node):
    def __init__(self, **node_options) -> None:
        # node_options: rclpy Node keywords (cli_args, context, ...) when composed in one process
        super().__init__("pixhawk_imu", **node_options)
        self.cfg = declare_config(self, ImuConfig)
        self.codec_rx = MavlinkCodec(self.cfg.system_id, self.cfg.component_id)
        self.codec_tx = MavlinkCodec(self.cfg.system_id, self.cfg.component_id)
        self._cov_orientation = _diagonal(self.cfg.orientation_stddev)
        self._cov_rate = _diagonal(self.cfg.angular_velocity_stddev)
        self._cov_acc = _diagonal(self.cfg.linear_acceleration_stddev)
        self._lock = threading.Lock()
        self._attitude: np.ndarray | None = None
        self._attitude_time = float("-inf")
        self._last_imu = float("-inf")
        self._counts = {"imu": 0, "attitude": 0, "rejected": 0, "without_attitude": 0}
        self._period_imu = 0
        self._bad_reported = 0
        self._last_error = ""
        self._logged_error = ""
        self._last_diag = time.monotonic()
        self.pub_imu = self.create_publisher(Imu, topics.IMU, SENSOR)
        self.pub_diag = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, COMMAND)
        self.link = LinkRunner(
            make_transport(self.cfg.device, self.cfg.baud),
            self._on_bytes,
            on_connect=self._request_streams,
            reconnect_period=self.cfg.reconnect_period_s,
        )
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0, self._heartbeat, clock=steady)
        self.create_timer(self.cfg.diagnostics_period_s, self._publish_diagnostics, clock=steady)
        self.link.start()
        self.get_logger().info(
            f"reading {self.cfg.imu_message} + ATTITUDE_QUATERNION from {self.cfg.device}"
        )

    def _source_ok(self, msg) -> bool:
        return (self.cfg.source_system in (0, msg.get_srcSystem())) and (
            self.cfg.source_component in (0, msg.get_srcComponent())
        )

    def _on_bytes(self, data: bytes, t: float) -> None:
        """Reader thread: convert and publish."""
        for msg in self.codec_rx.decode(data):
            if not self._source_ok(msg):
                continue
            kind = msg.get_type()
            try:
                if kind == "ATTITUDE_QUATERNION":
                    q = ned_frd_to_enu_flu(msg.q1, msg.q2, msg.q3, msg.q4)
                    with self._lock:
                        self._attitude, self._attitude_time = q, t
                        self._counts["attitude"] += 1
                elif kind == self.cfg.imu_message:
                    self._publish_imu(msg, t)
            except ValueError as exc:
                with self._lock:
                    self._counts["rejected"] += 1
                    self._last_error = f"{kind}: {exc}"
                self.get_logger().warn(f"rejected {kind}: {exc}", throttle_duration_sec=1.0)

    def _publish_imu(self, msg, t: float) -> None:
        if msg.get_type() == "HIGHRES_IMU":
            if msg.fields_updated & _HIGHRES_ACC_GYRO != _HIGHRES_ACC_GYRO:
                raise ValueError("accelerometer or gyro fields not updated")
            acc = np.array([msg.xacc, msg.yacc, msg.zacc])
            rate = np.array([msg.xgyro, msg.ygyro, msg.zgyro])
        else:
            acc, rate = scaled_imu_to_si(
                (msg.xacc, msg.yacc, msg.zacc), (msg.xgyro, msg.ygyro, msg.zgyro)
            )
        acc, rate = frd_to_flu(acc), frd_to_flu(rate)
        out = Imu()
        out.header.stamp = self.get_clock().now().to_msg()
        out.header.frame_id = frames.IMU_LINK
        with self._lock:
            fresh = self._attitude is not None and t - self._attitude_time <= (
                self.cfg.attitude_timeout_s
            )
            attitude = self._attitude
            self._counts["imu"] += 1
            self._period_imu += 1
            self._last_imu = t
            if not fresh:
                self._counts["without_attitude"] += 1
        if fresh:
            out.orientation.x, out.orientation.y, out.orientation.z, out.orientation.w = (
                float(v) for v in attitude
            )
            out.orientation_covariance = self._cov_orientation
        else:
            out.orientation_covariance = [-1.0] + [0.0] * 8
        out.angular_velocity.x, out.angular_velocity.y, out.angular_velocity.z = (
            float(v) for v in rate
        )
        out.angular_velocity_covariance = self._cov_rate
        out.linear_acceleration.x, out.linear_acceleration.y, out.linear_acceleration.z = (
            float(v) for v in acc
        )
        out.linear_acceleration_covariance = self._cov_acc
        diagnostics.publish_from_thread(self, self.pub_imu, out)

    def _request_streams(self) -> None:
        self.get_logger().info(f"connected to {self.cfg.device}")
        if self.cfg.request_rate_hz <= 0.0:
            return
        interval_us = 1e6 / self.cfg.request_rate_hz
        target = (self.cfg.source_system or 1, self.cfg.source_component or 1)
        for msg_id in (
            _IMU_MESSAGES[self.cfg.imu_message],
            mavlink.MAVLINK_MSG_ID_ATTITUDE_QUATERNION,
        ):
            command = mavlink.MAVLink_command_long_message(
                *target,
                mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
                0,
                float(msg_id),
                interval_us,
                0,
                0,
                0,
                0,
                0,
            )
            self.link.write(self.codec_tx.encode(command))

    def _heartbeat(self) -> None:
        self.link.write(
            self.codec_tx.encode(
                mavlink.MAVLink_heartbeat_message(
                    mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
                    mavlink.MAV_AUTOPILOT_INVALID,
                    0,
                    0,
                    mavlink.MAV_STATE_ACTIVE,
                    3,
                )
            )
        )

    def _publish_diagnostics(self) -> None:
        now = time.monotonic()
        status = self.link.status()
        self._log_link_error(status.last_error)
        with self._lock:
            counts = dict(self._counts)
            rate = self._period_imu / max(now - self._last_diag, 1e-3)
            self._period_imu = 0
            age = now - self._last_imu
            attitude_age = now - self._attitude_time
        bad = self.codec_rx.counters.bad_frames
        new_bad, self._bad_reported = bad - self._bad_reported, bad
        self._last_diag = now
        if not status.connected:
            level, message = Level.ERROR, "device not connected"
        elif age > self.cfg.data_timeout_s:
            level, message = Level.ERROR, f"no {self.cfg.imu_message} for {age:.1f} s"
        elif attitude_age > self.cfg.attitude_timeout_s:
            level, message = Level.WARN, "no attitude: orientation not published"
        elif new_bad:
            level, message = Level.WARN, f"{new_bad} corrupt frames"
        else:
            level, message = Level.OK, f"{rate:.0f} Hz"
        values = {
            "device": status.description,
            "connected": status.connected,
            "imu_rate_hz": rate,
            **counts,
            "bad_frames": bad,
            "connects": status.connects,
            "last_error": self._last_error or status.last_error or "none",
        }
        self.pub_diag.publish(
            diagnostics.array(
                self.get_clock().now().to_msg(),
                [diagnostics.status("pixhawk_imu", self.cfg.device, level, message, values)],
            )
        )

    def _log_link_error(self, error: str) -> None:
        if error and error != self._logged_error:
            self.get_logger().warn(f"device: {error}")
        self._logged_error = error

    def on_shutdown(self) -> None:
        self.link.stop()


main = main_for(PixhawkImu)
