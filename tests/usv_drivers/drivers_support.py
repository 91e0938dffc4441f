"""Helpers of the driver tests: a pty peer, the bridge's configured curves, JSONL records."""

from __future__ import annotations

import json
import os
import pathlib
import select
import time
import tty

import yaml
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
