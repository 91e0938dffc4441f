"""Teensy stand-in: the firmware side of the teensy_bridge protocol, for tests and simulation.

It behaves as the Teensy firmware must (usv_drivers/README.md): neutral at start and after
``--failsafe-ms`` without a valid RC_CHANNELS_OVERRIDE, heartbeats at 1 Hz and SERVO_OUTPUT_RAW
feedback at 10 Hz. It records everything it receives as JSON lines, and can misbehave on request:

* ``--silent`` / SIGUSR1 (toggle): send nothing (it still receives and records).
* ``--garbage`` / SIGUSR2 (toggle): send random bytes in place of its messages.
* ``--stuck-thruster N``: output N stays neutral whatever arrives (and is reported so).

Endpoints: ``--pty-link PATH`` creates a pseudo-terminal and points the symlink PATH at its slave
(give PATH to the bridge as its device); ``--device PATH`` opens an existing serial device;
``--udp HOST:PORT`` binds a UDP port (bridge: ``udpout:HOST:PORT``). SIGINT/SIGTERM: exit 0.
ROS arguments (``--ros-args ...``, added by ros2 run/launch) are ignored.

Record lines: ``{"t": monotonic s, "wall": epoch s, "event": ...}`` with events ``start``
(link path), ``frame`` (pulse_us: the four channels of a valid override), ``rejected``
(pulse_us out of range), ``heartbeat`` (armed: the bridge's SAFETY_ARMED flag), ``failsafe``
(outputs forced neutral), ``mode`` (silent, garbage), ``bad_frames`` (count of corrupt frames).
"""

from __future__ import annotations

import argparse
import json
import os
import random
import select
import signal
import sys
import time
import tty
from dataclasses import dataclass, field

from usv_drivers import teensy_protocol as proto
from usv_drivers.mavlink_codec import MavlinkCodec, mavlink
from usv_drivers.pwm import PULSE_NEUTRAL_US


@dataclass
class StandinState:
    """What the emulated firmware is doing."""

    outputs: list[int] = field(default_factory=lambda: [PULSE_NEUTRAL_US] * proto.THRUSTER_CHANNELS)
    last_frame: float = float("-inf")  # monotonic s of the last valid override
    driving: bool = False  # outputs come from a command (not neutral by fail-safe)
    silent: bool = False
    garbage: bool = False
    stop: bool = False


class Recorder:
    """JSON-lines log, flushed per line so a test can read it while the stand-in runs."""

    def __init__(self, path: str | None) -> None:
        self._file = open(path, "a", buffering=1) if path else None  # noqa: SIM115

    def write(self, event: str, **fields) -> None:
        if self._file is not None:
            line = {"t": time.monotonic(), "wall": time.time(), "event": event, **fields}
            self._file.write(json.dumps(line) + "\n")

    def close(self) -> None:
        if self._file is not None:
            self._file.close()


def _strip_ros_args(argv: list[str]) -> list[str]:
    if "--ros-args" in argv:
        argv = argv[: argv.index("--ros-args")]
    return argv


def parse_args(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="teensy_standin", description=__doc__.split("\n")[0])
    where = parser.add_mutually_exclusive_group(required=True)
    where.add_argument("--pty-link", help="create a pty; symlink this path to its slave")
    where.add_argument("--device", help="open this existing serial device instead")
    where.add_argument("--udp", help="bind HOST:PORT (UDP) instead")
    parser.add_argument("--record", help="append received frames and events to this JSONL file")
    parser.add_argument(
        "--failsafe-ms",
        type=float,
        default=proto.TEENSY_FAILSAFE_S * 1e3,
        help="neutral after this long without a valid frame (ms)",
    )
    parser.add_argument("--heartbeat-hz", type=float, default=1.0 / proto.HEARTBEAT_PERIOD_S)
    parser.add_argument("--feedback-hz", type=float, default=proto.FEEDBACK_RATE_HZ)
    parser.add_argument("--system-id", type=int, default=proto.TEENSY_SYSTEM_ID)
    parser.add_argument("--component-id", type=int, default=proto.TEENSY_COMPONENT_ID)
    parser.add_argument("--silent", action="store_true", help="start silent (SIGUSR1 toggles)")
    parser.add_argument(
        "--garbage", action="store_true", help="start sending garbage (SIGUSR2 toggles)"
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the garbage bytes")
    parser.add_argument(
        "--stuck-thruster",
        type=int,
        choices=range(1, 5),
        default=None,
        help="emulate a dead output: this thruster (1-4) stays at 1500 us",
    )
    args = parser.parse_args(argv)
    for name in ("failsafe_ms", "heartbeat_hz", "feedback_hz"):
        if not getattr(args, name) > 0:
            parser.error(f"--{name.replace('_', '-')} must be > 0")
    return args


class _PtyEndpoint:
    """Master side of a fresh pty; the slave is held open so the bridge can come and go."""

    def __init__(self, link: str) -> None:
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)  # no echo, no line discipline: MAVLink is binary
        os.set_blocking(self.master, False)
        self.link = os.path.abspath(link)
        slave_path = os.ttyname(self.slave)
        if os.path.islink(self.link) or os.path.exists(self.link):
            os.unlink(self.link)
        os.symlink(slave_path, self.link)
        self.slave_path = slave_path
        self.fd = self.master

    def read(self) -> bytes:
        try:
            return os.read(self.master, 4096)
        except (BlockingIOError, InterruptedError):
            return b""

    def write(self, data: bytes) -> None:
        try:
            os.write(self.master, data)
        except (BlockingIOError, InterruptedError):
            pass  # nobody reading the slave: drop, as a UART would

    def close(self) -> None:
        try:
            if os.path.islink(self.link) and os.readlink(self.link) == self.slave_path:
                os.unlink(self.link)
        except OSError:
            pass
        os.close(self.master)
        os.close(self.slave)


class _DeviceEndpoint:
    """An existing serial device; reopened (every 0.5 s) if it goes away."""

    def __init__(self, device: str) -> None:
        import serial  # only this mode needs pyserial

        self._serial = serial
        self.device = device
        self.port = None
        self.fd = None
        self._open()
        if self.port is None:
            raise OSError(f"{device}: cannot open")

    @property
    def healthy(self) -> bool:
        return self.port is not None

    def _open(self) -> None:
        try:
            self.port = self._serial.Serial(self.device, 115200, timeout=0)
            self.fd = self.port.fileno()
        except (self._serial.SerialException, OSError):
            self.port, self.fd = None, None

    def reopen(self) -> None:
        time.sleep(0.5)
        self._open()

    def _lost(self) -> None:
        print(f"teensy_standin: {self.device} lost, reopening", file=sys.stderr, flush=True)
        try:
            self.port.close()
        except (self._serial.SerialException, OSError, AttributeError):
            pass
        self.port, self.fd = None, None

    def read(self) -> bytes:
        try:
            return self.port.read(4096)
        except (self._serial.SerialException, OSError, TypeError, AttributeError):
            self._lost()
            return b""

    def write(self, data: bytes) -> None:
        if self.port is None:
            return
        try:
            self.port.write(data)
        except (self._serial.SerialException, OSError, TypeError, AttributeError):
            self._lost()

    def close(self) -> None:
        if self.port is not None:
            self.port.close()


class _UdpEndpoint:
    def __init__(self, spec: str) -> None:
        import socket

        host, _, port = spec.rpartition(":")
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind((host, int(port)))
        self.sock.setblocking(False)
        self.peer = None
        self.fd = self.sock.fileno()

    def read(self) -> bytes:
        try:
            data, self.peer = self.sock.recvfrom(65535)
            return data
        except (BlockingIOError, InterruptedError):
            return b""

    def write(self, data: bytes) -> None:
        if self.peer is not None:
            try:
                self.sock.sendto(data, self.peer)
            except OSError:
                pass

    def close(self) -> None:
        self.sock.close()


def run(args: argparse.Namespace) -> int:
    state = StandinState(silent=args.silent, garbage=args.garbage)
    recorder = Recorder(args.record)
    rng = random.Random(args.seed)

    def toggle(attr: str):
        # Only flip a flag here: writing the record from a signal handler would re-enter the
        # file's buffer if the signal lands mid-write. The loop records the change.
        def handler(_sig, _frame) -> None:
            setattr(state, attr, not getattr(state, attr))

        return handler

    def stop(_sig, _frame) -> None:
        state.stop = True

    signal.signal(signal.SIGUSR1, toggle("silent"))
    signal.signal(signal.SIGUSR2, toggle("garbage"))
    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)

    try:
        if args.pty_link:
            endpoint = _PtyEndpoint(args.pty_link)
            where = endpoint.link
        elif args.device:
            endpoint = _DeviceEndpoint(args.device)
            where = args.device
        else:
            endpoint = _UdpEndpoint(args.udp)
            where = f"udp:{args.udp}"
    except (OSError, ValueError) as exc:
        print(f"teensy_standin: cannot open the link: {exc}", file=sys.stderr)
        return 1
    codec = MavlinkCodec(args.system_id, args.component_id)
    recorder.write("start", link=where, failsafe_ms=args.failsafe_ms)
    print(f"teensy_standin: listening on {where}", flush=True)

    failsafe_s = args.failsafe_ms * 1e-3
    next_heartbeat = next_feedback = time.monotonic()
    reported_bad = 0
    t0 = time.monotonic()

    def send(message) -> None:
        if state.silent:
            return
        if state.garbage:
            endpoint.write(bytes(rng.getrandbits(8) for _ in range(48)))
        else:
            endpoint.write(codec.encode(message))

    mode = (state.silent, state.garbage)
    while not state.stop:
        if not getattr(endpoint, "healthy", True):
            endpoint.reopen()
            continue
        if (state.silent, state.garbage) != mode:
            mode = (state.silent, state.garbage)
            recorder.write("mode", silent=state.silent, garbage=state.garbage)
        now = time.monotonic()
        deadline = min(next_heartbeat, next_feedback)
        if state.driving:
            deadline = min(deadline, state.last_frame + failsafe_s)
        timeout = max(0.0, deadline - now)
        try:
            ready, _, _ = select.select([endpoint.fd], [], [], min(timeout, 0.05))
        except InterruptedError:
            continue
        except (OSError, ValueError, TypeError):  # the device's fd went away
            ready = [endpoint.fd]  # read() notices and marks it lost
        if ready:
            data = endpoint.read()
            t_rx = time.monotonic()
            for msg in codec.decode(data):
                kind = msg.get_type()
                if kind == "RC_CHANNELS_OVERRIDE":
                    if (msg.target_system, msg.target_component) != (
                        args.system_id,
                        args.component_id,
                    ):
                        continue
                    pulses = proto.pulses_of_override(msg)
                    raw = [int(getattr(msg, f"chan{i + 1}_raw")) for i in range(4)]
                    if pulses is None:
                        recorder.write("rejected", pulse_us=raw, rx=t_rx)
                        continue
                    state.outputs = list(pulses)
                    if args.stuck_thruster is not None:
                        state.outputs[args.stuck_thruster - 1] = PULSE_NEUTRAL_US
                    state.last_frame = t_rx
                    state.driving = True
                    recorder.write("frame", pulse_us=raw, rx=t_rx)
                elif kind == "HEARTBEAT":
                    armed = bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
                    recorder.write(
                        "heartbeat",
                        armed=armed,
                        sysid=msg.get_srcSystem(),
                        compid=msg.get_srcComponent(),
                    )
            if codec.counters.bad_frames != reported_bad:
                reported_bad = codec.counters.bad_frames
                recorder.write("bad_frames", count=reported_bad)
        now = time.monotonic()
        if state.driving and now - state.last_frame > failsafe_s:
            state.outputs = [PULSE_NEUTRAL_US] * proto.THRUSTER_CHANNELS
            state.driving = False
            recorder.write("failsafe", silence_s=now - state.last_frame)
        if now >= next_heartbeat:
            send(proto.teensy_heartbeat(state.driving))
            next_heartbeat = now + 1.0 / args.heartbeat_hz
        if now >= next_feedback:
            send(proto.feedback_message(int((now - t0) * 1e6), state.outputs))
            next_feedback = now + 1.0 / args.feedback_hz

    # Exiting: a second Ctrl-C must not kill it (Python's finalisation resets the handlers).
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    recorder.write("stop")
    recorder.close()
    endpoint.close()
    return 0


def main(argv: list[str] | None = None) -> None:
    args = parse_args(_strip_ros_args(sys.argv[1:] if argv is None else argv))
    sys.exit(run(args))


if __name__ == "__main__":
    main()
