#!/usr/bin/env python3
"""Benchmark of mcap_recorder throughput and mcap_replay timing; prints JSON lines.

    scripts/run.sh python scripts/bench_mcap.py [--rate 2000] [--seconds 5]

1. Recorder: the installed ``mcap_recorder`` (own process, default topics and parameters)
   records while this process publishes the stack's types (Imu, Odometry, ThrusterCommand,
   WrenchStamped, FollowerStatus, NavSatFix) at ``--rate`` messages per second in total, with
   the stack's QoS (sensor data best effort, the rest reliable). After SIGINT the bag is read
   back; drops = published - recorded.
2. Replay: a bag of 100 Hz IMU + 10 Hz GPS (``--seconds`` long) is played at rate 1 by the
   installed ``mcap_replay``; this process timestamps each arrival. Timing error of message i
   = (arrival_i - log_i) - median over i of (arrival - log): the deviation from the recorded
   spacing, with the constant transport latency removed. Median of |error| in ms.

Output: {"bench": "mcap", "msgs_per_s", "offered_msgs_per_s", "published", "recorded",
"drops", "replay_timing_err_ms_median", "replay_timing_err_ms_p95", "replay_publish_err_ms_median",
...}.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

import numpy as np  # noqa: E402
import rclpy  # noqa: E402
from benchref import ref_loop_s  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402

from usv_bringup.launcher import NodeProcess  # noqa: E402
from usv_common import topics  # noqa: E402
from usv_common.ros import qos  # noqa: E402
from usv_logging.mcap_reader import McapFile, bag_files  # noqa: E402


def _messages():
    """(topic, publisher QoS, message, share of the total rate)."""
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import Imu, NavSatFix

    from usv_msgs.msg import FollowerStatus, ThrusterCommand

    return [
        (topics.IMU, qos.SENSOR, Imu(), 0.45),
        (topics.GPS_FIX, qos.SENSOR, NavSatFix(), 0.05),
        (topics.ODOMETRY, qos.COMMAND, Odometry(), 0.2),
        (topics.CMD_WRENCH, qos.COMMAND, WrenchStamped(), 0.1),
        (topics.THRUSTER_COMMAND, qos.COMMAND, ThrusterCommand(force=[0.0] * 4), 0.1),
        (topics.FOLLOWER_STATUS, qos.COMMAND, FollowerStatus(), 0.1),
    ]


def bench_recorder(
    node, executor, rate: float, seconds: float, work: Path, params: dict | None = None
) -> dict:
    specs = _messages()
    pubs = [(node.create_publisher(type(m), t, q), m, share) for t, q, m, share in specs]
    bag = work / "bench_bag"
    rec = NodeProcess(
        "usv_logging",
        "mcap_recorder",
        params={"output": str(bag), **(params or {})},
        log_dir=work / "rec",
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not all(
        p.get_subscription_count() > 0 for p, _, _ in pubs
    ):
        executor.spin_once(timeout_sec=0.05)
    time.sleep(0.5)
    # Interleave the topics by their shares: a fixed schedule of publish instants.
    period = 1.0 / rate
    weights = np.array([s for _, _, s in pubs])
    counters = np.zeros(len(pubs))
    published = 0
    t0 = time.monotonic()
    n_total = int(rate * seconds)
    for k in range(n_total):
        target = t0 + k * period
        now = time.monotonic()
        if target > now:
            time.sleep(target - now)
        i = int(np.argmin(counters / weights))
        counters[i] += 1
        pub, msg, _ = pubs[i]
        if hasattr(msg, "header"):
            msg.header.stamp = node.get_clock().now().to_msg()
        pub.publish(msg)
        published += 1
    elapsed = time.monotonic() - t0
    time.sleep(1.0)  # the recorder drains its queues
    code = rec.stop(signal.SIGINT, timeout=30)
    recorded = sum(
        1
        for f in bag_files(bag)
        for m in McapFile(f).messages()
        if m.channel.topic.lstrip("/") in {t for t, _, _, _ in specs}
    )
    log_times = [
        m.log_time
        for f in bag_files(bag)
        for m in McapFile(f).messages()
        if m.channel.topic.lstrip("/") in {t for t, _, _, _ in specs}
    ]
    span = (max(log_times) - min(log_times)) / 1e9 if len(log_times) > 1 else float("nan")
    for p, _, _ in pubs:
        node.destroy_publisher(p)
    return {
        "offered_msgs_per_s": published / elapsed,
        "msgs_per_s": recorded / span if span > 0 else 0.0,
        "published": published,
        "recorded": recorded,
        "drops": published - recorded,
        "recorder_exit_code": code,
        "bag_bytes": sum(f.stat().st_size for f in bag_files(bag)),
    }


def bench_replay(node, executor, seconds: float, work: Path) -> dict:
    sys.path.insert(0, str(ROOT / "tests"))
    from sensor_msgs.msg import Imu, NavSatFix

    from support.mcap_testdata import sensor_run, write_bag

    events = sensor_run(duration=seconds)
    bag = write_bag(work / "replay_bag", events)
    arrivals: list[tuple[float, float]] = []

    def on_msg(m):
        arrivals.append((time.monotonic(), m.header.stamp.sec + m.header.stamp.nanosec * 1e-9))

    from rclpy.qos import QoSProfile, ReliabilityPolicy

    deep = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)  # measure, not drop
    subs = [
        node.create_subscription(Imu, topics.IMU, on_msg, deep),
        node.create_subscription(NavSatFix, topics.GPS_FIX, on_msg, deep),
    ]
    rep = NodeProcess(
        "usv_logging",
        "mcap_replay",
        params={"bag": str(bag), "wait_for_subscribers": 2, "delay": 0.5},
        log_dir=work / "rep",
    )
    deadline = time.monotonic() + seconds + 60
    while rep.alive() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)
    end = time.monotonic() + 0.5
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.01)
    out = rep.output()
    code = rep.stop()
    for s in subs:
        node.destroy_subscription(s)
    a = np.array(arrivals)
    lag = a[:, 0] - (a[:, 1] - a[0, 1])
    err_ms = np.abs(lag - np.median(lag)) * 1e3
    m = re.search(r"timing error median ([0-9.]+) ms", out)
    return {
        "replay_messages": len(events),
        "replay_received": int(len(a)),
        "replay_timing_err_ms_median": float(np.median(err_ms)),
        "replay_timing_err_ms_p95": float(np.quantile(err_ms, 0.95)),
        "replay_publish_err_ms_median": float(m.group(1)) if m else None,
        "replay_exit_code": code,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rate", type=float, default=2000.0, help="messages per second offered")
    parser.add_argument("--seconds", type=float, default=5.0, help="length of each run, s")
    parser.add_argument(
        "--drain-batch", type=int, default=None, help="recorder drain_batch (default: its own)"
    )
    args = parser.parse_args()
    rclpy.init()
    node = rclpy.create_node("bench_mcap")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        with tempfile.TemporaryDirectory(prefix="bench_mcap-") as tmp:
            work = Path(tmp)
            result = {"bench": "mcap", "rate": args.rate, "seconds": args.seconds}
            params = {} if args.drain_batch is None else {"drain_batch": args.drain_batch}
            result.update(params)
            result.update(bench_recorder(node, executor, args.rate, args.seconds, work, params))
            result.update(bench_replay(node, executor, args.seconds, work))
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    result["ref_loop_s"] = ref_loop_s()
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
