"""MAVLink 2 encoding and decoding with pymavlink, without pymavlink's connection layer.

The drivers own their transports (usv_drivers.link: serial or UDP, with reconnection), so they use
pymavlink's message classes and parser directly: ``MavlinkCodec.encode`` packs a message into
bytes (with its own sequence numbers) and ``decode`` feeds received bytes to the parser, which
keeps partial frames between calls and turns corrupted frames into counted errors instead of
exceptions. Pure module: no rclpy.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink2

mavlink = mavlink2  # the dialect module (message classes and MAV_* constants)


class _Sink:
    """A write-only file that keeps the last frame pymavlink wrote."""

    def __init__(self) -> None:
        self.data = b""

    def write(self, data: bytes) -> None:
        self.data = bytes(data)


@dataclass
class CodecCounters:
    """Decoder statistics (since start)."""

    messages: int = 0  # valid frames
    bad_frames: int = 0  # CRC failures, bad lengths, unknown message ids, garbage bytes


class MavlinkCodec:
    """Encodes messages as system ``system_id``/``component_id``; decodes any sender's frames.

    ``decode`` keeps parser state: call it from one thread (the link's reader).
    """

    def __init__(self, system_id: int, component_id: int) -> None:
        for name, value in (("system_id", system_id), ("component_id", component_id)):
            if not 0 <= value <= 255:
                raise ValueError(f"MAVLink {name} must be in [0, 255], got {value}")
        self._sink = _Sink()
        self.mav = mavlink2.MAVLink(self._sink, srcSystem=system_id, srcComponent=component_id)
        self.mav.robust_parsing = True  # corrupted frames come back as MAVLink_bad_data
        self.counters = CodecCounters()
        self._encode_lock = threading.Lock()  # timers and the reader thread both send

    def encode(self, message: mavlink2.MAVLink_message) -> bytes:
        """The wire bytes of ``message`` (advances this sender's sequence number). Thread-safe."""
        with self._encode_lock:
            self.mav.send(message)
            return self._sink.data

    def decode(self, data: bytes) -> list[mavlink2.MAVLink_message]:
        """Every complete valid message in ``data`` (partial frames are kept for the next call)."""
        out: list[mavlink2.MAVLink_message] = []
        try:
            messages = self.mav.parse_buffer(data) or []
        except Exception:  # noqa: BLE001 - pymavlink raises bare exceptions on some garbage
            self.counters.bad_frames += 1
            self.mav.buf = bytearray()
            self.mav.buf_index = 0
            return out
        for msg in messages:
            # Unknown message ids only ever come from corrupted bytes on these point links.
            if msg.get_type() == "BAD_DATA" or msg.get_type().startswith("UNKNOWN"):
                self.counters.bad_frames += 1
            else:
                self.counters.messages += 1
                out.append(msg)
        return out
