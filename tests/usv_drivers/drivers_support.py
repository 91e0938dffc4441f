"""Helpers of the driver tests: a pty peer, the bridge's configured curves, JSONL records."""

from __future__ import annotations

import json
import os
import pathlib
import random
import select
import time
import tty

import yaml

from usv_drivers.nmea import checksum
from usv_drivers.pwm import CurveTable, PwmMapper, ThrusterCurve

CONFIG = pathlib.Path(__file__).resolve().parents[2] / "config"


class PtyPeer:
    """The device side of a pseudo-terminal; the driver opens ``link`` (a symlink to the slave)."""

    def __init__(self, link: pathlib.Path) -> None:
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        os.set_blocking(self.master, False)
        self.link = pathlib.Path(link)
        if self.link.is_symlink():
            self.link.unlink()
        self.link.symlink_to(os.ttyname(self.slave))

    def write(self, data: bytes, timeout: float = 5.0) -> None:
        """Write all of ``data``, waiting while the driver drains the pty buffer."""
        view = memoryview(data)
        deadline = time.monotonic() + timeout
        while view:
            try:
                n = os.write(self.master, view)
                view = view[n:]
            except BlockingIOError:
                if time.monotonic() > deadline:
                    raise TimeoutError("driver stopped reading the pty") from None
                select.select([], [self.master], [], 0.05)

    def read(self) -> bytes:
        try:
            return os.read(self.master, 65536)
        except (BlockingIOError, OSError):
            return b""

    def close(self) -> None:
        for fd in (self.master, self.slave):
            try:
                os.close(fd)
            except OSError:
                pass
        if self.link.is_symlink():
            self.link.unlink()


def bridge_mapper() -> PwmMapper:
    """The PwmMapper of config/teensy_bridge.yaml (what the bridge runs with in the tests)."""
    params = yaml.safe_load((CONFIG / "teensy_bridge.yaml").read_text())["teensy_bridge"][
        "ros__parameters"
    ]
    curves = []
    for i in range(1, 5):
        p = params[f"thruster_{i}"]
        curves.append(
            ThrusterCurve(
                CurveTable(tuple(p["forward_force"]), tuple(p["forward_pulse"])),
                CurveTable(tuple(p["reverse_force"]), tuple(p["reverse_pulse"])),
                inverted=p["inverted"],
            )
        )
    return PwmMapper(curves)


def read_records(path: pathlib.Path) -> list[dict]:
    """The stand-in's JSON lines so far (a partly written last line is skipped)."""
    if not path.exists():
        return []
    out = []
    for line in path.read_text().splitlines():
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:
            pass
    return out


def sentence(body: str) -> str:
    """A full sentence with its checksum and line end."""
    return f"${body}*{checksum(body):02X}\r\n"


# Recorded-style epochs of an RTK receiver near Seoul (37.459 N, 126.952 E).
GGA_FIXED = sentence("GNGGA,031512.20,3727.54213,N,12657.12032,E,4,24,0.6,38.21,M,18.40,M,1.2,0101")
GGA_FLOAT = sentence("GNGGA,031513.20,3727.54210,N,12657.12035,E,5,21,0.8,38.30,M,18.40,M,2.0,0101")
GGA_SINGLE = sentence("GPGGA,031514.00,3727.5421,N,12657.1203,E,1,09,1.4,38.5,M,18.4,M,,")
GGA_NOFIX = sentence("GNGGA,031515.00,,,,,0,00,99.99,,,,,,")
RMC_VALID = sentence("GNRMC,031512.20,A,3727.54213,N,12657.12032,E,0.97,87.5,121226,,,R")
RMC_VOID = sentence("GPRMC,031515.00,V,,,,,,,121226,,,N")


def fuzz_line(rng: random.Random) -> bytes:
    """Random bytes, mutated or truncated valid sentences, and NMEA-looking noise."""
    valid = rng.choice([GGA_FIXED, GGA_FLOAT, GGA_NOFIX, RMC_VALID, RMC_VOID]).encode()
    kind = rng.randrange(5)
    if kind == 0:
        return bytes(rng.getrandbits(8) for _ in range(rng.randrange(1, 120)))
    if kind == 1:
        b = bytearray(valid)
        for _ in range(rng.randrange(1, 4)):
            b[rng.randrange(len(b) - 2)] = rng.getrandbits(8)
        return bytes(b)
    if kind == 2:
        return valid[: rng.randrange(1, len(valid))]
    if kind == 3:
        fields = valid.decode().strip().split(",")
        rng.shuffle(fields)
        body = ",".join(fields).lstrip("$").split("*")[0]
        return sentence(body).encode()  # correct checksum, scrambled fields
    return b"$" + bytes(rng.choice(b"0123456789.,NSEWAMV*-") for _ in range(rng.randrange(80)))
