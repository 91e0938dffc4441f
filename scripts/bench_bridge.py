#!/usr/bin/env python3
"""Command-to-wire latency of teensy_bridge: ThrusterCommand published -> frame read by the Teensy.

Starts the Teensy stand-in (pty) and the bridge as their own processes, publishes commands with
a distinct pulse each, and matches each to the first frame carrying that pulse in the stand-in's
record (receive time on the same CLOCK_MONOTONIC). Prints one JSON line:
latency_ms_p50, latency_ms_p99, latency_ms_max (published -> read by the Teensy side), samples,
lost; the split publish_to_write_ms_p50/p99 (publish -> the bridge's write, from the stamps of
thrusters/pwm); host_oversleep_ms_p99/max (how late a 1 ms sleep
wakes on this host right after: its scheduling noise). Target: latency_ms_p99 < 5 ms.
On a virtual machine whose vCPUs the host deschedules now and then (a bare 2 ms sleep loop then
sees 30-225 ms gaps, every process at once), those stalls make the tail: a high
host_oversleep_ms_max next to a high p99 says so; measure again when it is quiet.
Run: scripts/run.sh python scripts/bench_bridge.py [--samples 400] [--rate 50]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "tests" / "usv_drivers"))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

import rclpy  # noqa: E402
from benchref import ref_loop_s  # noqa: E402
from drivers_support import bridge_mapper, read_records  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402

from usv_bringup.launcher import NodeProcess  # noqa: E402
from usv_common import topics  # noqa: E402
from usv_common.ros.qos import COMMAND  # noqa: E402
from usv_msgs.msg import ThrusterCommand, ThrusterPwm  # noqa: E402


def host_oversleep_ms(seconds: float = 2.0) -> dict[str, float]:
    """How late a 1 ms sleep wakes on this host now (ms): the scheduling noise floor."""
    late = []
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        t = time.monotonic()
        time.sleep(0.001)
        late.append((time.monotonic() - t - 0.001) * 1e3)
    return {
        "host_oversleep_ms_p99": round(float(np.percentile(late, 99)), 3),
        "host_oversleep_ms_max": round(float(np.max(late)), 3),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--samples", type=int, default=400)
    parser.add_argument("--rate", type=float, default=50.0, help="command rate, Hz")
    args = parser.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="bench_bridge-"))
    link, record = tmp / "teensy", tmp / "teensy.jsonl"
    standin = NodeProcess(
        "usv_drivers", "teensy_standin", args=["--pty-link", str(link), "--record", str(record)]
    )
    bridge = None
    rclpy.init()
    node = rclpy.create_node("bench_bridge")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        if not standin.wait_for_output("listening", 10.0):
            raise SystemExit(f"stand-in did not start: {standin.output()}")
        bridge = NodeProcess(
            "usv_drivers",
            "teensy_bridge",
            params_files=[ROOT / "config" / "teensy_bridge.yaml"],
            params={"device": str(link)},
        )
        pub = node.create_publisher(ThrusterCommand, topics.THRUSTER_COMMAND, COMMAND)
        written: list[tuple[float, list[int]]] = []  # (wall s of the write, pulses)
        node.create_subscription(
            ThrusterPwm,
            topics.THRUSTER_PWM,
            lambda m: written.append(
                (m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, list(m.pulse_us))
            ),
            COMMAND,
        )
        deadline = time.monotonic() + 20.0
        while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        time.sleep(1.0)
        mapper = bridge_mapper()
        sent: list[tuple[float, list[int]]] = []
        sent_wall: list[float] = []
        period = 1.0 / args.rate
        for i in range(args.samples):
            force = 1.0 + 8.0 * ((i * 37) % 200) / 200.0  # distinct successive pulses
            pulses = list(mapper.map([force] * 4).pulse_us)
            t = time.monotonic()
            msg = ThrusterCommand(force=[force] * 4)
            stamp = node.get_clock().now()
            msg.header.stamp = stamp.to_msg()
            pub.publish(msg)
            sent.append((t, pulses))
            sent_wall.append(stamp.nanoseconds * 1e-9)
            end = t + period
            while time.monotonic() < end:  # receive thrusters/pwm meanwhile
                executor.spin_once(timeout_sec=max(0.0, end - time.monotonic()))
        time.sleep(0.5)
        frames = [(r["rx"], r["pulse_us"]) for r in read_records(record) if r["event"] == "frame"]
        latencies, lost = [], 0
        j = 0
        for t, pulses in sent:
            while j < len(frames) and frames[j][0] < t:
                j += 1
            k = j
            while k < len(frames) and frames[k][1] != pulses and frames[k][0] < t + 0.5:
                k += 1
            if k < len(frames) and frames[k][1] == pulses:
                latencies.append((frames[k][0] - t) * 1e3)
            else:
                lost += 1
        lat = np.array(latencies)
        to_write = []
        for tw, (_, pulses) in zip(sent_wall, sent, strict=True):
            match = next((ts for ts, p in written if p == pulses and ts >= tw - 1e-3), None)
            if match is not None:
                to_write.append((match - tw) * 1e3)
        to_write_a = np.array(to_write) if to_write else np.array([np.nan])

        host = host_oversleep_ms()
        ref = ref_loop_s()
        print(
            json.dumps(
                {
                    "bench": "bridge_command_to_wire",
                    "latency_ms_p50": round(float(np.percentile(lat, 50)), 3),
                    "latency_ms_p99": round(float(np.percentile(lat, 99)), 3),
                    "latency_ms_max": round(float(lat.max()), 3),
                    "samples": int(lat.size),
                    "lost": lost,
                    "publish_to_write_ms_p50": round(float(np.percentile(to_write_a, 50)), 3),
                    "publish_to_write_ms_p99": round(float(np.percentile(to_write_a, 99)), 3),
                    "rate_hz": args.rate,
                    **host,
                    "ref_loop_s": ref,
                }
            )
        )
    finally:
        if bridge is not None:
            bridge.stop()
        standin.stop()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
