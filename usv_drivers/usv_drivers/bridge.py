"""The Teensy bridge's decisions, without ROS or I/O: arming, fail-safe and link health.

``BridgeCore`` decides what pulses go on the wire at any moment:

* neutral until armed; armed = enabled (the arm service, or at start unless ``require_arm``),
  not stopped (the stop topic), and a valid command younger than ``command_timeout``;
* a stop or a disarm drops the last command, so only a command received after the stop is
  lifted re-arms: no stale thrust resumes by surprise;
* forces outside the vehicle's limits are clamped and counted.

``LinkMonitor`` grades the link from the Teensy's heartbeats and the decoder's error count;
``FeedbackCheck`` compares what the Teensy reports it outputs with what was sent.
Times are monotonic seconds (the wire is real time even when ROS runs on sim time).
Pure module: no rclpy.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

from usv_drivers.health import Level
from usv_drivers.pwm import PwmFrame, PwmMapper


@dataclass
class BridgeCounters:
    commands: int = 0  # valid commands received
    rejected: int = 0  # malformed commands (wrong length, NaN)
    clamped: int = 0  # commands with at least one force clamped to the limits


class BridgeCore:
    """Arming state and the frame to send now; see the module doc."""

    def __init__(self, mapper: PwmMapper, command_timeout: float, require_arm: bool) -> None:
        if not command_timeout > 0.0:
            raise ValueError(f"command_timeout must be > 0 s, got {command_timeout}")
        self.mapper = mapper
        self.command_timeout = command_timeout
        self.enabled = not require_arm
        self.stopped = False
        self.counters = BridgeCounters()
        self._frame: PwmFrame | None = None
        self._frame_time = float("-inf")

    def command(self, force: Sequence[float], t: float) -> PwmFrame:
        """Take a force command (N) received at ``t``; raises pwm.CommandError if malformed."""
        try:
            frame = self.mapper.map(force)
        except ValueError:
            self.counters.rejected += 1
            raise
        self.counters.commands += 1
        if any(frame.clamped):
            self.counters.clamped += 1
        if self.enabled and not self.stopped:
            self._frame, self._frame_time = frame, t
        return frame

    def set_stop(self, stop: bool) -> None:
        """The stop topic: True holds neutral until False."""
        self.stopped = stop
        if stop:
            self._frame = None

    def set_enabled(self, enabled: bool) -> None:
        """The arm service: False disarms (neutral) until True."""
        self.enabled = enabled
        if not enabled:
            self._frame = None

    def armed(self, t: float) -> bool:
        """True when the last command is being applied at ``t``."""
        return (
            self._frame is not None
            and self.enabled
            and not self.stopped
            and t - self._frame_time <= self.command_timeout
        )

    def frame(self, t: float) -> tuple[PwmFrame, bool]:
        """(frame to send at ``t``, armed): neutral whenever not armed."""
        if self.armed(t):
            assert self._frame is not None
            return self._frame, True
        return self.mapper.neutral, False

    def state_text(self, t: float) -> str:
        if self.stopped:
            return "stopped (thrusters/stop)"
        if not self.enabled:
            return "disarmed (arm service)"
        if self.armed(t):
            return "armed"
        if self._frame is None:
            return "waiting for commands"
        return "command timeout: neutral"


class LinkMonitor:
    """Link grade from heartbeats: ERROR if none for ``timeout`` s (or the device is closed),
    WARN if one is late (``warn_after`` s) or corrupt frames arrived since the last grade."""

    def __init__(self, timeout: float, warn_after: float) -> None:
        if not 0.0 < warn_after < timeout:
            raise ValueError(f"need 0 < warn_after < timeout, got {warn_after}, {timeout}")
        self.timeout, self.warn_after = timeout, warn_after
        self.last_heartbeat = float("-inf")
        self.heartbeats = 0

    def heartbeat(self, t: float) -> None:
        self.last_heartbeat = t
        self.heartbeats += 1

    def grade(
        self, t: float, connected: bool, new_bad_frames: int, mismatch: str | None = None
    ) -> tuple[Level, str]:
        """(level, message) of the link at ``t``; ``mismatch`` from FeedbackCheck (WARN)."""
        if not connected:
            return Level.ERROR, "device not connected"
        age = t - self.last_heartbeat
        if self.heartbeats == 0:
            return Level.ERROR, "no heartbeat from the Teensy yet"
        if age > self.timeout:
            return Level.ERROR, f"no heartbeat for {age:.1f} s"
        if age > self.warn_after:
            return Level.WARN, f"heartbeat late ({age:.1f} s)"
        if mismatch is not None:
            return Level.WARN, mismatch
        if new_bad_frames > 0:
            return Level.WARN, f"{new_bad_frames} corrupt frames"
        return Level.OK, "link up"


class FeedbackCheck:
    """Compares the Teensy's reported outputs (SERVO_OUTPUT_RAW) with the pulses sent.

    A report at ``t`` matches when it equals (within ``tolerance_us``) one of the frames sent
    in the ``window`` s before it (the report lags the frames by the Teensy's loop and the
    link). ``consecutive`` mismatching reports in a row (a stuck output, a firmware that drops
    frames) make ``mismatch`` return a message until a report matches again.
    """

    def __init__(self, window: float = 0.25, tolerance_us: int = 1, consecutive: int = 3) -> None:
        self.window, self.tolerance_us, self.consecutive = window, tolerance_us, consecutive
        self._sent: deque[tuple[float, tuple[int, ...]]] = deque()
        self._misses = 0
        self._last_report: tuple[int, ...] = ()

    def sent(self, pulses: Sequence[int], t: float) -> None:
        self._sent.append((t, tuple(pulses)))
        while self._sent and self._sent[0][0] < t - 2.0 * self.window:
            self._sent.popleft()

    def _matches(self, report: tuple[int, ...], sent: tuple[int, ...]) -> bool:
        return len(report) == len(sent) and all(
            abs(a - b) <= self.tolerance_us for a, b in zip(report, sent, strict=True)
        )

    def report(self, pulses: Sequence[int], t: float) -> None:
        report = self._last_report = tuple(pulses)
        recent = [p for ts, p in self._sent if t - self.window <= ts <= t]
        if not recent:
            return  # nothing sent lately (link down): no basis to compare
        if any(self._matches(report, p) for p in recent):
            self._misses = 0
        else:
            self._misses += 1

    def mismatch(self) -> str | None:
        if self._misses >= self.consecutive:
            sent = list(self._sent[-1][1]) if self._sent else []
            return f"Teensy outputs {list(self._last_report)} us != sent {sent} us"
        return None
