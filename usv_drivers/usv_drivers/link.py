"""Byte links to devices: serial ports and UDP sockets, with a reader thread that reconnects.

Endpoint strings (one parameter selects the transport):

* ``/dev/ttyACM0`` (any path): a serial device (USB CDC or UART) at the given baud rate; a
  pseudo-terminal slave or a symlink to one works too. Opened exclusively.
* ``udpout:HOST:PORT``: send to HOST:PORT from an ephemeral local port, read its replies.
* ``udpin:HOST:PORT``: bind HOST:PORT, read what arrives, reply to the last sender.

``LinkRunner`` owns one transport in a thread: it opens it (retrying every ``reconnect_period``
seconds while the device is absent), hands every received chunk to a callback, and reopens it
when the device disappears (a USB cable pulled, a pty closed). Writes come from any thread.
With ``background_writes`` a writer thread puts them on the wire, so the caller (a ROS
executor's only thread) never waits for a device that does not drain: a full pty buffer
blocked the whole stack for up to the write timeout. A write with a ``slot`` replaces the one
of the same slot still waiting (the latest frame wins). Pure module: no rclpy.
"""

from __future__ import annotations

import itertools
import os
import socket
import threading
import time
from collections.abc import Callable, Hashable
from dataclasses import dataclass

import serial


class LinkError(Exception):
    """The device cannot be opened, read or written."""


class SerialTransport:
    """A serial device (or pty) at ``baud``."""

    def __init__(self, device: str, baud: int) -> None:
        self.device = device
        self.baud = baud
        self._port: serial.Serial | None = None

    @property
    def description(self) -> str:
        return f"{self.device} @ {self.baud} baud"

    def open(self) -> None:
        if not os.path.exists(self.device):
            raise LinkError(f"{self.device}: no such device")
        try:
            self._port = serial.Serial(
                self.device, self.baud, timeout=0.05, write_timeout=0.05, exclusive=True
            )
        except (serial.SerialException, OSError, ValueError) as exc:
            raise LinkError(f"{self.device}: {exc}") from None

    def close(self) -> None:
        port, self._port = self._port, None
        if port is not None:
            try:
                port.close()
            except (serial.SerialException, OSError):
                pass

    def read(self, timeout: float) -> bytes:
        port = self._port
        if port is None:
            raise LinkError(f"{self.device}: not open")
        try:
            if port.timeout != timeout:  # pyserial's setter reconfigures the port (termios)
                port.timeout = timeout
            data = port.read(1)
            if data:
                waiting = port.in_waiting
                if waiting:
                    data += port.read(waiting)
            return data
        except (serial.SerialException, OSError, TypeError, AttributeError) as exc:
            # TypeError/AttributeError: pyserial's fd went away under a concurrent close.
            raise LinkError(f"{self.device}: {exc}") from None

    def write(self, data: bytes) -> None:
        port = self._port
        if port is None:
            raise LinkError(f"{self.device}: not open")
        try:
            port.write(data)
        except (serial.SerialException, OSError, TypeError, AttributeError) as exc:
            raise LinkError(f"{self.device}: {exc}") from None


class UdpTransport:
    """A UDP socket: ``udpout`` sends to (host, port); ``udpin`` binds it."""

    def __init__(self, mode: str, host: str, port: int) -> None:
        if mode not in ("udpin", "udpout"):
            raise ValueError(f"UDP mode must be udpin or udpout, got {mode!r}")
        self.mode, self.address = mode, (host, port)
        self._sock: socket.socket | None = None
        self._peer: tuple[str, int] | None = self.address if mode == "udpout" else None

    @property
    def description(self) -> str:
        return f"{self.mode}:{self.address[0]}:{self.address[1]}"

    def open(self) -> None:
        try:
            sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            if self.mode == "udpin":
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                sock.bind(self.address)
        except OSError as exc:
            raise LinkError(f"{self.description}: {exc}") from None
        self._sock = sock

    def close(self) -> None:
        sock, self._sock = self._sock, None
        if sock is not None:
            sock.close()

    def read(self, timeout: float) -> bytes:
        sock = self._sock
        if sock is None:
            raise LinkError(f"{self.description}: not open")
        try:
            sock.settimeout(timeout)
            data, sender = sock.recvfrom(65535)
        except TimeoutError:
            return b""
        except ConnectionRefusedError:
            return b""  # udpout: nobody listening yet (ICMP port unreachable); keep trying
        except OSError as exc:
            raise LinkError(f"{self.description}: {exc}") from None
        if self.mode == "udpin":
            self._peer = sender
        return data

    def write(self, data: bytes) -> None:
        sock, peer = self._sock, self._peer
        if sock is None:
            raise LinkError(f"{self.description}: not open")
        if peer is None:
            return  # udpin: no peer has spoken yet
        try:
            sock.sendto(data, peer)
        except ConnectionRefusedError:
            pass
        except OSError as exc:
            raise LinkError(f"{self.description}: {exc}") from None


Transport = SerialTransport | UdpTransport


def make_transport(endpoint: str, baud: int = 115200) -> Transport:
    """The transport of an endpoint string (see the module doc). Raises ValueError if malformed."""
    if endpoint.startswith(("udpin:", "udpout:")):
        mode, _, rest = endpoint.partition(":")
        host, sep, port_text = rest.rpartition(":")
        if not sep or not host or not port_text.isdigit() or not 0 < int(port_text) < 65536:
            raise ValueError(f"endpoint {endpoint!r}: expected {mode}:HOST:PORT")
        return UdpTransport(mode, host, int(port_text))
    if not endpoint:
        raise ValueError("endpoint is empty: give a serial device path or udpin:/udpout:HOST:PORT")
    if baud <= 0:
        raise ValueError(f"baud must be > 0, got {baud}")
    return SerialTransport(endpoint, baud)


@dataclass
class LinkStatus:
    """A snapshot of a link (thread-safe copy)."""

    description: str
    connected: bool
    connects: int  # successful opens since start (1 = never reconnected)
    bytes_rx: int
    bytes_tx: int
    write_errors: int
    last_error: str
    replaced: int = 0  # background writes replaced by a newer one of their slot before sending


class LinkRunner:
    """Owns a transport in a reader thread; see the module doc.

    ``on_bytes(data, t)`` is called from the reader thread with each received chunk and its
    arrival time (``time.monotonic()``, s); ``on_connect()`` after each successful open.
    ``background_writes``: writes are queued for a writer thread (see the module doc).
    """

    def __init__(
        self,
        transport: Transport,
        on_bytes: Callable[[bytes, float], None],
        on_connect: Callable[[], None] | None = None,
        reconnect_period: float = 1.0,
        read_timeout: float = 0.05,
        background_writes: bool = False,
    ) -> None:
        self._transport = transport
        self._on_bytes = on_bytes
        self._on_connect = on_connect
        self._reconnect_period = reconnect_period
        self._read_timeout = read_timeout
        self._lock = threading.Lock()  # state and counters (never held across I/O)
        self._io = threading.Lock()  # the transport's open, close and write (taken before _lock)
        self._stop = threading.Event()
        self._connected = False
        self._broken = False
        self._connects = 0
        self._bytes_rx = 0
        self._bytes_tx = 0
        self._write_errors = 0
        self._last_error = ""
        self._replaced = 0
        self._thread = threading.Thread(target=self._run, name="link", daemon=True)
        # Background writes: slot (or a sequence number) -> bytes, in the order they came.
        self._pending: dict[Hashable, bytes] = {}
        self._order = itertools.count()
        self._wake = threading.Condition(self._lock)
        self._writer = (
            threading.Thread(target=self._write_queued, name="link-writer", daemon=True)
            if background_writes
            else None
        )

    def start(self) -> None:
        self._thread.start()
        if self._writer is not None:
            self._writer.start()

    def stop(self) -> None:
        """Stop the threads and close the device (pending writes are done first)."""
        self._stop.set()
        if self._writer is not None and self._writer.is_alive():
            with self._wake:
                self._wake.notify()
            self._writer.join(timeout=2.0)
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        with self._io, self._lock:
            self._transport.close()
            self._connected = False

    def status(self) -> LinkStatus:
        with self._lock:
            return LinkStatus(
                self._transport.description,
                self._connected,
                self._connects,
                self._bytes_rx,
                self._bytes_tx,
                self._write_errors,
                self._last_error,
                self._replaced,
            )

    def write(self, data: bytes, slot: Hashable | None = None) -> bool:
        """Send ``data`` if the device is open; False if it is not (the error is recorded).

        With background writes: queued for the writer thread (True = queued); ``slot`` names
        what the bytes are (e.g. "override"), and a queued write of the same slot not yet sent
        is replaced by this one. Without: written now (``slot`` is not used).
        """
        with self._lock:
            if not self._connected or self._broken:
                return False
            if self._writer is not None:
                if slot is None:
                    slot = ("fifo", next(self._order))
                elif self._pending.pop(slot, None) is not None:
                    self._replaced += 1
                self._pending[slot] = data
                self._wake.notify()
                return True
        return self._write_now(data)

    def _write_now(self, data: bytes) -> bool:
        with self._io:
            with self._lock:  # closed (and maybe reopened) since the caller looked
                if not self._connected or self._broken:
                    return False
            try:
                self._transport.write(data)
            except LinkError as exc:
                with self._lock:
                    self._write_errors += 1
                    self._last_error = str(exc)
                    self._broken = True  # the reader thread closes and reopens it
                return False
        with self._lock:
            self._bytes_tx += len(data)
        return True

    def _write_queued(self) -> None:
        """Writer thread: the queued writes in order; at stop, what is queued, then exit."""
        while True:
            with self._wake:
                while not self._pending and not self._stop.is_set():
                    self._wake.wait()
                if not self._pending:
                    return
                data = self._pending.pop(next(iter(self._pending)))
                writable = self._connected and not self._broken
            if writable:
                self._write_now(data)

    def _run(self) -> None:
        while not self._stop.is_set():
            if not self._connected:
                try:
                    with self._io, self._lock:
                        self._transport.open()
                        self._connected, self._broken = True, False
                        self._connects += 1
                except LinkError as exc:
                    with self._lock:
                        self._last_error = str(exc)
                    self._stop.wait(self._reconnect_period)
                    continue
                if self._on_connect is not None:
                    self._on_connect()
            if self._broken:
                self._drop(self._last_error or "write failed")
                continue
            try:
                data = self._transport.read(self._read_timeout)
            except LinkError as exc:
                self._drop(str(exc))
                continue
            if data:
                with self._lock:
                    self._bytes_rx += len(data)
                self._on_bytes(data, time.monotonic())

    def _drop(self, reason: str) -> None:
        with self._io, self._lock:
            self._transport.close()
            self._connected = False
            self._last_error = reason
            self._pending.clear()  # frames for the link that went: not for the next one
        self._stop.wait(min(self._reconnect_period, 0.2))
