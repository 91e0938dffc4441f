"""teensy_bridge: thruster forces (usv_msgs/ThrusterCommand, N) -> PWM over MAVLink to the Teensy.

Subscribes ``thrusters/command`` and ``thrusters/stop`` (std_msgs/Bool); serves
``thrusters/arm`` (std_srvs/SetBool); publishes ``thrusters/pwm`` (each frame handed to the
link's writer thread, which puts it on the wire; one replaced there by a newer frame before
the device took it is counted as ``frames_replaced`` in ``/diagnostics``) and
``/diagnostics``. The wire protocol is in usv_drivers/teensy_protocol.py and README.md.

A frame goes out at once on each valid command (low latency) and at ``frame_rate_hz`` on a
steady-clock timer (keep-alive, and neutral within one period of a command timeout); a tick
within half a period of the last frame sends nothing (command frames at up to
``max_command_rate_hz`` keep the wire busy: a sim at 10x real time). Timers and
timeouts run on the steady clock even with ``use_sim_time``: the Teensy's fail-safe is real time
and must not stall with /clock. Message stamps use the node clock (sim time in simulation).
"""

from __future__ import annotations

# First, before rclpy: from here a Ctrl-C during start-up is a clean stop (usv_common.ros).
import usv_common.ros  # noqa: F401

# isort: split
import threading
import time
from dataclasses import dataclass, field

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import Bool
from std_srvs.srv import SetBool

from usv_common import topics
from usv_common.ros import cdr, diagnostics
from usv_common.ros.clock import now_ns
from usv_common.ros.node import main_for
from usv_common.ros.params import ConfigError, declare_config
from usv_common.ros.qos import COMMAND
from usv_common.vehicle import DEFAULT_VEHICLE
from usv_drivers import teensy_protocol as proto
from usv_drivers.bridge import BridgeCore, FeedbackCheck, LinkMonitor
from usv_drivers.health import Level
from usv_drivers.link import LinkRunner, make_transport
from usv_drivers.mavlink_codec import MavlinkCodec
from usv_drivers.pwm import CurveTable, PwmFrame, PwmMapper, ThrusterCurve, sqrt_law_table
from usv_msgs.msg import ThrusterCommand, ThrusterPwm

_DEFAULT_FWD = sqrt_law_table(DEFAULT_VEHICLE.max_forward_thrust, 30.0, 1900.0)
_DEFAULT_REV = sqrt_law_table(DEFAULT_VEHICLE.max_reverse_thrust, 30.0, 1100.0)


@dataclass
class BridgeConfig:
    device: str = field(
        default="/dev/ttyACM0",
        metadata={"doc": "serial device of the Teensy, or udpout:HOST:PORT / udpin:HOST:PORT"},
    )
    baud: int = field(default=115200, metadata={"doc": "serial baud rate (USB CDC ignores it)"})
    frame_rate_hz: float = field(
        default=proto.FRAME_RATE_HZ, metadata={"doc": "keep-alive override frame rate, Hz"}
    )
    max_command_rate_hz: float = field(
        default=100.0,
        metadata={
            "doc": "most command-driven frames per second (the keep-alive timer sends "
            "the latest); caps the wire in faster-than-real-time runs, Hz"
        },
    )
    command_timeout_s: float = field(
        default=0.12, metadata={"doc": "neutral when no valid command for this long, s"}
    )
    require_arm: bool = field(
        default=False,
        metadata={"doc": "true: stay neutral until thrusters/arm is called with true"},
    )
    heartbeat_timeout_s: float = field(
        default=2.0, metadata={"doc": "link ERROR after this long without a Teensy heartbeat, s"}
    )
    heartbeat_warn_s: float = field(
        default=1.2, metadata={"doc": "link WARN after this long without a heartbeat, s"}
    )
    reconnect_period_s: float = field(
        default=1.0, metadata={"doc": "retry period while the device is absent, s"}
    )
    diagnostics_period_s: float = field(
        default=1.0, metadata={"doc": "period of /diagnostics (also sent on link change), s"}
    )
    system_id: int = field(default=proto.BRIDGE_SYSTEM_ID, metadata={"doc": "our MAVLink sysid"})
    component_id: int = field(
        default=proto.BRIDGE_COMPONENT_ID, metadata={"doc": "our MAVLink component id"}
    )
    teensy_system_id: int = field(
        default=proto.TEENSY_SYSTEM_ID, metadata={"doc": "the Teensy's MAVLink sysid"}
    )
    teensy_component_id: int = field(
        default=proto.TEENSY_COMPONENT_ID, metadata={"doc": "the Teensy's MAVLink component id"}
    )

    def __post_init__(self) -> None:
        for name in (
            "frame_rate_hz",
            "max_command_rate_hz",
            "command_timeout_s",
            "reconnect_period_s",
            "diagnostics_period_s",
        ):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if not 0.0 < self.heartbeat_warn_s < self.heartbeat_timeout_s:
            raise ValueError("need 0 < heartbeat_warn_s < heartbeat_timeout_s")
        try:
            make_transport(self.device, self.baud)
        except ValueError as exc:
            raise ValueError(f"device: {exc}") from None


@dataclass
class CurveConfig:
    """One thruster's calibration (see usv_drivers.pwm): force N -> pulse us, per direction."""

    forward_force: list[float] = field(
        default_factory=lambda: list(_DEFAULT_FWD.force),
        metadata={"doc": "forward table forces, N, increasing from 0"},
    )
    forward_pulse: list[float] = field(
        default_factory=lambda: list(_DEFAULT_FWD.pulse),
        metadata={"doc": "forward table pulses, us, first = deadband edge above 1500"},
    )
    reverse_force: list[float] = field(
        default_factory=lambda: list(_DEFAULT_REV.force),
        metadata={"doc": "reverse table force magnitudes, N, increasing from 0"},
    )
    reverse_pulse: list[float] = field(
        default_factory=lambda: list(_DEFAULT_REV.pulse),
        metadata={"doc": "reverse table pulses, us, first = deadband edge below 1500"},
    )
    inverted: bool = field(
        default=False, metadata={"doc": "pulses above 1500 push this thruster backwards"}
    )
    curve: ThrusterCurve | None = field(default=None, init=False)

    def __post_init__(self) -> None:
        try:
            self.curve = ThrusterCurve(
                CurveTable(tuple(self.forward_force), tuple(self.forward_pulse)),
                CurveTable(tuple(self.reverse_force), tuple(self.reverse_pulse)),
                inverted=self.inverted,
            )
        except ValueError as exc:
            raise ValueError(f"thruster curve: {exc}") from None


class TeensyBridge(Node):
    def __init__(self, **node_options) -> None:
        # node_options: rclpy Node keywords (cli_args, context, ...) when composed in one process
        super().__init__("teensy_bridge", **node_options)
        self.cfg = declare_config(self, BridgeConfig)
        curves = [
            declare_config(self, CurveConfig, prefix=f"thruster_{i + 1}.").curve
            for i in range(DEFAULT_VEHICLE.thruster_count)
        ]
        try:
            mapper = PwmMapper(curves, DEFAULT_VEHICLE)
        except ValueError as exc:
            raise ConfigError(f"teensy_bridge: {exc}") from None
        self.core = BridgeCore(mapper, self.cfg.command_timeout_s, self.cfg.require_arm)
        self.monitor = LinkMonitor(self.cfg.heartbeat_timeout_s, self.cfg.heartbeat_warn_s)
        self.feedback = FeedbackCheck()
        self.codec_tx = MavlinkCodec(self.cfg.system_id, self.cfg.component_id)
        self.codec_rx = MavlinkCodec(self.cfg.system_id, self.cfg.component_id)
        self._lock = threading.Lock()  # state shared with the link's reader thread
        self._feedback: tuple[int, ...] = ()
        self._frames_sent = 0
        self._frames_period = 0
        self._commands_period = 0
        self._bad_reported = 0
        self._last_level: Level | None = None
        self._device_down = False  # logged as down, not connected since
        self._clamped_reported = 0
        self._stale = 0
        self._sim_time = bool(self.get_parameter("use_sim_time").value)
        self._last_diag = time.monotonic()
        self._last_command_frame = float("-inf")
        self._last_frame_sent = float("-inf")  # monotonic s of the newest frame on the wire
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)

        self.pub_pwm = self.create_publisher(ThrusterPwm, topics.THRUSTER_PWM, COMMAND)
        self._pwm_msg = ThrusterPwm()
        self._not_clamped = (False,) * DEFAULT_VEHICLE.thruster_count
        self.pub_diag = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, COMMAND)
        # Raw: the forces and the stamp are read from the bytes (usv_common.ros.cdr), no
        # ThrusterCommand object per command.
        self.create_subscription(
            ThrusterCommand, topics.THRUSTER_COMMAND, self._on_command, COMMAND, raw=True
        )
        self.create_subscription(Bool, topics.STOP, self._on_stop, COMMAND)
        self.create_service(SetBool, topics.THRUSTER_ARM, self._on_arm)

        self.link = LinkRunner(
            make_transport(self.cfg.device, self.cfg.baud),
            self._on_bytes,
            on_connect=self._on_connect,
            reconnect_period=self.cfg.reconnect_period_s,
            # A device that does not drain (a full pty, a stuck USB CDC) must not hold the
            # executor's thread in write(): a writer thread sends, the newest override wins.
            background_writes=True,
        )
        self.link.start()
        self.create_timer(1.0 / self.cfg.frame_rate_hz, self._on_frame_timer, clock=self._steady)
        self.create_timer(proto.HEARTBEAT_PERIOD_S, self._send_heartbeat, clock=self._steady)
        self.get_logger().info(
            f"bridging {topics.THRUSTER_COMMAND} to the Teensy on {self.cfg.device}; neutral "
            f"until {'armed by ' + topics.THRUSTER_ARM + ' and ' if self.cfg.require_arm else ''}"
            f"commands arrive (timeout {self.cfg.command_timeout_s:.2f} s)"
        )

    # --- ROS inputs -------------------------------------------------------------------------

    def _command_time(self, stamp: float, arrival: float) -> float | None:
        """Monotonic time the command was made: arrival minus its age by the header stamp (s).

        A command delayed in transport is then timed out from when it was computed, and one
        older than the timeout is stale (None). Without a stamp, or on sim time (where stamp
        ages are sim seconds, not wall seconds), the arrival time is used.
        """
        if self._sim_time or stamp == 0.0:
            return arrival
        age = now_ns(self.get_clock()) * 1e-9 - stamp
        if age > self.cfg.command_timeout_s:
            return None
        return arrival - max(age, 0.0)

    def _on_command(self, data: bytes) -> None:
        now = time.monotonic()
        try:
            msg = cdr.thruster_command(data)
        except ValueError as exc:
            with self._lock:
                self.core.counters.rejected += 1
            self.get_logger().warn(
                f"rejected unreadable thruster command: {exc}", throttle_duration_sec=1.0
            )
            return
        made = self._command_time(msg.stamp, now)
        if made is None:
            with self._lock:
                self._stale += 1
            self.get_logger().warn(
                f"rejected stale thruster command (older than {self.cfg.command_timeout_s} s)",
                throttle_duration_sec=1.0,
            )
            return
        with self._lock:
            try:
                frame = self.core.command(list(msg.force), made)
            except ValueError as exc:
                self.get_logger().warn(
                    f"rejected thruster command: {exc}", throttle_duration_sec=1.0
                )
                return
            self._commands_period += 1
        if any(frame.clamped):
            self.get_logger().warn(
                f"thrust clamped to limits [-{DEFAULT_VEHICLE.max_reverse_thrust}, "
                f"{DEFAULT_VEHICLE.max_forward_thrust}] N: {list(msg.force)}",
                throttle_duration_sec=1.0,
            )
        # Commands faster than max_command_rate_hz (a sim at 10x real time) are not each put on
        # the wire: the keep-alive timer sends the latest within one frame period.
        if now - self._last_command_frame >= 1.0 / self.cfg.max_command_rate_hz:
            self._last_command_frame = now
            self._send_frame(now)

    def _on_stop(self, msg: Bool) -> None:
        with self._lock:
            changed = self.core.stopped != msg.data
            self.core.set_stop(bool(msg.data))
        if changed:
            self.get_logger().warn("STOP: neutral thrust" if msg.data else "stop released")
        self._send_frame(time.monotonic())

    def _on_arm(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        with self._lock:
            self.core.set_enabled(bool(request.data))
        self._send_frame(time.monotonic())
        response.success = True
        response.message = "armed: thrust follows commands" if request.data else "disarmed"
        self.get_logger().info(response.message)
        return response

    # --- wire -------------------------------------------------------------------------------

    def _send_frame(self, now: float) -> None:
        with self._lock:
            frame, armed = self.core.frame(now)
        data = self.codec_tx.encode(
            proto.override_message(
                frame.pulse_us, self.cfg.teensy_system_id, self.cfg.teensy_component_id
            )
        )
        if self.link.write(data, slot="override"):
            with self._lock:
                self.feedback.sent(frame.pulse_us, now)
                self._frames_sent += 1
                self._frames_period += 1
            self._last_frame_sent = now
            self._publish_pwm(frame, armed)

    def _publish_pwm(self, frame: PwmFrame, armed: bool) -> None:
        msg = self._pwm_msg  # one message, refilled (each frame on the wire is one)
        stamp = msg.header.stamp
        stamp.sec, stamp.nanosec = self.get_clock().now().seconds_nanoseconds()
        msg.pulse_us = frame.pulse_us
        msg.armed = armed
        msg.clamped = frame.clamped if armed else self._not_clamped
        self.pub_pwm.publish(msg)

    def _send_heartbeat(self) -> None:
        with self._lock:
            armed = self.core.armed(time.monotonic())
        self.link.write(self.codec_tx.encode(proto.bridge_heartbeat(armed)))

    def _on_connect(self) -> None:
        self.get_logger().info(f"connected to {self.cfg.device}")

    def _on_bytes(self, data: bytes, t: float) -> None:
        """Reader thread: the Teensy's heartbeats and feedback."""
        teensy = (self.cfg.teensy_system_id, self.cfg.teensy_component_id)
        with self._lock:
            for msg in self.codec_rx.decode(data):
                if (msg.get_srcSystem(), msg.get_srcComponent()) != teensy:
                    continue
                kind = msg.get_type()
                if kind == "HEARTBEAT":
                    self.monitor.heartbeat(t)
                elif kind == "SERVO_OUTPUT_RAW":
                    self._feedback = proto.pulses_of_feedback(msg)
                    self.feedback.report(self._feedback, t)

    # --- timers -----------------------------------------------------------------------------

    def _on_frame_timer(self) -> None:
        now = time.monotonic()
        # Keep-alive only where the wire idles: while command frames flow (one went out within
        # half a period) this tick adds nothing, and the newest command still goes out within
        # 1.5 periods (with the next command frame, or the next tick once they stop).
        if now - self._last_frame_sent >= 0.5 / self.cfg.frame_rate_hz:
            self._send_frame(now)
        status = self.link.status()
        self._log_device(status)
        with self._lock:
            new_bad = self.codec_rx.counters.bad_frames - self._bad_reported
            level, _ = self.monitor.grade(now, status.connected, new_bad, self.feedback.mismatch())
        if level != self._last_level or now - self._last_diag >= self.cfg.diagnostics_period_s:
            if self._last_level is not None and level != self._last_level:
                text = f"Teensy link {self._last_level.name} -> {level.name}"
                # rclpy fixes a call site's severity at its first call: one site per severity.
                if level == Level.OK:
                    self.get_logger().info(text)
                else:
                    self.get_logger().warn(text)
            self._publish_diagnostics(now)

    def _log_device(self, status) -> None:
        """WARN once per change, as the other drivers do: the device missing at start or gone
        (unplugged); once more only after it was connected again."""
        if status.connected:
            self._device_down = False
        elif status.last_error and not self._device_down:
            self._device_down = True
            self.get_logger().warn(
                f"Teensy device down: {status.last_error}; neutral thrust, retrying every "
                f"{self.cfg.reconnect_period_s:g} s"
            )

    def _publish_diagnostics(self, now: float) -> None:
        status = self.link.status()
        period = max(now - self._last_diag, 1e-3)
        with self._lock:
            bad_total = self.codec_rx.counters.bad_frames
            new_bad = bad_total - self._bad_reported
            level, message = self.monitor.grade(
                now, status.connected, new_bad, self.feedback.mismatch()
            )
            self._bad_reported = bad_total
            state = self.core.state_text(now)
            c = self.core.counters
            link_values = {
                "device": status.description,
                "connected": status.connected,
                "heartbeat_age_s": now - self.monitor.last_heartbeat
                if self.monitor.heartbeats
                else "never",
                "heartbeats": self.monitor.heartbeats,
                "frame_rate_hz": self._frames_period / period,
                "frames_sent": self._frames_sent,
                "bad_frames": bad_total,
                "connects": status.connects,
                "write_errors": status.write_errors,
                "frames_replaced": status.replaced,
                "last_error": status.last_error or "none",
                "feedback_pulse_us": list(self._feedback),
            }
            out_values = {
                "state": state,
                "command_rate_hz": self._commands_period / period,
                "commands": c.commands,
                "rejected_commands": c.rejected,
                "stale_commands": self._stale,
                "clamped_commands": c.clamped,
            }
            self._frames_period = self._commands_period = 0
            clamped_now = c.clamped
        out_level = Level.WARN if self.core.stopped else Level.OK
        if clamped_now > self._clamped_reported:
            out_level = Level.WARN
            state = f"{state}; thrust clamped"
        self._clamped_reported = clamped_now
        self._last_level, self._last_diag = level, now
        self.pub_diag.publish(
            diagnostics.array(
                self.get_clock().now().to_msg(),
                [
                    diagnostics.status(
                        "teensy_bridge: link", self.cfg.device, level, message, link_values
                    ),
                    diagnostics.status(
                        "teensy_bridge: thrusters", self.cfg.device, out_level, state, out_values
                    ),
                ],
            )
        )

    def on_shutdown(self) -> None:
        """Neutral frames and a disarmed heartbeat on the wire before the device closes."""
        with self._lock:
            self.core.set_enabled(False)
            neutral = self.core.mapper.neutral.pulse_us
        for _ in range(3):
            self.link.write(
                self.codec_tx.encode(
                    proto.override_message(
                        neutral, self.cfg.teensy_system_id, self.cfg.teensy_component_id
                    )
                )
            )
        self.link.write(self.codec_tx.encode(proto.bridge_heartbeat(False)))
        self.link.stop()


main = main_for(TeensyBridge)
