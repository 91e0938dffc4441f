#!/usr/bin/env python3
"""Closed-loop benchmark of path_follower + thrust_allocator cores on the paper lake.

In-process, no DDS: the planner's paper-lake plan (usv_planner.api.plan_mission_file), the
simulator core (usv_sim.dynamics.HullSimulator, 0.01 s RK4 steps) and the control cores
(PathFollower.update + ThrustAllocator.allocate at the rate_hz of config/follower.yaml, forces
held between cycles), with feedback from the TRUE state. Environments come from the
simulator's own parameter files:
"calm" = config/sim.yaml (its default disturbance: light chop, no wind), "wind" = sim.yaml
overlaid with config/sim_wind.yaml (5 m/s wind, gusts, surface drift).

Per gain file, one JSON line:
  rmse_m, rmse_wind_m     cross-track RMSE (m) of the true track against the PLANNED polyline
                          (distance to the leg being driven and its two neighbours, so that a
                          path doubling back on itself is measured against the right pass),
                          every control cycle from start to done
  max_xte_m, ...          largest cross-track error (m)
  cycle_ms_median, _p99   follower.update + allocator.allocate wall time per cycle (ms)
  cycle_cpu_ms_...        the same in thread CPU time (ms): without the preemption a shared
                          machine adds to the wall-time tail
  end_error_m, ...        distance from home 5 s after the follower reported done (m)
  at_home                 both runs done and ended within 0.1 m of home
With --wind-sweep, one more line: the last gain file in that wind from each of 8 compass
directions (deg the wind blows FROM; RMSE and largest error per direction, the worst RMSE).
Usage: scripts/run.sh python scripts/bench_control.py [--gains config/a.yaml ...] [--wind-sweep]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import pathlib
import sys
import time

import numpy as np
import yaml

ROOT = pathlib.Path(__file__).resolve().parents[1]
for pkg in ("usv_common", "usv_planner", "usv_control", "usv_sim", "usv_estimation"):
    sys.path.insert(0, str(ROOT / pkg))

from benchref import ref_loop_s  # noqa: E402  (scripts/: this file's directory)

from usv_common.vehicle import DEFAULT_VEHICLE, VehicleModel  # noqa: E402
from usv_control.allocation import ThrustAllocator  # noqa: E402
from usv_control.follower import FollowerState, PathFollower  # noqa: E402
from usv_control.gains import FollowerGains  # noqa: E402
from usv_control.path import leg_cross_track, polyline_cross_track  # noqa: E402
from usv_planner.api import plan_mission_file  # noqa: E402
from usv_sim.dynamics import HullSimulator  # noqa: E402
from usv_sim.environment import EnvironmentConfig  # noqa: E402

MISSION = ROOT / "config" / "missions" / "paper_lake.geojson"
SHIPPED = ROOT / "config" / "follower.yaml"  # the control rate the boat runs at (rate_hz)
DT = 0.01
HOLD_AFTER_DONE = 5.0  # s of station keeping checked at the end
AT_HOME_TOLERANCE = 0.1  # m


def node_params(path: pathlib.Path, node: str) -> dict:
    """ros__parameters of ``node`` in a ROS parameter file (keys 'node' or '/**/node')."""
    doc = yaml.safe_load(path.read_text()) or {}
    for key, value in doc.items():
        if key.lstrip("/").split("/")[-1] == node:
            return value.get("ros__parameters", {})
    raise SystemExit(f"{path}: no parameters for node '{node}'")


def load_gains(path: pathlib.Path) -> FollowerGains:
    params = node_params(path, "path_follower")
    names = {f.name for f in dataclasses.fields(FollowerGains)}
    return FollowerGains(**{k: float(v) for k, v in params.items() if k in names})


def load_environment(*files: pathlib.Path) -> EnvironmentConfig:
    env: dict = {}
    for f in files:
        env.update(node_params(f, "simulator").get("environment", {}))
    return EnvironmentConfig(**env)


class EkfFeedback:
    """The full stack's estimate, in process: the simulator's IMU and RTK GPS models with the
    parameters of config/sim.yaml feed the EKF core (usv_estimation.estimator.Estimator, the
    parameters of config/ekf.yaml) as the ekf node does; the follower gets the odometry the
    node would publish, and a zero wrench while there is none or its position std is above the
    follower's ``max_position_std`` (the node's STOPPED "odometry too uncertain")."""

    def __init__(self, hull: HullSimulator, frame, seed: int) -> None:
        from usv_estimation.ekf_core import EkfConfig
        from usv_estimation.estimator import Estimator
        from usv_sim.sensors import GpsConfig, GpsModel, ImuConfig, ImuModel
        from usv_sim.simulation import Simulation

        sim_params = node_params(ROOT / "config" / "sim.yaml", "simulator")
        ekf_params = node_params(ROOT / "config" / "ekf.yaml", "ekf")
        names = {f.name for f in dataclasses.fields(EkfConfig)}
        seeds = [int(c.generate_state(1)[0]) for c in np.random.SeedSequence(seed).spawn(3)]
        self.sim = Simulation(
            hull,
            ImuModel(ImuConfig(**sim_params["imu"]), seeds[1]),
            GpsModel(GpsConfig(**sim_params["gps"]), frame, seeds[2]),
        )
        self.estimator = Estimator(
            EkfConfig(**{k: v for k, v in ekf_params.items() if k in names}), frame
        )
        self.frame = frame
        self.max_position_std = float(node_params(SHIPPED, "path_follower")["max_position_std"])

    def advance(self, forces, steps: int) -> None:
        """``steps`` sim steps with ``forces``; every sensor sample into the filter."""
        from bench_ekf import to_gps, to_imu  # the same sample conversion as bench_ekf's

        est = self.estimator
        for out in self.sim.advance(forces, steps):
            if out.imu is not None:
                est.add_imu(to_imu(out.imu), out.imu.stamp)
            if out.gps is not None:
                est.add_gps(to_gps(out.gps, self.frame, None), out.gps.stamp)

    def odometry(self) -> tuple | None:
        """(x, y, yaw, vx, vy, yaw rate) in map, or None when the follower would stop."""
        od = self.estimator.odometry()
        if od is None:
            return None
        cov = od.pose_covariance
        if math.sqrt(max(cov[0], cov[7], 0.0)) > self.max_position_std:
            return None
        return od.x, od.y, od.yaw, od.velocity_map[0], od.velocity_map[1], od.body_rates[2]


def run(
    plan,
    gains: FollowerGains,
    env: EnvironmentConfig,
    seed: int = 0,
    plant=None,
    vehicle: VehicleModel = DEFAULT_VEHICLE,
    feedback: str = "truth",
) -> dict:
    """One closed-loop mission; ``plant`` (usv_sim.plant.Plant) is the true hull (default: the
    model), ``vehicle`` the controller's and allocator's model of it; ``feedback`` "truth"
    (the true state) or "ekf" (EkfFeedback: simulated sensors through the EKF core)."""
    if feedback not in ("truth", "ekf"):
        raise ValueError(f"feedback must be 'truth' or 'ekf', got {feedback!r}")
    home = np.asarray(plan.mission.home, dtype=float)
    sim = HullSimulator(
        environment=env, dt=DT, seed=seed, x=home[0], y=home[1], yaw=0.0, plant=plant
    )
    ekf = EkfFeedback(sim, plan.mission.frame, seed) if feedback == "ekf" else None
    follower = PathFollower(plan.path, gains, vehicle)
    allocator = ThrustAllocator(vehicle)
    control_hz = float(node_params(SHIPPED, "path_follower")["rate_hz"])
    steps = int(round(1.0 / (control_hz * DT)))
    nominal = follower.length / gains.eta
    track, legs, cycle_ns, cpu_ns = [], [], [], []
    done_at = None
    state = sim.state
    stopped_cycles = 0
    following = False
    while sim.time < 3.0 * nominal + 120.0:
        vel = state.velocity_map
        t0, c0 = time.perf_counter_ns(), time.thread_time_ns()
        odom = (state.x, state.y, state.yaw, vel[0], vel[1], state.r) if ekf is None else None
        if ekf is not None:
            odom = ekf.odometry()
        if odom is None:
            out = follower.halt("no odometry the follower accepts yet")
            stopped_cycles += 1
        else:
            out = follower.update(sim.time, *odom)
        forces = allocator.allocate(out.wrench).forces
        cycle_ns.append(time.perf_counter_ns() - t0)
        cpu_ns.append(time.thread_time_ns() - c0)
        following = following or out.state == FollowerState.FOLLOWING
        if done_at is None:
            if following:  # scored as evaluate does: from the first FOLLOWING cycle to done
                track.append((state.x, state.y))
                legs.append(out.waypoint)
                done_at = sim.time if out.done else None
        elif sim.time >= done_at + HOLD_AFTER_DONE:
            break
        if ekf is not None:
            ekf.advance(forces, steps)
            state = sim.state
        else:
            for _ in range(steps):
                state = sim.step(forces)
    xte = leg_cross_track(plan.path, np.array(track), np.array(legs))
    # The independent figure: ground truth against the planned polyline, walked by progress
    # without the follower's leg index (usv_bringup.evaluate's scorer).
    xte_plan = polyline_cross_track(plan.path, np.array(track))
    return {
        "rmse_m": float(np.sqrt(np.mean(xte**2))),
        "max_xte_m": float(xte.max()),
        "done": done_at is not None,
        "mission_s": done_at if done_at is not None else math.nan,
        "end_error_m": float(math.hypot(state.x - home[0], state.y - home[1])),
        "cycle_ns": cycle_ns,
        "cpu_ns": cpu_ns,
        "track": np.array(track),
        "xte": xte,
        "xte_plan": xte_plan,
        "stopped_cycles": stopped_cycles,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--gains",
        nargs="+",
        type=pathlib.Path,
        default=[ROOT / "config" / "gains_sim.yaml", ROOT / "config" / "follower.yaml"],
        help="path_follower parameter files to compare (default: thesis sim gains, shipped)",
    )
    ap.add_argument(
        "--wind-sweep",
        action="store_true",
        help="also run the last gain file in the 5 m/s wind from 8 directions (one more line)",
    )
    args = ap.parse_args()
    ref = ref_loop_s()
    plan = plan_mission_file(MISSION)
    cfg = ROOT / "config"
    calm = load_environment(cfg / "sim.yaml")
    windy = load_environment(cfg / "sim.yaml", cfg / "sim_wind.yaml")
    for gains_file in args.gains:
        gains = load_gains(gains_file)
        a = run(plan, gains, calm)
        b = run(plan, gains, windy)
        ms = np.array(a["cycle_ns"] + b["cycle_ns"]) * 1e-6
        cpu_ms = np.array(a["cpu_ns"] + b["cpu_ns"]) * 1e-6
        line = {
            "bench": "control",
            "gains": str(gains_file.relative_to(ROOT) if gains_file.is_absolute() else gains_file),
            "mission": MISSION.name,
            "path_length_m": round(float(plan.stats["length_m"]), 2),
            "turns": int(plan.stats["turns"]),
            "rmse_m": round(a["rmse_m"], 4),
            "rmse_wind_m": round(b["rmse_m"], 4),
            "max_xte_m": round(a["max_xte_m"], 4),
            "max_xte_wind_m": round(b["max_xte_m"], 4),
            "cycle_ms_median": round(float(np.median(ms)), 4),
            "cycle_ms_p99": round(float(np.percentile(ms, 99)), 4),
            "cycle_cpu_ms_median": round(float(np.median(cpu_ms)), 4),
            "cycle_cpu_ms_p99": round(float(np.percentile(cpu_ms, 99)), 4),
            "cycles": int(ms.size),
            "mission_s": round(a["mission_s"], 1),
            "mission_wind_s": round(b["mission_s"], 1),
            "end_error_m": round(a["end_error_m"], 4),
            "end_error_wind_m": round(b["end_error_m"], 4),
            "at_home": bool(
                a["done"]
                and b["done"]
                and max(a["end_error_m"], b["end_error_m"]) <= AT_HOME_TOLERANCE
            ),
            "ref_loop_s": ref,
        }
        print(json.dumps(line), flush=True)
    if args.wind_sweep:
        gains = load_gains(args.gains[-1])
        rmse, worst = {}, {}
        for k in range(8):
            from_deg = 45.0 * k
            r = run(plan, gains, dataclasses.replace(windy, wind_from_deg=from_deg))
            rmse[f"{from_deg:.0f}"] = round(r["rmse_m"], 4)
            worst[f"{from_deg:.0f}"] = round(r["max_xte_m"], 4)
            if not (r["done"] and r["end_error_m"] <= AT_HOME_TOLERANCE):
                rmse[f"{from_deg:.0f}"] = None  # did not end at home
        sweep = {
            "bench": "control_wind_sweep",
            "gains": str(args.gains[-1]),
            "wind_speed_m_s": windy.wind_speed,
            "rmse_wind_by_from_deg": rmse,
            "max_xte_wind_by_from_deg": worst,
            "rmse_wind_worst_m": max((v for v in rmse.values() if v is not None), default=None),
            "all_at_home": all(v is not None for v in rmse.values()),
            "ref_loop_s": ref,
        }
        print(json.dumps(sweep), flush=True)


if __name__ == "__main__":
    main()
