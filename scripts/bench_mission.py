#!/usr/bin/env python3
"""Closed-loop missions as scripts/mission.sh runs them: one JSON line per mission.

    scripts/run.sh python scripts/bench_mission.py [MISSION ...] [--rtf N]
                                                   [--gains default|sim|experiment]
                                                   [--wind SPEED_MPS FROM_DEG]
                                                   [--processes one|per-node]

Default mission: the bundled thesis lake (what scripts/mission.sh runs). Keys: mission,
completed, returned_home, rmse_m, max_cte_m, swept_fraction, sim_time_s, wall_time_s, rtf
(achieved), requested_rtf, and the cost of the run:

  cpu_ms_per_sim_s   CPU (user + system) of every process of the run, the mission runner's
                     monitor included, per simulated second, ms (from each child's rusage)
  cpu_s              CPU seconds per process
  ref_loop_s         machine reference: best of 3 timings of
                     ``s = 0; for i in range(10_000_000): s += i``, taken before the mission;
                     ref_loop_end_s the same after it (the load may change during a run)

Figures of two runs compare only next to their ref_loop_s. Run it with ``nice`` on a shared
machine: CPU per sim second is robust to load, rtf is not.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import sys
import tempfile

from benchref import ref_loop_s  # scripts/ is sys.path[0]

from usv_bringup import mission_runner

ROOT = pathlib.Path(os.environ.get("USV_ROOT", pathlib.Path(__file__).resolve().parents[1]))
KEYS = [
    "completed",
    "returned_home",
    "rmse_m",
    "max_cte_m",
    "swept_fraction",
    "sim_time_s",
    "wall_time_s",
    "rtf",
    "cpu_ms_per_sim_s",
    "cpu_s",
]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "missions", nargs="*", default=[str(ROOT / "config" / "missions" / "paper_lake.geojson")]
    )
    parser.add_argument("--rtf", type=float, help="pacing factor (default: mission.sh's)")
    parser.add_argument("--gains", default="default", help="default|sim|experiment")
    parser.add_argument("--wind", nargs=2, type=float)
    parser.add_argument(
        "--timeout", type=float, default=0.0, help="wall-clock limit, s (as mission.sh)"
    )
    parser.add_argument(
        "--processes",
        choices=(mission_runner.ONE_PROCESS, mission_runner.PER_NODE),
        default=mission_runner.ONE_PROCESS,
        help="the stack in one process (mission.sh's default) or one process per node",
    )
    args = parser.parse_args()
    failures = 0
    for mission in args.missions:
        out = pathlib.Path(tempfile.mkdtemp(prefix="bench-mission-")) / "run"
        argv = [
            "--mission",
            mission,
            "--out",
            str(out),
            "--gains",
            args.gains,
            "--processes",
            args.processes,
            "--timeout",
            str(args.timeout),
            "--quiet",
        ]
        if args.rtf is not None:
            argv += ["--rtf", str(args.rtf)]
        if args.wind:
            argv += ["--wind", *map(str, args.wind)]
        ref = ref_loop_s()
        code = mission_runner.main(argv)
        ref_end = ref_loop_s()
        summary_path = out / "summary.json"
        summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
        line = {
            "mission": pathlib.Path(mission).stem,
            **{k: summary.get(k) for k in KEYS},
            "ref_loop_s": ref,
            "ref_loop_end_s": ref_end,
            "requested_rtf": summary.get("requested_rtf", args.rtf),
            "processes": args.processes,
            "gains": args.gains,
            "wind": args.wind,
            "run": str(out),
        }
        print(json.dumps(line), flush=True)
        failures += code != 0
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
