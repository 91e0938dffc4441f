#!/usr/bin/env python3
"""Benchmark of the EKF on simulator-generated sensor data: one JSON line on stdout.

The hull (usv_sim HullSimulator, the lake's chop of config/sim.yaml) follows the paper-lake
coverage plan (usv_planner; a lawnmower if the planner is not installed: "path" says which)
with the project's PathFollower and ThrustAllocator fed the ground truth, so the trajectory does
not depend on the estimator under test. The simulator's IMU (100 Hz) and RTK GPS (10 Hz, fixed,
sigma 2 cm, antenna on a lever arm) feed the core Estimator exactly as the node would.

Events: a 10 s GPS outage (STATUS_NO_FIX) at ``--outage-at``, a 5 m multipath jump for
``--jump-duration`` s at ``--jump-at``.

Figures (errors of base_link against the ground truth at every IMU epoch):
  pos_rmse_m, yaw_rmse_deg  steady state: after 10 s, outside the outage (+3 s) and jump (+5 s)
  outage_max_err_m          worst position error during the outage
  outage_max_nsigma         worst sqrt(e^T P^-1 e) during the outage (<= 3.44 = 3-sigma-equivalent
                            for 2 dof, 99.7 %) - does the reported covariance cover the error
  outage_end_err_m          position error just before the first fix after the outage
  reconverge_s              time from the first fix after the outage until the error stays below
                            ``--converged-m`` (0.05 m, 2.5 RTK sigmas) for the next 10 s
                            (0.0: the first fix already brings it below)
  jump_rejected             every jumped fix gated and the error stayed below 0.5 m (as an
                            outage of that length: the filter dead-reckons through it)
  predict_us, update_us     mean wall time per IMU sample (validation + predict + the 10 Hz
                            attitude update) and per GPS fix (conversion + gate + update)
  ref_loop_s                machine reference: best of 3 timings of
                            ``s = 0; for i in range(10_000_000): s += i`` in this run

  scripts/run.sh python scripts/bench_ekf.py [--duration 300]   (default: the whole mission)
                                             [--imu-rate 100] [--imu-oversample 1]
                                             [--predict-period 0.04]
                                             [--odometry-hz 25]  (read as the node publishes)
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
for pkg in ("usv_common", "usv_estimation", "usv_sim", "usv_control", "usv_planner"):
    sys.path.insert(0, str(ROOT / pkg))

from benchref import ref_loop_s  # noqa: E402  (scripts/ is sys.path[0])

from usv_common.frames import wrap_angle  # noqa: E402
from usv_common.geodesy import LocalFrame  # noqa: E402
from usv_common.mission_header import read_header  # noqa: E402
from usv_control.allocation import ThrustAllocator  # noqa: E402
from usv_control.follower import PathFollower  # noqa: E402
from usv_estimation.ekf_core import EkfConfig  # noqa: E402
from usv_estimation.estimator import Estimator  # noqa: E402
from usv_estimation.validation import GpsSample, ImuSample  # noqa: E402
from usv_sim.dynamics import HullSimulator  # noqa: E402
from usv_sim.environment import EnvironmentConfig  # noqa: E402
from usv_sim.sensors import GpsConfig, GpsModel, ImuConfig, ImuModel  # noqa: E402
from usv_sim.simulation import Simulation  # noqa: E402

MISSION = ROOT / "config" / "missions" / "paper_lake.geojson"
LEVER_ARM = (0.25, -0.10)  # m, antenna in base_link: exercises the lever-arm model
CONTROL_PERIOD_STEPS = 2  # follower at 50 Hz on the 100 Hz sim


def reference_path() -> tuple[np.ndarray, LocalFrame, str]:
    """(path (N, 2) m, map frame, name): the paper-lake plan, or a lawnmower without planner."""
    try:
        from usv_planner.api import plan_mission_file

        plan = plan_mission_file(MISSION)
        return np.asarray(plan.path, dtype=float), plan.mission.frame, "paper_lake"
    except ImportError:
        pts = []
        for k in range(12):
            y = 2.0 * k
            xs = (0.0, 40.0) if k % 2 == 0 else (40.0, 0.0)
            pts += [(xs[0], y), (xs[1], y)]
        return np.array(pts), read_header(MISSION).frame, "lawnmower"


def to_imu(s) -> ImuSample:
    return ImuSample(
        s.stamp, np.asarray(s.angular_velocity), np.asarray(s.linear_acceleration),
        np.asarray(s.orientation), s.angular_velocity_covariance,
        s.linear_acceleration_covariance, s.orientation_covariance,
    )  # fmt: skip


def to_gps(s, frame: LocalFrame, offset: tuple[float, float] | None) -> GpsSample:
    lat, lon = s.latitude, s.longitude
    if offset is not None and s.has_fix:
        x, y = frame.to_map(lat, lon)
        lat, lon = frame.to_geodetic(float(x) + offset[0], float(y) + offset[1])
    return GpsSample(
        s.stamp, float(lat), float(lon), s.altitude, int(s.status), s.covariance,
        int(s.covariance_type),
    )  # fmt: skip


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--duration", type=float, default=0.0, help="sim seconds (0: the whole mission)"
    )
    ap.add_argument("--outage-at", type=float, default=100.0, help="s")
    ap.add_argument("--jump-at", type=float, default=200.0, help="s")
    ap.add_argument("--jump-duration", type=float, default=3.0, help="s (< gate_reset_s)")
    ap.add_argument("--converged-m", type=float, default=0.05)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument(
        "--heading-bias",
        type=float,
        default=0.0,
        help="std (rad) of the IMU's constant heading offset (sim heading_bias_std)",
    )
    ap.add_argument(
        "--imu-drop",
        type=float,
        default=0.0,
        help="fraction of IMU samples lost before the filter (DDS under load), 0..1",
    )
    ap.add_argument(
        "--imu-rate",
        type=float,
        default=100.0,
        help="IMU sample rate, Hz (a divisor of the sim's 100 Hz; the Pixhawk's is 100)",
    )
    ap.add_argument(
        "--imu-oversample",
        type=int,
        default=1,
        help="internal IMU samples averaged per output (the simulated stack: 4 at 25 Hz)",
    )
    ap.add_argument(
        "--predict-period",
        type=float,
        default=0.0,
        help="EkfConfig.predict_period_s: IMU samples per prediction, s (0: one each)",
    )
    ap.add_argument(
        "--odometry-hz",
        type=float,
        default=0.0,
        help="read the estimate at this rate, as the node publishes it (0: every IMU epoch)",
    )
    args = ap.parse_args()
    outage = (args.outage_at, args.outage_at + 10.0)
    jump = (args.jump_at, args.jump_at + args.jump_duration)

    path, frame, path_name = reference_path()
    heading = math.atan2(path[1, 1] - path[0, 1], path[1, 0] - path[0, 0])
    env = EnvironmentConfig(
        disturbance_std=(0.4, 0.4, 0.05), disturbance_bound=(1.2, 1.2, 0.15),
        disturbance_period=0.2,
    )  # fmt: skip
    hull = HullSimulator(environment=env, seed=args.seed, x=path[0, 0], y=path[0, 1], yaw=heading)
    gps_cfg = GpsConfig(
        mode="fixed", antenna_x=LEVER_ARM[0], antenna_y=LEVER_ARM[1], outages=list(outage)
    )
    sim = Simulation(
        hull,
        ImuModel(
            ImuConfig(
                rate_hz=args.imu_rate,
                oversample=args.imu_oversample,
                heading_bias_std=args.heading_bias,
            ),
            seed=args.seed,
        ),
        GpsModel(gps_cfg, frame, seed=args.seed),
    )
    est = Estimator(
        EkfConfig(
            gps_lever_arm=[LEVER_ARM[0], LEVER_ARM[1], 0.0], predict_period_s=args.predict_period
        ),
        frame,
    )
    follower = PathFollower(path)
    allocator = ThrustAllocator()

    rows = []  # t, err, e_yaw, nsigma
    jump_outcomes = []
    imu_wall = gps_wall = read_wall = 0.0
    n_imu = n_gps = 0
    command = np.zeros(4)
    drop_rng = np.random.default_rng(args.seed + 1000)
    wall0 = time.perf_counter()
    while args.duration <= 0.0 or sim.time < args.duration:
        st = hull.state
        v = st.velocity_map
        out = follower.update(sim.time, st.x, st.y, st.yaw, v[0], v[1], st.r)
        command = allocator.allocate(out.wrench).forces
        for step in sim.advance(command, CONTROL_PERIOD_STEPS):
            if step.imu is not None and drop_rng.random() >= args.imu_drop:
                s = to_imu(step.imu)
                t0 = time.perf_counter()
                est.add_imu(s, s.stamp)
                imu_wall += time.perf_counter() - t0
                n_imu += 1
            if step.gps is not None:
                in_jump = jump[0] <= step.time < jump[1]
                g = to_gps(step.gps, frame, (5.0, 0.0) if in_jump else None)
                t0 = time.perf_counter()
                res = est.add_gps(g, g.stamp)
                gps_wall += time.perf_counter() - t0
                n_gps += 1
                if in_jump:
                    jump_outcomes.append(res.status)
            on_grid = args.odometry_hz <= 0.0 or (
                abs(step.time * args.odometry_hz - round(step.time * args.odometry_hz)) < 1e-6
            )
            if (
                step.imu is not None
                and est.initialized
                and est.sample_time == step.time
                and on_grid
            ):
                t0 = time.perf_counter()
                od = est.odometry()  # at every epoch the filter has reached (not dropped ones)
                read_wall += time.perf_counter() - t0
                e = np.array([od.x - step.state.x, od.y - step.state.y])
                P = od.pose_covariance.reshape(6, 6)[:2, :2]
                nsig = math.sqrt(float(e @ np.linalg.solve(P, e)))
                rows.append((step.time, math.hypot(*e), wrap_angle(od.yaw - step.state.yaw), nsig))
        if follower.done:
            break
    wall = time.perf_counter() - wall0

    r = np.array(rows)
    t, err, eyaw, nsig = r[:, 0], r[:, 1], r[:, 2], r[:, 3]
    steady = (t >= 10.0) & ~((t >= outage[0]) & (t < outage[1] + 3.0))
    steady &= ~((t >= jump[0]) & (t < jump[1] + 5.0))
    in_out = (t >= outage[0]) & (t < outage[1])
    after = (t >= outage[1]) & (t < outage[1] + 10.0)
    bad = np.nonzero(after & (err >= args.converged_m))[0]
    reconverge = float(t[bad[-1]] - outage[1] + 0.01) if len(bad) else 0.0
    before_return = np.nonzero(t < outage[1])[0]
    in_jump = (t >= jump[0]) & (t < jump[1] + 1.0)
    result = {
        "bench": "ekf",
        "path": path_name,
        "sim_s": round(float(t[-1]), 2),
        "pos_rmse_m": round(float(np.sqrt(np.mean(err[steady] ** 2))), 4),
        "yaw_rmse_deg": round(float(np.degrees(np.sqrt(np.mean(eyaw[steady] ** 2)))), 3),
        "pos_max_m": round(float(err[steady].max()), 4),
        "outage_max_err_m": round(float(err[in_out].max()), 3) if in_out.any() else None,
        "outage_max_nsigma": round(float(nsig[in_out].max()), 2) if in_out.any() else None,
        "outage_end_err_m": round(float(err[before_return[-1]]), 3) if len(before_return) else None,
        "reconverge_s": round(reconverge, 2),
        "heading_bias_deg": round(math.degrees(sim.imu.heading_bias), 2),
        "imu_rate_hz": args.imu_rate,
        "imu_oversample": args.imu_oversample,
        "imu_drop": args.imu_drop,
        "jump_m": 5.0,
        "jump_s": args.jump_duration,
        "jump_rejected": bool(jump_outcomes)
        and all(s == "gated" for s in jump_outcomes)
        and bool(err[in_jump].max() < 0.5),
        "jump_max_err_m": round(float(err[in_jump].max()), 3) if in_jump.any() else None,
        "predict_us": round(1e6 * imu_wall / max(n_imu, 1), 1),
        "update_us": round(1e6 * gps_wall / max(n_gps, 1), 1),
        # The filter's whole wall time (samples, fixes, the estimate's reads: a deferred
        # prediction runs in the read) per simulated second, ms.
        "filter_ms_per_sim_s": round(1e3 * (imu_wall + gps_wall + read_wall) / float(t[-1]), 2),
        "predict_period_s": args.predict_period,
        "odometry_hz": args.odometry_hz,
        "imu_msgs": n_imu,
        "gps_msgs": n_gps,
        "wall_s": round(wall, 1),
        "ref_loop_s": round(ref_loop_s(), 3),
    }
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
