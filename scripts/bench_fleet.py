#!/usr/bin/env python3
"""Fleet bench: makespan, separation, swept area and real-time factor for N = 1, 2, 3 boats.

    nice scripts/run.sh python scripts/bench_fleet.py [--lakes A.geojson ...] [--boats 1 2 3]
                                                      [--plan-only] [--out DIR]
                                                      [--loop-ponds K] [--loop]
                                                      [--fail-boat K@T[:follower|thrusters]]
                                                      [--failure-corpus K | A B]
                                                      [--full-stack]

Per lake and N, one JSON line: the share's planned figures (``usv_planner.fleet``: makespan
of the share, with the schedule's start delays, its ratio to one boat, the planned tracks'
least distance) and, unless ``--plan-only``, the full stack's run (``scripts/mission.sh
--boats N``: makespan from the boats' end-of-path reports, least hull distance from ground
truth, separation violations, swept fraction of the fleet's tracks, rtf, cpu_ms_per_sim_s).
``ref_loop_s`` beside every line. Default lakes: the bundled lake (paper_lake) and
config/missions/08_big_lake.geojson (a full-stack run of the big lake takes ~8 h of sim time
for one boat: use ``--plan-only`` there on a shared machine).
``--loop-ponds K``: instead, the in-process closed loop (``usv_bringup.fleet_loop``: the same
share, schedule and give-way rule over simulated hulls, true state, no DDS) on K seeded ponds
(tests/support/fleet_lakes.py) for each N: least hull distance, violations, swept, makespan.
``--loop``: that in-process loop on ``--lakes`` (the big lake's 28,000 sim s in minutes).
``--fail-boat K@T``: in the in-process runs, boat K's follower dies at sim T s (``:thrusters``:
its thrusters instead); the lines add ``failures``, ``reassigned_cells`` and
``swept_fraction_clear`` (the swept share less the water round the dead hull no boat may enter).
``--gusty``: the in-process runs on the gusty lake day (config/sim_wind.yaml + sim_gusty.yaml;
on the ponds the wind from 37 x seed deg).
``--failure-corpus K`` (or ``A B``): the seeded failure corpus in process (``corpus_case``:
pond seed i, 2-4 boats, a killed follower or dead thrusters at a seeded time, the gusty day on
odd cases), one line per case with ``meets`` (noticed within 5 s, no healthy boat taken for
failed, the others home, no instant under 3 m, ``swept_fraction_clear`` >= 0.98) and why not,
then how many met it.
``--full-stack``: the full stack's runs only (no share figures first), default lake the
bundled one, N ascending (``ratio_to_one``: makespan over N = 1's); with ``--fail-boat K@T``
mission.sh kills boat K's follower at sim T s (``:thrusters``: the simulator gives its hull no
thrust from then on) and the coordinator re-shares its lanes (N = 1 runs without it).
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import subprocess
import sys
import tempfile
import time

from benchref import ref_loop_s  # scripts/ is sys.path[0]

ROOT = pathlib.Path(__file__).resolve().parents[1]
DEFAULT_LAKES = [
    ROOT / "config" / "missions" / "paper_lake.geojson",
    ROOT / "config" / "missions" / "08_big_lake.geojson",
]


def planned(lake: pathlib.Path, boats: list[int]) -> dict[int, dict]:
    from usv_planner import fleet
    from usv_planner.api import plan_mission_file

    t0 = time.process_time()
    plan = plan_mission_file(lake)
    plan_cpu = time.process_time() - t0
    out = {}
    for n in boats:
        t0 = time.process_time()
        share = fleet.share_plan(plan, fleet.home_points(plan, n))
        delays, gap, scheduled = fleet.start_delays(share)
        out[n] = {
            "planned_makespan_s": round(share.makespan_s, 1),
            "scheduled_makespan_s": round(scheduled, 1),
            "start_delays_s": delays,
            "planned_min_separation_m": round(gap, 3) if gap != float("inf") else None,
            "lanes": share.lanes,
            "exact": share.exact,
            "share_cpu_s": round(time.process_time() - t0, 3),
            "plan_cpu_s": round(plan_cpu, 2),
        }
    return out


def run_stack(
    lake: pathlib.Path, n: int, out: pathlib.Path, rtf: float | None, kill: str | None = None
) -> dict:
    cmd = [str(ROOT / "scripts" / "mission.sh"), "--mission", str(lake), "--out", str(out)]
    cmd += ["--boats", str(n), "--quiet"] + (["--rtf", str(rtf)] if rtf else [])
    cmd += ["--fail-boat", kill] if kill and n > 1 else []
    proc = subprocess.run(cmd, capture_output=True, text=True)
    try:
        s = json.loads((out / "summary.json").read_text())
    except (OSError, ValueError):
        return {"exit_code": proc.returncode, "error": proc.stdout[-500:] + proc.stderr[-500:]}
    fleet = s.get("fleet") or {}
    done = [b.get("finish_time_s") for b in s.get("boats", [])] if n > 1 else []
    return {
        "exit_code": proc.returncode,
        "completed": s.get("completed"),
        "makespan_s": fleet.get("makespan_s") if n > 1 else s.get("time_to_done_s"),
        "finish_time_s": done,
        "min_separation_m": fleet.get("min_separation_m"),
        "separation_violations": fleet.get("separation_violations", 0 if n == 1 else None),
        "reassigned_cells": fleet.get("reassigned_cells", 0),
        "reroutes": fleet.get("reroutes", 0),
        "revisits": fleet.get("revisits", 0),
        "swept_fraction_clear": fleet.get("swept_fraction_clear"),
        "unreachable_m2": fleet.get("unreachable_m2"),
        "failed_boats": fleet.get("failed_boats", []),
        "survivors_makespan_s": fleet.get("survivors_makespan_s"),
        "swept_fraction": s.get("swept_fraction"),
        "rmse_m": s.get("rmse_m"),
        "sim_time_s": s.get("sim_time_s"),
        "rtf": s.get("rtf"),
        "cpu_ms_per_sim_s": s.get("cpu_ms_per_sim_s"),
    }


def parse_failure(text: str) -> dict[int, tuple[float, str]]:
    """``K@T[:kind]`` -> {K: (T, kind)}; ValueError (one line) if it is bad."""
    from usv_bringup.fleet_run import parse_kill

    boat, t, kind = parse_kill(text, 4)
    return {int(boat.removeprefix("boat")): (t, kind)}


def gusty_day(wind_from_deg: float | None = None):
    """The gusty lake day of the stack (config/sim_wind.yaml, then sim_gusty.yaml) as the
    in-process hulls' EnvironmentConfig; ``wind_from_deg`` turns its wind."""
    import dataclasses

    import yaml

    from usv_sim.environment import EnvironmentConfig

    values: dict = {}
    for name in ("sim_wind.yaml", "sim_gusty.yaml"):
        doc = yaml.safe_load((ROOT / "config" / name).read_text())
        values.update(doc["simulator"]["ros__parameters"]["environment"])
    names = {f.name for f in dataclasses.fields(EnvironmentConfig)}
    env = {k: tuple(v) if isinstance(v, list) else v for k, v in values.items() if k in names}
    if wind_from_deg is not None:
        env["wind_from_deg"] = wind_from_deg
    return EnvironmentConfig(**env)


def loop_run(plan, n: int, seed: int, fail: dict, ref: float, weather=None, **labels) -> None:
    from usv_bringup.fleet_loop import run_fleet_loop

    fail = {k: v for k, v in fail.items() if k <= n and n >= 2}
    t0, w0 = time.process_time(), time.monotonic()
    r = run_fleet_loop(plan, n, seed=seed, fail=fail, environment=weather)
    r.pop("tracks")
    line = {"bench": "fleet_loop", **labels, **r}
    line["cpu_s"] = round(time.process_time() - t0, 1)
    line["rtf"] = round(r["sim_time_s"] / max(time.monotonic() - w0, 1e-9), 1)
    line["ref_loop_s"] = ref
    print(json.dumps(line, default=float), flush=True)


def loop_lakes(
    lakes: list[pathlib.Path], boats: list[int], fail: dict, ref: float, gusty: bool = False
) -> None:
    from usv_planner.api import plan_mission_file

    for lake in lakes:
        plan = plan_mission_file(lake)
        for n in boats:
            weather = gusty_day() if gusty else None
            loop_run(plan, n, 0, fail, ref, weather, lake=lake.stem, boats=n, gusty=gusty)


def loop_ponds(
    count: int, boats: list[int], ref: float, fail: dict | None = None, gusty: bool = False
) -> None:
    sys.path.insert(0, str(ROOT / "tests"))
    from support.fleet_lakes import pond
    from usv_planner.api import plan_mission_file

    tmp = pathlib.Path(tempfile.mkdtemp(prefix="bench-fleet-ponds-"))
    for seed in range(count):
        plan = plan_mission_file(pond(tmp / f"pond{seed}.geojson", seed))
        for n in [b for b in boats if b >= 2]:
            weather = gusty_day(float(37 * seed % 360)) if gusty else None
            loop_run(plan, n, seed, fail or {}, ref, weather, pond_seed=seed, gusty=gusty)


#: What a failure run must meet (issue 17): noticed within 5 s, the others home, no instant
#: under 3 m, >= 0.98 of the cleanable area swept (less what the 3 m rule makes unreachable
#: round the dead hull: ``swept_fraction_clear``).
NOTICE_S, SWEPT_LINE = 5.0, 0.98


def _late(after_s: float, line_s: float) -> bool:
    """Noticed after ``line_s`` ("within 5 s" meets it at 5 s): compared in whole ms, the
    sim's times rounded (5.0 s after is 4.99999999 or 5.00000001 s in floats)."""
    return round(after_s * 1000.0) > round(line_s * 1000.0)


def corpus_case(index: int, tmp: pathlib.Path) -> tuple:
    """Failure case ``index`` of the seeded corpus: (plan, boats, {K: (T, kind)}, weather,
    labels). Pond seed ``index``, 2-4 boats, a killed follower or dead thrusters of a boat
    with lanes at 10-70 % of its share after its start delay (while it sweeps), the gusty day
    on odd cases."""
    sys.path.insert(0, str(ROOT / "tests"))
    from support.fleet_lakes import pond
    from usv_bringup.fleet_health import FAILURES
    from usv_planner import fleet
    from usv_planner.api import plan_mission_file

    rng = __import__("numpy").random.default_rng(7919 + index)
    plan = plan_mission_file(pond(tmp / f"pond{index}.geojson", index))
    boats = int(rng.integers(2, 5))
    share = fleet.share_plan(plan, fleet.home_points(plan, boats))
    delays = fleet.start_delays(share)[0]
    working = [b for b in share.boats if b.lanes[1] > b.lanes[0]]
    lost = working[int(rng.integers(len(working)))]
    at = round(delays[lost.index] + float(rng.uniform(0.1, 0.7)) * lost.duration_s, 1)
    kind = FAILURES[int(rng.integers(len(FAILURES)))]
    gusty = bool(index % 2)
    weather = gusty_day(float(37 * index % 360)) if gusty else None
    labels = {"case": index, "pond_seed": index, "boats": boats, "gusty": gusty}
    return plan, boats, {lost.index + 1: (at, kind)}, weather, labels


def failure_corpus(cases: list[int], ref: float) -> None:
    """The seeded failure corpus in process: one line per case with ``meets`` (the line
    above) and why not; then one line: how many met it."""
    from usv_bringup.fleet_loop import run_fleet_loop

    tmp = pathlib.Path(tempfile.mkdtemp(prefix="bench-fleet-corpus-"))
    met, worst = [], []
    for i in cases:
        plan, boats, fail, weather, labels = corpus_case(i, tmp)
        ((k, (at, kind)),) = fail.items()
        t0 = time.process_time()
        r = run_fleet_loop(plan, boats, seed=i, fail=fail, environment=weather)
        r.pop("tracks")
        f = r["failures"].get(f"boat{k}", {})
        why = []
        if f.get("noticed_s") is None or _late(f["noticed_s"] - at, NOTICE_S):
            why.append("not noticed in 5 s")
        if set(r["failures"]) != {f"boat{k}"}:
            why.append(f"failed: {sorted(r['failures'])}")
        if not r["completed"]:
            why.append("not completed")
        if r["separation_violations"]:
            why.append(f"{r['separation_violations']} instants under 3 m")
        if r["swept_fraction_clear"] < SWEPT_LINE:
            why.append(f"swept {r['swept_fraction_clear']:.4f} of the cleanable")
        line = {"bench": "fleet_failure_corpus", **labels, "fail_boat": f"{k}@{at}:{kind}"}
        line |= {
            key: r[key]
            for key in (
                "completed",
                "makespan_s",
                "min_separation_m",
                "separation_violations",
                "swept_fraction",
                "swept_fraction_clear",
                "reassigned_lanes",
                "reroutes",
                "revisits",
                "sim_time_s",
            )
            if key in r
        }
        line["noticed_after_s"] = round(f["noticed_s"] - at, 2) if f.get("noticed_s") else None
        line |= {"meets": not why, "why": why, "cpu_s": round(time.process_time() - t0, 1)}
        print(json.dumps({**line, "ref_loop_s": ref}, default=float), flush=True)
        (met if not why else worst).append(i)
    print(
        json.dumps(
            {
                "bench": "fleet_failure_corpus",
                "cases": len(cases),
                "met": len(met),
                "not_met": worst,
                "ref_loop_s": ref,
            }
        ),
        flush=True,
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lakes", nargs="*", type=pathlib.Path, default=DEFAULT_LAKES)
    parser.add_argument("--boats", nargs="*", type=int, default=[1, 2, 3])
    parser.add_argument("--plan-only", action="store_true", help="the share's figures only")
    parser.add_argument("--rtf", type=float, help="pacing factor (default: mission.sh's)")
    parser.add_argument("--out", type=pathlib.Path, help="keep the runs here")
    parser.add_argument("--loop-ponds", type=int, help="in-process closed loop on K ponds")
    parser.add_argument("--loop", action="store_true", help="in-process closed loop on --lakes")
    parser.add_argument("--fail-boat", help="K@T[:follower|thrusters]: boat K fails at sim T s")
    parser.add_argument("--full-stack", action="store_true", help="the full stack's runs only")
    parser.add_argument(
        "--failure-corpus",
        type=int,
        nargs="+",
        metavar="K",
        help="in process, the seeded failure corpus: cases 0..K-1 (or A B: cases A..B-1)",
    )
    parser.add_argument(
        "--gusty",
        action="store_true",
        help="in-process runs on the gusty lake day (ponds: wind from 37 x seed deg)",
    )
    args = parser.parse_args()
    fail = {}
    try:
        if args.fail_boat is not None:
            fail = parse_failure(args.fail_boat)
            if not (args.loop or args.loop_ponds or args.full_stack):
                raise ValueError("--fail-boat: with --loop, --loop-ponds or --full-stack")
        if any(not 1 <= n <= 4 for n in args.boats):
            raise ValueError(f"--boats: each N must be 1-4, got {args.boats}")
    except ValueError as exc:
        print(f"bench_fleet: {exc}", file=sys.stderr)
        return 2
    ref = ref_loop_s()
    if args.failure_corpus:
        span = args.failure_corpus
        failure_corpus(list(range(*span)) if len(span) == 2 else list(range(span[0])), ref)
        return 0
    if args.loop_ponds:
        loop_ponds(args.loop_ponds, args.boats, ref, fail, args.gusty)
        return 0
    if args.loop:
        loop_lakes(args.lakes, args.boats, fail, ref, args.gusty)
        return 0
    out_root = args.out or pathlib.Path(tempfile.mkdtemp(prefix="bench-fleet-"))
    if args.full_stack:
        lakes = args.lakes if args.lakes != DEFAULT_LAKES else DEFAULT_LAKES[:1]
        kill = args.fail_boat
        for lake in lakes:
            one = None
            for n in sorted(args.boats):
                run = run_stack(lake, n, out_root / f"{lake.stem}_{n}", args.rtf, kill)
                line = {"bench": "fleet_stack", "lake": lake.stem, "boats": n, **run}
                one = run.get("makespan_s") if n == 1 else one
                if one and run.get("makespan_s"):
                    line["ratio_to_one"] = round(run["makespan_s"] / one, 3)
                print(json.dumps({**line, "fail_boat": kill, "ref_loop_s": ref}), flush=True)
        print(json.dumps({"runs": str(out_root), "ref_loop_s": ref_loop_s()}), flush=True)
        return 0
    for lake in args.lakes:
        plans = planned(lake, args.boats)
        one = plans[min(args.boats)]["planned_makespan_s"]
        for n in args.boats:
            line = {"lake": lake.stem, "boats": n, **plans[n]}
            line["planned_ratio_to_one"] = round(plans[n]["scheduled_makespan_s"] / one, 3)
            if not args.plan_only:
                line["run"] = run_stack(lake, n, out_root / f"{lake.stem}_{n}", args.rtf)
            line["ref_loop_s"] = ref
            print(json.dumps(line), flush=True)
    print(json.dumps({"runs": str(out_root), "ref_loop_s": ref_loop_s()}), flush=True)
    return 0


if __name__ == "__main__":
    os.environ.setdefault("USV_ROOT", str(ROOT))
    sys.exit(main())
