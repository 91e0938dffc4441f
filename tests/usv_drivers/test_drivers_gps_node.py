"""rtk_gps as its own process, fed NMEA over a pseudo-terminal and from a log file (replay)."""

from __future__ import annotations

import math
import random

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from drivers_support import (
    CONFIG,
    GGA_FIXED,
    GGA_FLOAT,
    GGA_NOFIX,
    RMC_VALID,
    PtyPeer,
    fuzz_line,
    sentence,
)
from sensor_msgs.msg import NavSatFix, NavSatStatus

from usv_common import frames, gnss, topics
from usv_common.ros.qos import COMMAND, SENSOR

pytestmark = pytest.mark.ros


class GpsListener:
    def __init__(self, ros_node) -> None:
        self.node = ros_node
        self.fixes: list[NavSatFix] = []
        self.diag: dict[str, dict] = {}
        ros_node.create_subscription(NavSatFix, topics.GPS_FIX, self.fixes.append, SENSOR)
        ros_node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self._on_diag, COMMAND)

    def _on_diag(self, msg: DiagnosticArray) -> None:
        for s in msg.status:
            if s.name.startswith("rtk_gps"):
                self.diag[s.name] = {
                    "level": s.level[0],
                    "message": s.message,
                    **{kv.key: kv.value for kv in s.values},
                }

    def wait_fixes(self, n: int, timeout: float = 5.0) -> bool:
        return self.node.spin_until(lambda: len(self.fixes) >= n, timeout)


def test_gps_node_over_pty_with_fuzzed_stream(tmp_path, node_process, ros_node):
    peer = PtyPeer(tmp_path / "gps")
    try:
        node_process(
            "usv_drivers",
            "rtk_gps",
            params_files=[CONFIG / "rtk_gps.yaml"],
            params={"device": str(peer.link), "diagnostics_period_s": 0.25},
        )
        gps = GpsListener(ros_node)
        assert ros_node.spin_until(lambda: gps.node.count_publishers(topics.GPS_FIX) > 0, 15.0)
        ros_node.spin_until(lambda: "rtk_gps: nmea" in gps.diag, 5.0)

        # RTK fixed: GBAS status, 2 cm sigma; the diagnostic says RTK fixed.
        peer.write((GGA_FIXED + RMC_VALID).encode())
        assert gps.wait_fixes(1), "no fix published"
        fixed = gps.fixes[-1]
        assert fixed.header.frame_id == frames.GPS_LINK
        assert fixed.status.status == NavSatStatus.STATUS_GBAS_FIX
        assert fixed.latitude == pytest.approx(37 + 27.54213 / 60, abs=1e-9)
        assert fixed.longitude == pytest.approx(126 + 57.12032 / 60, abs=1e-9)
        assert fixed.altitude == pytest.approx(38.21 + 18.40)
        assert fixed.position_covariance_type == NavSatFix.COVARIANCE_TYPE_APPROXIMATED
        assert math.sqrt(fixed.position_covariance[0]) == pytest.approx(0.02)
        assert math.sqrt(fixed.position_covariance[0]) <= gnss.RTK_FIXED_MAX_SIGMA
        assert ros_node.spin_until(lambda: gps.diag["rtk_gps: fix"]["rtk_fixed"] == "True", 3.0)
        assert gps.diag["rtk_gps: fix"]["level"] == 0

        # RTK float: same status, decimetre covariance, flagged in the diagnostic (WARN).
        peer.write(GGA_FLOAT.encode())
        assert gps.wait_fixes(2)
        floating = gps.fixes[-1]
        assert floating.status.status == NavSatStatus.STATUS_GBAS_FIX
        assert math.sqrt(floating.position_covariance[0]) == pytest.approx(0.25 * 0.8)
        assert math.sqrt(floating.position_covariance[0]) > gnss.RTK_FIXED_MAX_SIGMA
        assert ros_node.spin_until(lambda: gps.diag["rtk_gps: fix"]["rtk_float"] == "True", 3.0)
        assert gps.diag["rtk_gps: fix"]["level"] == 1

        # No fix: NO_FIX, NaN position, unknown covariance; ERROR diagnostic.
        peer.write(GGA_NOFIX.encode())
        assert gps.wait_fixes(3)
        nofix = gps.fixes[-1]
        assert nofix.status.status == NavSatStatus.STATUS_NO_FIX and math.isnan(nofix.latitude)
        assert nofix.position_covariance_type == NavSatFix.COVARIANCE_TYPE_UNKNOWN

        # Checksum error, truncated line, random bytes: nothing published, each counted.
        count = len(gps.fixes)
        bad = GGA_FIXED.replace(",4,24,", ",4,25,") + GGA_FIXED[:35] + "\r\n"
        peer.write(
            bad.encode() + bytes(random.Random(3).getrandbits(8) for _ in range(64)) + b"\r\n"
        )
        assert ros_node.spin_until(
            lambda: (
                int(gps.diag["rtk_gps: nmea"]["checksum_errors"]) >= 1
                and int(gps.diag["rtk_gps: nmea"]["missing_checksum"]) >= 1
            ),
            3.0,
        ), gps.diag
        assert len(gps.fixes) == count

        # 10,000 fuzzed lines: the node keeps running and then publishes a good fix again.
        rng = random.Random(11)
        blob = b"".join(fuzz_line(rng) + b"\r\n" for _ in range(10_000))
        peer.write(blob, timeout=30.0)
        peer.write(sentence(GGA_FIXED[1:].split("*")[0].replace("031512.20", "031600.00")).encode())
        assert ros_node.spin_until(
            lambda: (
                gps.fixes[-1].header.stamp != fixed.header.stamp
                and gps.fixes[-1].status.status == NavSatStatus.STATUS_GBAS_FIX
                and math.sqrt(gps.fixes[-1].position_covariance[0]) == pytest.approx(0.02)
            ),
            20.0,
        )
        assert ros_node.spin_until(
            lambda: int(gps.diag["rtk_gps: nmea"]["dropped_total"]) > 5_000, 5.0
        ), gps.diag
        for fix in gps.fixes:
            if fix.status.status != NavSatStatus.STATUS_NO_FIX:
                assert -90 <= fix.latitude <= 90 and -180 <= fix.longitude <= 180
                assert all(math.isfinite(c) for c in fix.position_covariance)
    finally:
        peer.close()


def test_gps_replay_of_a_nmea_log(tmp_path, node_process, ros_node):
    log = tmp_path / "lake.nmea"
    epochs = []
    for i in range(5):
        t = f"0315{12 + i:02d}.00"
        epochs.append(sentence(GGA_FIXED[1:].split("*")[0].replace("031512.20", t)))
        epochs.append(sentence(RMC_VALID[1:].split("*")[0].replace("031512.20", t)))
    log.write_text("".join(epochs[:4]) + "garbage line\r\n$GNGGA,truncat\r\n" + "".join(epochs[4:]))
    gps = GpsListener(ros_node)
    node_process(
        "usv_drivers",
        "rtk_gps",
        params_files=[CONFIG / "rtk_gps.yaml"],
        params={
            "replay_file": str(log),
            "replay_speed": 5.0,
            "replay_loop": True,
            "diagnostics_period_s": 0.25,
        },
    )
    # Looping, so that the fixes published before discovery completed come round again.
    assert gps.wait_fixes(6, 20.0), len(gps.fixes)
    stamps = [f.header.stamp.sec + f.header.stamp.nanosec * 1e-9 for f in gps.fixes]
    gaps = sorted(b - a for a, b in zip(stamps, stamps[1:], strict=False))
    # 1 s between epochs at 5x: 0.2 s apart (paced by the UTC times, not dumped at once).
    assert gaps[len(gaps) // 2] == pytest.approx(0.2, abs=0.05)
    assert all(f.status.status == NavSatStatus.STATUS_GBAS_FIX for f in gps.fixes)
    assert ros_node.spin_until(
        lambda: int(gps.diag.get("rtk_gps: nmea", {}).get("dropped_total", 0)) >= 2, 5.0
    )
