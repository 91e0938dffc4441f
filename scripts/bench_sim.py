#!/usr/bin/env python3
"""Throughput of the hull simulator: the core in-process and the node over DDS.

One JSON line:
  core_rtf                  HullSimulator.step steps per wall second x dt (0.01 s), with current,
                            5 m/s wind and disturbance on (thesis lake day, config/sim_wind.yaml)
  core_with_sensors_rtf     the same through Simulation.advance with the IMU (100 Hz) and RTK GPS
                            (10 Hz) models: the node's per-step work without ROS
  node_rtf                  achieved factor of the `simulator` node asked to run as fast as
                            possible, all sensors on, with a subscriber on every output in this
                            process: sim seconds of /clock per wall second
  node_rtf_requested_20     achieved factor when asked for 20
  imu_hz_received, gps_hz_received   messages per wall second this process received (as-fast run)
Usage: scripts/run.sh python scripts/bench_sim.py [--seconds 4]
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
for pkg in ("usv_common", "usv_sim", "usv_bringup"):  # usv_bringup: the node launcher
    sys.path.insert(0, str(ROOT / pkg))

from benchref import ref_loop_s  # noqa: E402

from usv_common.mission_header import read_header  # noqa: E402
from usv_sim.dynamics import HullSimulator  # noqa: E402
from usv_sim.environment import EnvironmentConfig  # noqa: E402
from usv_sim.sensors import GpsConfig, GpsModel, ImuModel  # noqa: E402
from usv_sim.simulation import Simulation  # noqa: E402

LAKE_DAY = EnvironmentConfig(
    current_velocity=(0.05, 0.0),
    wind_speed=5.0,
    disturbance_std=(0.8, 0.8, 0.1),
    disturbance_bound=(2.4, 2.4, 0.3),
    disturbance_period=0.5,
)
COMMAND = [6.0, 4.0, 5.0, 3.0]  # a turning, accelerating hull
MISSION = ROOT / "config" / "missions" / "paper_lake.geojson"  # its datum is the GPS's map


def core_rtf(steps: int = 20000) -> float:
    sim = HullSimulator(environment=LAKE_DAY)
    start = time.perf_counter()
    for _ in range(steps):
        sim.step(COMMAND)
    return steps * sim.dt / (time.perf_counter() - start)


def core_with_sensors_rtf(steps: int = 10000) -> float:
    sim = Simulation(
        HullSimulator(environment=LAKE_DAY),
        ImuModel(),
        GpsModel(GpsConfig(), read_header(MISSION).frame),
    )
    start = time.perf_counter()
    sim.advance(COMMAND, steps)
    return steps * sim.hull.dt / (time.perf_counter() - start)


def node_rtf(factor: float, seconds: float) -> dict:
    """Run the simulator node at ``factor`` (<= 0: as fast as possible) for ``seconds`` wall."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu, NavSatFix

    from usv_bringup.launcher import NodeProcess
    from usv_common import topics
    from usv_common.ros.qos import SENSOR
    from usv_msgs.msg import ThrusterCommand

    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("bench_sim", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    clock: list[tuple[float, float]] = []
    counts = {"imu": 0, "gps": 0}
    node.create_subscription(
        Clock,
        topics.CLOCK,
        lambda m: clock.append((m.clock.sec + 1e-9 * m.clock.nanosec, time.monotonic())),
        QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT),  # as a TimeSource
    )
    node.create_subscription(
        Imu, topics.IMU, lambda m: counts.__setitem__("imu", counts["imu"] + 1), SENSOR
    )
    node.create_subscription(
        NavSatFix, topics.GPS_FIX, lambda m: counts.__setitem__("gps", counts["gps"] + 1), SENSOR
    )
    node.create_publisher(ThrusterCommand, topics.THRUSTER_COMMAND, 10)  # releases the hold
    sim = NodeProcess(
        "usv_sim",
        "simulator",
        params_files=[ROOT / "config" / "sim.yaml", ROOT / "config" / "sim_wind.yaml"],
        params={
            "mission_file": str(MISSION),
            "real_time_factor": float(factor),
            "wait_for_command_publisher": True,
        },
        name=f"bench_simulator_{factor:g}",
    )
    try:
        deadline = time.monotonic() + 20.0
        while not any(s > 1.0 for s, _ in clock) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        if not clock:
            raise RuntimeError(f"no /clock from the simulator:\n{sim.output()[-2000:]}")
        s0, w0 = clock[-1]
        counts.update(imu=0, gps=0)
        end = w0 + seconds
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.01)
        s1, w1 = clock[-1]
        wall = w1 - w0
        return {
            "rtf": (s1 - s0) / wall,
            "imu_hz": counts["imu"] / wall,
            "gps_hz": counts["gps"] / wall,
        }
    finally:
        code = sim.stop()
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=context)
        if code != 0:
            print(f"simulator exited with {code}", file=sys.stderr)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=4.0, help="wall s per node run")
    args = parser.parse_args()
    fast = node_rtf(0.0, args.seconds)
    at_20 = node_rtf(20.0, args.seconds)
    print(
        json.dumps(
            {
                "core_rtf": round(core_rtf(), 1),
                "core_with_sensors_rtf": round(core_with_sensors_rtf(), 1),
                "node_rtf": round(fast["rtf"], 2),
                "node_rtf_requested_20": round(at_20["rtf"], 2),
                "imu_hz_received": round(fast["imu_hz"], 1),
                "gps_hz_received": round(fast["gps_hz"], 1),
                "dt_s": 0.01,
                "ref_loop_s": ref_loop_s(),
            }
        )
    )


if __name__ == "__main__":
    main()
