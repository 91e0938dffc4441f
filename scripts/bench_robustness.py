#!/usr/bin/env python3
"""Robustness benchmark: the shipped controller on hulls that differ from its model.

In-process closed loop, no DDS (scripts/bench_control.py's loop: the planner's plan of the
bundled lake, PathFollower + ThrustAllocator cores at the follower's rate_hz, HullSimulator at
0.01 s RK4). Feedback (--feedback): "ekf" (default) = the full stack's estimate: the
simulator's IMU (100 Hz) and RTK GPS (10 Hz) models with config/sim.yaml's parameters feed the
EKF core (usv_estimation.estimator, config/ekf.yaml) and the follower gets its odometry, zero
wrench while the position std is above max_position_std, as the nodes do; "truth" = the true
state. What the in-process loop leaves out of the full stack: DDS transport and the follower
node's latency compensation, the Teensy bridge's PWM quantisation. scripts/mission.sh
--plant-seed N [--wind 5 270 --gusts] runs the same hulls through every node.
The simulator runs the perturbed hull ``usv_sim.plant.draw_plant(seed)``; the controller keeps
the model (usv_common.vehicle) unless --vehicle gives it an identified one.

Two lakes per seed, from the simulator's parameter files:
  calm  = config/sim.yaml (light chop, no wind)
  gusty = sim.yaml + sim_wind.yaml + sim_gusty.yaml (5 m/s wind, Gauss-Markov gusts, waves;
          what mission.sh --wind 5 270 --gusts runs)

One JSON line per seed and lake (bench "robustness_run"): cross-track RMSE, p95 and max (m)
of the TRUE track against the PLANNED polyline from the first FOLLOWING cycle to done, walked
by progress as usv_bringup.evaluate scores a recorded run (usv_control.path.
polyline_cross_track: independent of the follower's own figures; rmse_leg_m is bench_control's
leg-aware figure), swept fraction of the cleanable area (usv_planner.api.swept_fraction of the
true track), done, end error from home (m) 5 s after done, completed (done and within
HOME_TOLERANCE_M of home), stopped_cycles (control cycles without accepted odometry). Then one
summary line per lake (bench "robustness"): p95 over the seeds of the RMSE, the worst RMSE,
p95 and max, min swept, all completed, and the acceptance verdict (p95 RMSE <= 5 cm calm,
<= 10 cm gusty; every run completed; swept >= 0.98), with ref_loop_s.
Usage: scripts/run.sh python scripts/bench_robustness.py [--seeds 20] [--first-seed 0]
       [--workers 2] [--feedback ekf|truth] [--gains config/follower.yaml]
       [--vehicle identified.yaml] [--lakes calm gusty]
       scripts/run.sh python scripts/bench_robustness.py --summarise RUNS.jsonl [...]
       (the summary lines again from the per-seed lines of earlier, possibly partial, runs;
       the last line of a seed and lake wins)
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import pathlib
import sys
import time

import numpy as np
import yaml

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import bench_control as bc  # noqa: E402
from benchref import ref_loop_s  # noqa: E402

from usv_common.vehicle import DEFAULT_VEHICLE, VehicleModel  # noqa: E402
from usv_planner.api import plan_mission_file, swept_fraction  # noqa: E402
from usv_sim.plant import draw_plant  # noqa: E402

CONFIG = bc.ROOT / "config"
LAKES = {
    "calm": (CONFIG / "sim.yaml",),
    "gusty": (CONFIG / "sim.yaml", CONFIG / "sim_wind.yaml", CONFIG / "sim_gusty.yaml"),
}
ACCEPT_RMSE_P95 = {"calm": 0.05, "gusty": 0.10}  # m
ACCEPT_SWEPT = 0.98
HOME_TOLERANCE_M = 0.5  # as scripts/mission.sh


def load_vehicle(path: pathlib.Path | None) -> VehicleModel:
    """The controller's vehicle: the model, or the ``vehicle.*`` parameters of the
    path_follower in a parameter file (scripts/identify.sh's output)."""
    if path is None:
        return DEFAULT_VEHICLE
    doc = yaml.safe_load(path.read_text()) or {}
    for key, value in doc.items():
        if key.lstrip("/").split("/")[-1] == "path_follower":
            params = value.get("ros__parameters", {})
            veh = params.get("vehicle", {})
            flat = {k[len("vehicle.") :]: v for k, v in params.items() if k.startswith("vehicle.")}
            veh = {**veh, **flat}
            if "thruster_gains" in veh:
                veh["thruster_gains"] = tuple(veh["thruster_gains"])
            return VehicleModel(**veh)
    raise SystemExit(f"{path}: no path_follower parameters")


_PLAN = None


def _job(args: tuple) -> dict:
    global _PLAN
    seed, lake, gains_file, vehicle_file, feedback = args
    if _PLAN is None:
        _PLAN = plan_mission_file(bc.MISSION)
    plan = _PLAN
    gains = bc.load_gains(gains_file)
    env = bc.load_environment(*LAKES[lake])
    vehicle = load_vehicle(vehicle_file)
    t0 = time.process_time()
    r = bc.run(
        plan, gains, env, seed=seed, plant=draw_plant(seed), vehicle=vehicle, feedback=feedback
    )
    xte = np.abs(r["xte_plan"])
    return {
        "bench": "robustness_run",
        "lake": lake,
        "plant_seed": seed,
        "feedback": feedback,
        "rmse_m": round(float(np.sqrt(np.mean(xte**2))), 4),
        "p95_m": round(float(np.percentile(xte, 95)), 4),
        "max_m": round(float(xte.max()), 4),
        "rmse_leg_m": round(r["rmse_m"], 4),
        "swept_fraction": round(float(swept_fraction(plan.mission, r["track"])), 4),
        "done": r["done"],
        "mission_s": round(r["mission_s"], 1),
        "end_error_m": round(r["end_error_m"], 4),
        "completed": bool(r["done"] and r["end_error_m"] <= HOME_TOLERANCE_M),
        "stopped_cycles": r["stopped_cycles"],
        "cpu_s": round(time.process_time() - t0, 1),
    }


FEEDBACK = {
    "truth": "true state (in-process loop, no DDS)",
    "ekf": "EKF core on simulated IMU and RTK GPS (in-process loop, no DDS)",
}


def summarise(
    lake: str, runs: list[dict], ref: float, gains: str, vehicle: str, feedback: str = "truth"
) -> dict:
    rmse = np.array([r["rmse_m"] for r in runs])
    p95 = float(np.percentile(rmse, 95))
    swept = min(r["swept_fraction"] for r in runs)
    completed = all(r["completed"] for r in runs)
    return {
        "bench": "robustness",
        "lake": lake,
        "feedback": FEEDBACK[feedback],
        "gains": gains,
        "controller_vehicle": vehicle,
        "seeds": len(runs),
        "rmse_p95_over_seeds_m": round(p95, 4),
        "rmse_median_m": round(float(np.median(rmse)), 4),
        "rmse_worst_m": round(float(rmse.max()), 4),
        "p95_worst_m": round(max(r["p95_m"] for r in runs), 4),
        "max_worst_m": round(max(r["max_m"] for r in runs), 4),
        "swept_min": round(swept, 4),
        "all_completed": completed,
        "accept_rmse_p95_m": ACCEPT_RMSE_P95[lake],
        "accepted": bool(p95 <= ACCEPT_RMSE_P95[lake] and completed and swept >= ACCEPT_SWEPT),
        "ref_loop_s": round(ref, 3),
    }


def summarise_files(paths: list[pathlib.Path], feedback: str) -> None:
    """The summary lines of the ``feedback`` runs recorded in ``paths`` (JSON lines)."""
    runs: dict[tuple[str, int], dict] = {}
    for path in paths:
        for text in path.read_text().splitlines():
            try:
                line = json.loads(text)
            except json.JSONDecodeError:
                continue  # a line cut by a stopped run
            if line.get("bench") == "robustness_run" and line.get("feedback") == feedback:
                runs[(line["lake"], line["plant_seed"])] = line
    if not runs:
        raise SystemExit(f"no {feedback} robustness_run lines in {', '.join(map(str, paths))}")
    ref = ref_loop_s()
    for lake in sorted({lake for lake, _ in runs}):
        lines = [runs[k] for k in sorted(runs) if k[0] == lake]
        summary = summarise(lake, lines, ref, "config/follower.yaml", "model", feedback)
        summary["plant_seeds"] = [r["plant_seed"] for r in lines]
        summary["from"] = [str(p) for p in paths]
        print(json.dumps(summary), flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20, help="plant seeds 0..N-1 (default 20)")
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    ap.add_argument("--gains", type=pathlib.Path, default=CONFIG / "follower.yaml")
    ap.add_argument(
        "--vehicle",
        type=pathlib.Path,
        help="parameter file with the controller's vehicle.* (default: the model)",
    )
    ap.add_argument("--lakes", nargs="+", choices=sorted(LAKES), default=["calm", "gusty"])
    ap.add_argument(
        "--feedback",
        choices=sorted(FEEDBACK),
        default="ekf",
        help="the follower's odometry: ekf = the EKF core on the simulated IMU and GPS, as "
        "the full stack (default); truth = the true state",
    )
    ap.add_argument(
        "--summarise",
        type=pathlib.Path,
        nargs="+",
        metavar="JSONL",
        help="no runs: summarise the robustness_run lines of these files",
    )
    args = ap.parse_args()
    if args.summarise:
        summarise_files(args.summarise, args.feedback)
        return
    if args.seeds < 1 or args.workers < 1 or args.first_seed < 0:
        raise SystemExit("--seeds and --workers must be >= 1, --first-seed >= 0")
    ref = ref_loop_s()
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    # Seed by seed (both lakes of a seed together): a partial run still covers every lake.
    jobs = [
        (s, lake, args.gains, args.vehicle, args.feedback) for s in seeds for lake in args.lakes
    ]
    runs: dict[str, list[dict]] = {lake: [] for lake in args.lakes}
    with multiprocessing.Pool(args.workers) as pool:
        for line in pool.imap(_job, jobs):
            runs[line["lake"]].append(line)
            print(json.dumps(line), flush=True)
    gains = str(args.gains.relative_to(bc.ROOT) if args.gains.is_absolute() else args.gains)
    vehicle = str(args.vehicle) if args.vehicle else "model (usv_common.vehicle)"
    for lake in args.lakes:
        summary = summarise(lake, runs[lake], ref, gains, vehicle, args.feedback)
        print(json.dumps(summary), flush=True)


if __name__ == "__main__":
    main()
