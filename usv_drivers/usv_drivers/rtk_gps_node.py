"""rtk_gps: NMEA 0183 (GGA, RMC) from the RTK receiver -> sensor_msgs/NavSatFix on ``gps/fix``.

One NavSatFix per GGA: status and covariance from the fix quality and HDOP (usv_common.gnss),
so RTK fixed (2 cm) and RTK float (decimetres) share STATUS_GBAS_FIX but differ in covariance
and in the diagnostic. No-fix epochs are published as STATUS_NO_FIX with NaN position.
Altitude = GGA MSL altitude + geoid separation (ellipsoidal, as NavSatFix defines it). RMC
sentences are checked and reported (validity, mode, speed) in the diagnostic.

Input: a serial device (usv_drivers.link), or ``replay_file`` (a NMEA text log) paced by the
sentences' UTC times at ``replay_speed``. Bad lines are dropped and counted, never fatal.
"""

from __future__ import annotations

# First, before rclpy: from here a Ctrl-C during start-up is a clean stop (usv_common.ros).
import usv_common.ros  # noqa: F401

# isort: split
import math
import threading
import time
from dataclasses import dataclass, field

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import NavSatFix, NavSatStatus

from usv_common import frames, gnss, topics
from usv_common.ros import diagnostics
from usv_common.ros.node import main_for
from usv_common.ros.params import ConfigError, declare_config
from usv_common.ros.qos import COMMAND, SENSOR
from usv_drivers.health import Level
from usv_drivers.link import LinkRunner, make_transport
from usv_drivers.nmea import Gga, NmeaStream, Rmc

# Talker id -> NavSatStatus.service bits (GN = combined constellations).
_SERVICE = {
    "GP": NavSatStatus.SERVICE_GPS,
    "GL": NavSatStatus.SERVICE_GLONASS,
    "GA": NavSatStatus.SERVICE_GALILEO,
    "GB": NavSatStatus.SERVICE_COMPASS,
    "BD": NavSatStatus.SERVICE_COMPASS,
    "GN": NavSatStatus.SERVICE_GPS
    | NavSatStatus.SERVICE_GLONASS
    | NavSatStatus.SERVICE_GALILEO
    | NavSatStatus.SERVICE_COMPASS,
}
_FIX_LEVEL = {gnss.FixQuality.RTK_FIXED: Level.OK}


@dataclass
class GpsConfig:
    device: str = field(
        default="/dev/ttyUSB0",
        metadata={"doc": "serial device of the receiver, or udpin:HOST:PORT"},
    )
    baud: int = field(default=115200, metadata={"doc": "serial baud rate"})
    replay_file: str = field(
        default="", metadata={"doc": "NMEA text log to replay instead of the device ('' = live)"}
    )
    replay_speed: float = field(
        default=1.0, metadata={"doc": "replay pace, multiple of real time (by UTC times)"}
    )
    replay_loop: bool = field(default=False, metadata={"doc": "restart the log at its end"})
    fix_timeout_s: float = field(
        default=2.0, metadata={"doc": "diagnostic ERROR after this long without a GGA, s"}
    )
    reconnect_period_s: float = field(default=1.0, metadata={"doc": "device retry period, s"})
    diagnostics_period_s: float = field(default=1.0, metadata={"doc": "/diagnostics period, s"})

    def __post_init__(self) -> None:
        for name in ("replay_speed", "fix_timeout_s", "reconnect_period_s", "diagnostics_period_s"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be > 0")
        if not self.replay_file:
            try:
                make_transport(self.device, self.baud)
            except ValueError as exc:
                raise ValueError(f"device: {exc}") from None


def fix_message(gga: Gga) -> NavSatFix:
    """The NavSatFix of a GGA (header left to the caller)."""
    msg = NavSatFix()
    msg.header.frame_id = frames.GPS_LINK
    msg.status.service = _SERVICE.get(gga.talker, NavSatStatus.SERVICE_GPS)
    sigma = gnss.horizontal_sigma(gga.quality, gga.hdop) if gga.has_position else None
    if sigma is None:
        msg.status.status = NavSatStatus.STATUS_NO_FIX
        msg.latitude = msg.longitude = msg.altitude = math.nan
        msg.position_covariance_type = NavSatFix.COVARIANCE_TYPE_UNKNOWN
        return msg
    model = gnss.FIX_MODELS[gga.quality]
    msg.status.status = int(model.status)
    msg.latitude, msg.longitude = gga.latitude, gga.longitude
    alt = gga.altitude_ellipsoid
    msg.altitude = math.nan if alt is None else alt
    sv = model.vertical_factor * sigma
    msg.position_covariance = [sigma**2, 0.0, 0.0, 0.0, sigma**2, 0.0, 0.0, 0.0, sv**2]
    msg.position_covariance_type = NavSatFix.COVARIANCE_TYPE_APPROXIMATED
    return msg


class RtkGps(Node):
    def __init__(self, **node_options) -> None:
        # node_options: rclpy Node keywords (cli_args, context, ...) when composed in one process
        super().__init__("rtk_gps", **node_options)
        self.cfg = declare_config(self, GpsConfig)
        self.stream = NmeaStream()
        self._lock = threading.Lock()
        self._last_gga: Gga | None = None
        self._last_gga_time = float("-inf")
        self._last_rmc: Rmc | None = None
        self._fixes = 0
        self._dropped_reported = 0
        self._replay_done = False
        self._logged_error = ""
        self._stop = threading.Event()
        self._last_diag = time.monotonic()
        self.pub_fix = self.create_publisher(NavSatFix, topics.GPS_FIX, SENSOR)
        self.pub_diag = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, COMMAND)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(self.cfg.diagnostics_period_s, self._publish_diagnostics, clock=steady)
        self.link: LinkRunner | None = None
        self._replay: threading.Thread | None = None
        if self.cfg.replay_file:
            try:
                with open(self.cfg.replay_file, "rb") as f:
                    f.read(1)
            except OSError as exc:
                raise ConfigError(f"replay_file: {exc}") from None
            self._replay = threading.Thread(target=self._run_replay, name="replay", daemon=True)
            self._replay.start()
            self.get_logger().info(
                f"replaying {self.cfg.replay_file} at {self.cfg.replay_speed:g}x real time"
            )
        else:
            self.link = LinkRunner(
                make_transport(self.cfg.device, self.cfg.baud),
                self._on_bytes,
                reconnect_period=self.cfg.reconnect_period_s,
            )
            self.link.start()
            self.get_logger().info(f"reading NMEA from {self.cfg.device}")

    def _on_bytes(self, data: bytes, t: float) -> None:
        """Reader thread (device or replay): parse, publish each GGA."""
        with self._lock:
            sentences = self.stream.add_bytes(data)
        for sentence in sentences:
            self._handle(sentence, t)

    def _handle(self, sentence: Gga | Rmc, t: float) -> None:
        if isinstance(sentence, Rmc):
            with self._lock:
                self._last_rmc = sentence
            return
        msg = fix_message(sentence)
        msg.header.stamp = self.get_clock().now().to_msg()
        with self._lock:
            self._last_gga, self._last_gga_time = sentence, t
            self._fixes += 1
        diagnostics.publish_from_thread(self, self.pub_fix, msg)

    def _run_replay(self) -> None:
        """Feed the log line by line, sleeping between epochs by their UTC time differences."""
        while not self._stop.is_set():
            start_wall: float | None = None
            start_utc = 0.0
            with open(self.cfg.replay_file, "rb") as f:
                for line in f:
                    if self._stop.is_set():
                        return
                    with self._lock:
                        sentence = self.stream.add_sentence(line)
                    if sentence is None:
                        continue
                    utc = sentence.time_of_day
                    if utc is not None:
                        if start_wall is None:
                            start_wall, start_utc = time.monotonic(), utc
                        elapsed = (utc - start_utc) % 86400.0  # across midnight
                        delay = start_wall + elapsed / self.cfg.replay_speed - time.monotonic()
                        if delay > 0.0 and self._stop.wait(delay):
                            return
                    self._handle(sentence, time.monotonic())
            if not self.cfg.replay_loop:
                break
        self._replay_done = True
        self.get_logger().info(f"replay of {self.cfg.replay_file} finished")

    def _publish_diagnostics(self) -> None:
        now = time.monotonic()
        with self._lock:
            counts = dict(self.stream.counts)
            dropped = self.stream.dropped
            last_error = self.stream.last_error
            gga, rmc, fixes = self._last_gga, self._last_rmc, self._fixes
            age = now - self._last_gga_time
        new_dropped, self._dropped_reported = dropped - self._dropped_reported, dropped
        source = self.cfg.replay_file or self.cfg.device
        connected = True
        if self.link is not None:
            status = self.link.status()
            connected = status.connected
            if status.last_error and status.last_error != self._logged_error:
                self.get_logger().warn(f"device: {status.last_error}")
            self._logged_error = status.last_error

        if not connected:
            fix_level, fix_text = Level.ERROR, "device not connected"
        elif gga is None or age > self.cfg.fix_timeout_s:
            fix_level = Level.WARN if self._replay_done else Level.ERROR
            if self._replay_done:
                fix_text = "replay finished"
            elif gga is None:
                fix_text = "no GGA received yet"
            else:
                fix_text = f"no GGA for {age:.1f} s"
        elif not gga.has_position or gga.quality in gnss.NO_POSITION:
            fix_level, fix_text = Level.ERROR, f"no fix ({gga.quality.name})"
        else:
            fix_level = _FIX_LEVEL.get(gga.quality, Level.WARN)
            sigma = gnss.horizontal_sigma(gga.quality, gga.hdop)
            fix_text = f"{gga.quality.name}, sigma {sigma:.2f} m"
        sigma = gnss.horizontal_sigma(gga.quality, gga.hdop) if gga is not None else None
        fix_values = {
            "fix_quality": gga.quality.name if gga else "none",
            "rtk_fixed": bool(gga and gga.quality == gnss.FixQuality.RTK_FIXED),
            "rtk_float": bool(gga and gga.quality == gnss.FixQuality.RTK_FLOAT),
            "satellites": gga.satellites if gga else "none",
            "hdop": gga.hdop if gga and gga.hdop is not None else "none",
            "horizontal_sigma_m": sigma if sigma is not None else "none",
            "correction_age_s": gga.correction_age
            if gga and gga.correction_age is not None
            else "none",
            "fix_age_s": age if gga else "never",
            "fixes_published": fixes,
            "rmc_valid": rmc.valid if rmc else "none",
            "rmc_mode": (rmc.mode or "none") if rmc else "none",
            "speed_mps": rmc.speed if rmc and rmc.speed is not None else "none",
        }
        stream_level = Level.WARN if new_dropped else Level.OK
        stream_text = f"{new_dropped} lines dropped" if new_dropped else "clean"
        stream_values = {
            "source": source,
            "connected": connected,
            "gga": counts.get("GGA", 0),
            "rmc": counts.get("RMC", 0),
            "ignored_sentences": counts.get("unsupported", 0),
            "checksum_errors": counts.get("checksum", 0),
            "missing_checksum": counts.get("no_checksum", 0),
            "malformed": counts.get("malformed", 0),
            "overlong": counts.get("overlong", 0),
            "dropped_total": dropped,
            "last_error": last_error or "none",
        }
        self._last_diag = now
        self.pub_diag.publish(
            diagnostics.array(
                self.get_clock().now().to_msg(),
                [
                    diagnostics.status("rtk_gps: fix", source, fix_level, fix_text, fix_values),
                    diagnostics.status(
                        "rtk_gps: nmea", source, stream_level, stream_text, stream_values
                    ),
                ],
            )
        )

    def on_shutdown(self) -> None:
        self._stop.set()
        if self.link is not None:
            self.link.stop()
        if self._replay is not None:
            self._replay.join(timeout=2.0)


main = main_for(RtkGps)
