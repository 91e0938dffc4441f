#!/usr/bin/env python3
"""Obstacle avoidance on seeded random scenes of the bundled lake (issue 18).

In-process, no DDS (CPU is scarce on the shared machine): usv_bringup.obstacle_run, i.e. the
simulator's cores (hull, obstacles, the lidar at 10 Hz), the follower with its avoidance layer
fed by the scans, the allocator, TRUE-state feedback (no EKF), and the skipped stretches
re-planned with the coverage planner at the end. Scenes: ``--scenarios`` seeds from
``--first-seed``; each has 2-10 obstacles drawn by usv_sim.obstacles.random_obstacles (static
buoys, swimmers 0.3-1 m/s, rowing boats 1-2 m/s, drifting logs).

One JSON line per scene (seed, obstacles by kind, completed, min_obstacle_clearance_m,
collisions, avoidance_events, skipped_m, recleaned_m, swept_fraction, swept_reachable_fraction
(against the area the 2 m clearance leaves reachable round the static buoys:
usv_bringup.obstacle_run.reachable_swept), mission_s, extra_time_s against the obstacle-free
run, sim_s, cpu_s, rtf = sim_s / wall s) and a summary line (all figures against the issue's
bars: completed, zero collisions, clearance >= 2 m, swept >= 0.98 judged on
swept_reachable_fraction, the plain swept_fraction printed beside it; ``failed`` names each
failing seed's missed bars), each with ``ref_loop_s``. ``--workers N`` runs the scenes (and
references) in N processes; the lines come out in seed order. A scan is not cast while no
obstacle is within the lidar's range (usv_bringup.obstacle_run): it would hold the mapped shore
only.

``--encounters N``: instead, N seeded one-lane encounter scenes (usv_bringup.obstacle_run.
encounter_scene: a buoy, a swimmer, a boat head-on, crossing or overtaking, a buoy by the
shore, or a mix), a cheap corpus of the cases that matter, one JSON line each and a summary.

Usage: nice scripts/run.sh python scripts/bench_obstacles.py [--scenarios 20] [--mission F]
           [--check-reference] [--workers 2]
       nice scripts/run.sh python scripts/bench_obstacles.py --encounters 72 [--first-seed 0]
       ... --only 1803 1809 (scenes, or encounters with --encounters 1: these seeds)
"""

from __future__ import annotations

import argparse
import functools
import json
import multiprocessing
import pathlib
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
for pkg in ("usv_common", "usv_planner", "usv_control", "usv_sim", "usv_bringup"):
    sys.path.insert(0, str(ROOT / pkg))
sys.path.insert(0, str(ROOT / "scripts"))

from benchref import ref_loop_s  # noqa: E402

from usv_bringup.obstacle_run import run_encounter, run_mission  # noqa: E402
from usv_common.water import read_water  # noqa: E402
from usv_planner.api import plan_mission_file  # noqa: E402
from usv_sim.obstacles import random_obstacles  # noqa: E402

MISSION = ROOT / "config" / "missions" / "paper_lake.geojson"


def _finite(value):
    """``value`` with every NaN/inf float (a run that never finished) as None: JSON has no NaN."""
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def emit(line: dict) -> None:
    """Print one JSON line (valid JSON: an unfinished run's figures are null)."""
    print(json.dumps(_finite(line), allow_nan=False), flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", type=int, default=20)
    ap.add_argument("--first-seed", type=int, default=None, help="1800 (scenes), 0 (encounters)")
    ap.add_argument("--mission", type=pathlib.Path, default=MISSION)
    ap.add_argument("--encounters", type=int, default=0, help="run N encounter scenes instead")
    ap.add_argument(
        "--only", type=int, nargs="+", default=None, help="these seeds instead of a range"
    )
    ap.add_argument("--workers", type=int, default=1, help="scenes run in parallel processes")
    ap.add_argument(
        "--check-reference",
        action="store_true",
        help="also run the obstacle-free mission with the lidar and avoidance on (must equal)",
    )
    args = ap.parse_args()
    if args.workers < 1:
        ap.error("--workers must be >= 1")
    ref = ref_loop_s()
    if args.encounters:
        first = args.first_seed or 0
        seeds = args.only or range(first, first + args.encounters)
        encounters(seeds, ref, args.workers)
        return
    first = 1800 if args.first_seed is None else args.first_seed
    jobs = [("reference", False)] + ([("reference", True)] if args.check_reference else [])
    jobs += [("scene", k) for k in args.only or range(first, first + args.scenarios)]
    lines, base = [], None
    for kind, line in _results(jobs, args.mission, args.workers):
        if kind == "reference":
            emit(line)
            if not line["lidar_and_avoidance"]:
                base = line
            else:
                # The same obstacle-free mission with the lidar and the avoidance layer running
                # (every scan cast: it sees the shore only): the machinery must change nothing.
                same = all(base[k] == line[k] for k in ("mission_s", "swept_fraction", "rmse_m"))
                emit({"bench": "obstacles_reference_equal", "equal": same})
            continue
        line["extra_time_s"] = _minus(line["mission_s"], base["mission_s"])
        line["ref_loop_s"] = ref
        lines.append(line)
        emit(line)
    if lines:
        emit(summary(lines))


#: The issue's bars, per scene. Swept is judged on ``swept_reachable_fraction`` (the lead's
#: ruling, session 10): the plain figure cannot reach 0.98 round a buoy by any layer that keeps
#: the clearance (scenes 1801, 1803, 1809); it is printed beside it.
SWEPT_BAR = 0.98
CLEARANCE_BAR = 2.0


def failures(line: dict) -> list[str]:
    """The bars a scene's ``line`` misses (empty: it meets them all)."""
    out = []
    if not line["completed"]:
        out.append("not completed")
    if line["collisions"]:
        out.append(f"{line['collisions']} collision(s)")
    if line["min_obstacle_clearance_m"] < CLEARANCE_BAR:
        out.append(f"clearance {line['min_obstacle_clearance_m']} m")
    if line["swept_reachable_fraction"] < SWEPT_BAR:
        out.append(f"reachable swept {line['swept_reachable_fraction']}")
    return out


def summary(lines: list[dict]) -> dict:
    """The summary line: every figure against the issue's bars, the verdict on the reachable
    swept fraction (``failed``: seed -> the bars it misses), the plain one beside it."""
    clear = [x["min_obstacle_clearance_m"] for x in lines]
    failed = {str(x["seed"]): failures(x) for x in lines if failures(x)}
    return {
        "bench": "obstacles_summary",
        "scenarios": len(lines),
        "seeds": [lines[0]["seed"], lines[-1]["seed"]],
        "meets_bars": not failed,
        "scenes_meeting_bars": len(lines) - len(failed),
        "failed": failed,
        "completed": sum(x["completed"] for x in lines),
        "collisions": sum(x["collisions"] for x in lines),
        "min_clearance_m": min(clear),
        "scenes_below_2m": sum(c < CLEARANCE_BAR for c in clear),
        "min_swept_reachable_fraction": min(x["swept_reachable_fraction"] for x in lines),
        "scenes_swept_reachable_below_098": sum(
            x["swept_reachable_fraction"] < SWEPT_BAR for x in lines
        ),
        "min_swept_fraction": min(x["swept_fraction"] for x in lines),
        "scenes_swept_below_098": sum(x["swept_fraction"] < SWEPT_BAR for x in lines),
        "extra_time_s_median": _median([x["extra_time_s"] for x in lines]),
        "ref_loop_s": ref_loop_s(),
    }


def _minus(a, b):
    return None if a is None or b is None else round(a - b, 1)


def _median(values):
    values = [v for v in values if v is not None]
    return float(np.median(values)) if values else None


def _results(jobs: list, mission: pathlib.Path, workers: int):
    """(kind, line) per job, in the jobs' order; with ``workers`` > 1 in that many processes."""
    yield from _in_workers(_job, [(kind, arg, str(mission)) for kind, arg in jobs], workers)


def _in_workers(fn, items, workers: int):
    """``fn`` of each of ``items`` in order; with ``workers`` > 1 in that many processes."""
    if workers == 1:
        yield from map(fn, items)
        return
    with multiprocessing.get_context("spawn").Pool(workers) as pool:
        yield from pool.imap(fn, items)


@functools.cache
def _mission(path: str):
    """(header, water, plan) of a mission file, once per process."""
    header, water = read_water(pathlib.Path(path))
    return header, water, plan_mission_file(pathlib.Path(path))


def _job(job: tuple) -> tuple:
    kind, arg, mission = job
    header, water, plan = _mission(mission)
    mission = pathlib.Path(mission)
    if kind == "reference":
        return kind, reference(plan, water, mission.name, arg)
    return kind, scene(plan, water, header, arg)


def scene(plan, water, header, seed: int) -> dict:
    """One seeded scene's line (without extra_time_s and ref_loop_s)."""
    count = int(np.random.default_rng(seed).integers(2, 11))
    obstacles = random_obstacles(count, water, header.home, seed)
    c0, w0 = time.process_time(), time.monotonic()
    r = run_mission(plan, water, obstacles, seed=seed)
    wall = time.monotonic() - w0
    kinds = {}
    for o in obstacles:
        kinds[o.kind] = kinds.get(o.kind, 0) + 1
    return {
        "bench": "obstacles",
        "seed": seed,
        "obstacles": kinds,
        "completed": r["completed"],
        "min_obstacle_clearance_m": round(r["min_obstacle_clearance_m"], 3),
        "collisions": r["collisions"],
        "closest_approach": r["closest_approach"],
        "avoidance_events": r["avoidance_events"],
        "skipped_m": round(r["skipped_m"], 1),
        "recleaned_m": round(r["recleaned_m"], 1),
        "reclean_error": r["reclean_error"] or None,
        "swept_fraction": round(r["swept_fraction"], 4),
        "swept_reachable_fraction": round(r["swept_reachable_fraction"], 4),
        "mission_s": _finite(round(r["mission_s"], 1)),
        "sim_s": round(r["sim_s"], 1),
        "cpu_s": round(time.process_time() - c0, 1),
        "rtf": round(r["sim_s"] / wall, 2),
    }


def reference(plan, water, name: str, lidar_always: bool) -> dict:
    """The obstacle-free mission's line (``lidar_always``: with the lidar and avoidance
    running, every scan cast)."""
    c0, w0 = time.process_time(), time.monotonic()
    r = run_mission(plan, water, [], seed=0, lidar_always=lidar_always)
    wall = time.monotonic() - w0
    return {
        "bench": "obstacles_reference",
        "mission": name,
        "lidar_and_avoidance": lidar_always,
        "completed": r["completed"],
        "mission_s": round(r["mission_s"], 2),
        "swept_fraction": round(r["swept_fraction"], 5),
        "rmse_m": round(r["rmse_m"], 5),
        "avoidance_events": r["avoidance_events"],
        "recleaned_m": r["recleaned_m"],
        "cpu_s": round(time.process_time() - c0, 1),
        "rtf": round(r["sim_s"] / wall, 2),
        "ref_loop_s": ref_loop_s(),
    }


def encounters(seeds, ref: float, workers: int = 1) -> None:
    """The encounter scenes ``seeds``: a line each and a summary."""
    lines = []
    for line in _in_workers(encounter, seeds, workers):
        line["ref_loop_s"] = ref
        lines.append(line)
        emit(line)
    ok = [
        x["completed"] and x["collisions"] == 0 and x["min_obstacle_clearance_m"] >= 2.0
        and x["in_water"] and x["rejoined"]
        for x in lines
    ]  # fmt: skip
    emit(
        {
            "bench": "obstacle_encounters_summary",
            "scenes": len(lines),
            "failed_seeds": [x["seed"] for x, good in zip(lines, ok, strict=True) if not good],
            "collisions": sum(x["collisions"] for x in lines),
            "min_clearance_m": min(x["min_obstacle_clearance_m"] for x in lines),
            "ref_loop_s": ref_loop_s(),
        }
    )


def encounter(seed: int) -> dict:
    """One encounter scene's line (without ref_loop_s)."""
    c0 = time.process_time()
    r = run_encounter(seed)
    return {
        "bench": "obstacle_encounter",
        "seed": seed,
        "kind": r["kind"],
        "completed": bool(r["completed"]),
        "min_obstacle_clearance_m": round(r["min_obstacle_clearance_m"], 3),
        "collisions": int(r["collisions"]),
        "in_water": r["in_water"],
        "rejoined": bool(abs(r["track"][-1, 1]) < 0.3),
        "avoidance_events": r["avoidance_events"],
        "closest_approach": r["closest_approach"],
        "mission_s": round(r["mission_s"], 1),
        "cpu_s": round(time.process_time() - c0, 1),
    }


if __name__ == "__main__":
    main()
