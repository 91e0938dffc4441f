#!/usr/bin/env python3
"""Identification benchmark: the fit on perturbed hulls, and the mission with what it found.

In-process, no DDS. Per plant seed (usv_sim.plant.draw_plant):
1. fly: the identification manoeuvre (usv_control.manoeuvre.ManoeuvrePlayer, open loop,
   commands at the manoeuvre node's 25 Hz) on the perturbed hull in the calm lake
   (config/sim.yaml: light chop); recorded as the stack records it: the simulator's IMU and
   RTK GPS samples (kept for the second stage) through the EKF core (bench_control.
   EkfFeedback), odometry body velocity = the EKF's velocity over ground rotated into
   base_link (``--odometry truth``: the true velocity plus white noise; ``colored``: plus
   noise of the EKF's size correlated over 1 s, the EKF's kind of error);
2. fit, as scripts/identify.sh fits: usv_control.identification.identify (equation error on the
   odometry) with the weighed mass (the true rigid-body mass, as on the boat), and with
   ``--fit oe`` usv_control.output_error.refine (output error on the GPS and the IMU, as
   identify.sh --output-error); written as identify.sh writes it (usv_bringup.identify.
   parameter_file) and read back as the bench's --vehicle reads a parameter file;
3. compare each drag coefficient and thruster gain with the true value (ratio fit / true;
   the issue's bound: within 15 %);
4. track (``--no-track`` skips it): the bundled lake's mission on the same hull, in each of
   ``--lakes`` (default calm; gusty: bench_robustness's 5 m/s gusty wind with waves), with
   the controller on the default model and on the identified one (bench_robustness's
   scoring: the true track against the plan; ``--feedback`` as bench_robustness).

One JSON line per seed (bench "identify_run", with the run's ref_loop_s) and a summary (bench
"identify"): worst ratio error per parameter over the seeds, seeds within 15 %, RMSE with the
identified vs the default model per lake, with ref_loop_s.
Usage: scripts/run.sh python scripts/bench_identify.py [--seeds 0 1 2] [--workers 2]
       [--odometry ekf|truth|colored] [--fit oe|ee] [--feedback truth|ekf] [--no-track]
       [--lakes calm gusty] [--manoeuvre short|long]
Tuning seeds 0-19; seeds 100-119 are held out (never tuned on).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import pathlib
import sys
import tempfile
import time

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import bench_control as bc  # noqa: E402
import bench_robustness as br  # noqa: E402
from bench_ekf import to_gps, to_imu  # noqa: E402
from benchref import ref_loop_s  # noqa: E402

from usv_bringup.identify import parameter_file  # noqa: E402
from usv_common.frames import map_to_body, quaternion_to_yaw  # noqa: E402
from usv_common.vehicle import DEFAULT_VEHICLE  # noqa: E402
from usv_control.identification import IdentificationData, identify  # noqa: E402
from usv_control.manoeuvre import DEFAULT_SEQUENCE, SEQUENCES, ManoeuvrePlayer  # noqa: E402
from usv_control.output_error import SensorSeries, refine  # noqa: E402
from usv_sim.dynamics import HullSimulator  # noqa: E402
from usv_sim.plant import DRAG_FIELDS, draw_plant  # noqa: E402

TOLERANCE = 0.15
COMMAND_STEPS = 4  # 0.01 s sim steps per manoeuvre command (25 Hz)
#: ``--odometry truth`` / ``colored``: the noise's standard deviation on u, v (m/s) and r
#: (rad/s). ``colored``: the EKF's odometry error as measured on plant seed 1 (1.1 cm/s RMS in
#: u and v, 2.3 mrad/s in r), correlated over COLORED_TIME_S (first-order, stationary).
WHITE_SIGMA = (0.01, 0.01, 0.005)
COLORED_SIGMA = (0.011, 0.011, 0.0023)
COLORED_TIME_S = 1.0


def fly(
    plan, plant, seed: int, odometry: str, manoeuvre: str = DEFAULT_SEQUENCE
) -> tuple[IdentificationData, SensorSeries]:
    """The manoeuvre (usv_control.manoeuvre.SEQUENCES[``manoeuvre``]) on ``plant`` in the
    calm lake, recorded as the stack records it: commands, odometry, and the raw GPS fixes
    (in map) and IMU samples (yaw, gyro z) the EKF took."""
    env = bc.load_environment(*br.LAKES["calm"])
    home = np.asarray(plan.mission.home, dtype=float)
    sim = HullSimulator(
        environment=env, dt=bc.DT, seed=seed, x=home[0], y=home[1], yaw=0.0, plant=plant
    )
    ekf = bc.EkfFeedback(sim, plan.mission.frame, seed)
    frame = plan.mission.frame
    rng = np.random.default_rng(seed)
    player = ManoeuvrePlayer(SEQUENCES[manoeuvre])
    ct, cf, vt, vel, gps, imu = [], [], [], [], [], []
    a = np.exp(-COMMAND_STEPS * bc.DT / COLORED_TIME_S)
    colored = rng.normal(0.0, COLORED_SIGMA) if odometry == "colored" else None
    while sim.time < player.duration:
        forces = player.forces_at(sim.time)
        ct.append(sim.time)
        cf.append(forces)
        for out in ekf.sim.advance(forces, COMMAND_STEPS):
            if out.imu is not None:
                q = out.imu.orientation
                imu.append((out.imu.stamp, quaternion_to_yaw(*q), out.imu.angular_velocity[2]))
                ekf.estimator.add_imu(to_imu(out.imu), out.imu.stamp)
            if out.gps is not None and out.gps.has_fix:
                x, y = frame.to_map(out.gps.latitude, out.gps.longitude)
                gps.append((out.gps.stamp, float(x), float(y)))
                ekf.estimator.add_gps(to_gps(out.gps, frame, None), out.gps.stamp)
        if odometry == "ekf":
            od = ekf.odometry()
            if od is None:
                continue
            _, _, yaw, vx, vy, r = od
            body = (*map_to_body(yaw, vx, vy), r)
        elif odometry == "colored":
            colored = a * colored + np.sqrt(1.0 - a * a) * rng.normal(0.0, COLORED_SIGMA)
            st = sim.state
            body = (st.u, st.v, st.r) + colored
        else:
            st = sim.state
            body = (st.u, st.v, st.r) + rng.normal(0.0, WHITE_SIGMA)
        vt.append(sim.time)
        vel.append(body)
    data = IdentificationData.from_series(np.array(ct), np.array(cf), np.array(vt), np.array(vel))
    g, i = np.array(gps), np.array(imu)
    return data, SensorSeries(g[:, 0], g[:, 1:3], i[:, 0], i[:, 1], i[:, 2])


def track(plan, plant, seed: int, vehicle, feedback: str, lake: str = "calm") -> dict:
    """The mission on ``plant`` in ``lake`` (bench_robustness.LAKES) with the controller on
    ``vehicle``: RMSE, p95, max (m)."""
    gains = bc.load_gains(br.CONFIG / "follower.yaml")
    env = bc.load_environment(*br.LAKES[lake])
    r = bc.run(plan, gains, env, seed=seed, plant=plant, vehicle=vehicle, feedback=feedback)
    xte = np.abs(r["xte_plan"])
    return {
        "rmse_m": round(float(np.sqrt(np.mean(xte**2))), 4),
        "p95_m": round(float(np.percentile(xte, 95)), 4),
        "max_m": round(float(xte.max()), 4),
        "completed": bool(r["done"] and r["end_error_m"] <= br.HOME_TOLERANCE_M),
    }


def _job(args: tuple) -> dict:
    seed, odometry, feedback, lakes, method, manoeuvre = args
    t0 = time.process_time()
    plan = br.plan_mission_file(bc.MISSION)
    plant = draw_plant(seed)
    true = plant.vehicle
    data, sensors = fly(plan, plant, seed, odometry, manoeuvre)
    fit = identify(data, mass=true.mass)  # the boat was weighed
    if method == "oe":
        fit = refine(data, fit, sensors, DEFAULT_VEHICLE)
    with tempfile.TemporaryDirectory() as tmp:
        path = pathlib.Path(tmp) / "identified.yaml"
        path.write_text(parameter_file(fit, f"bench_identify plant seed {seed}"))
        identified = br.load_vehicle(path)
    ratios = {n: getattr(identified, n) / getattr(true, n) for n in DRAG_FIELDS}
    for i, (g, t) in enumerate(zip(identified.thruster_gains, true.thruster_gains, strict=True)):
        ratios[f"gain_{i + 1}"] = g / t
    line = {
        "bench": "identify_run",
        "plant_seed": seed,
        "odometry": odometry,
        "manoeuvre": manoeuvre,
        "fit": fit.method,
        "ratio_fit_over_true": {k: round(v, 3) for k, v in ratios.items()},
        "worst_error": round(max(abs(v - 1.0) for v in ratios.values()), 3),
        "within_15pct": all(abs(v - 1.0) <= TOLERANCE for v in ratios.values()),
        "delay_s": {"fit": round(fit.delay, 3), "true": round(plant.delay, 3)},
        "prediction_nrmse": [round(v, 3) for v in fit.prediction_nrmse],
    }
    if lakes:
        line["feedback"] = feedback
        for lake in lakes:
            line[lake] = {
                "default_model": track(plan, plant, seed, br.DEFAULT_VEHICLE, feedback, lake),
                "identified_model": track(plan, plant, seed, identified, feedback, lake),
            }
    line["cpu_s"] = round(time.process_time() - t0, 1)
    return line


def summarise(runs: list[dict], ref: float) -> dict:
    names = list(runs[0]["ratio_fit_over_true"])
    worst = {n: round(max(abs(r["ratio_fit_over_true"][n] - 1.0) for r in runs), 3) for n in names}
    out = {
        "bench": "identify",
        "seeds": [r["plant_seed"] for r in runs],
        "odometry": runs[0]["odometry"],
        "manoeuvre": runs[0]["manoeuvre"],
        "fit": runs[0]["fit"],
        "worst_error_per_parameter": worst,
        "seeds_within_15pct": sum(r["within_15pct"] for r in runs),
        "all_within_15pct": all(r["within_15pct"] for r in runs),
    }
    lakes = [lake for lake in br.LAKES if lake in runs[0]]
    if lakes:
        out["feedback"] = runs[0]["feedback"]
    for lake in lakes:
        ident = [r[lake]["identified_model"]["rmse_m"] for r in runs]
        default = [r[lake]["default_model"]["rmse_m"] for r in runs]
        out[lake] = {
            "rmse_identified_m": ident,
            "rmse_default_m": default,
            "identified_at_least_as_good": all(i <= d for i, d in zip(ident, default, strict=True)),
            "all_completed": all(
                r[lake][m]["completed"] for r in runs for m in ("default_model", "identified_model")
            ),
        }
    return out | {"ref_loop_s": round(ref, 3)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2], help="plant seeds")
    ap.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    ap.add_argument("--odometry", choices=("ekf", "truth", "colored"), default="ekf")
    ap.add_argument("--feedback", choices=sorted(br.FEEDBACK), default="truth")
    ap.add_argument(
        "--fit", choices=("ee", "oe"), default="ee",
        help="ee: equation error on the odometry (identify.sh's default); oe: then the output "
        "error on the GPS and the IMU (identify.sh --output-error)",
    )  # fmt: skip
    ap.add_argument(
        "--manoeuvre", choices=sorted(SEQUENCES), default=DEFAULT_SEQUENCE,
        help=f"the sequence flown (usv_control.manoeuvre.SEQUENCES; default {DEFAULT_SEQUENCE})",
    )  # fmt: skip
    ap.add_argument("--no-track", action="store_true", help="the fit only, no missions")
    ap.add_argument(
        "--lakes", nargs="+", choices=sorted(br.LAKES), default=["calm"],
        help="lakes of the tracking missions (default calm; gusty: 5 m/s wind, gusts, waves)",
    )  # fmt: skip
    args = ap.parse_args()
    if args.workers < 1 or min(args.seeds) < 0:
        raise SystemExit("--workers must be >= 1, seeds >= 0")
    ref = ref_loop_s()
    lakes = () if args.no_track else tuple(args.lakes)
    jobs = [(s, args.odometry, args.feedback, lakes, args.fit, args.manoeuvre) for s in args.seeds]
    runs = []
    with multiprocessing.Pool(args.workers) as pool:
        for line in pool.imap(_job, jobs):
            runs.append(line)
            # each line carries the reference too: a run stopped early still has it
            print(json.dumps(line | {"ref_loop_s": round(ref, 3)}), flush=True)
    print(json.dumps(summarise(runs, ref)), flush=True)


if __name__ == "__main__":
    main()
