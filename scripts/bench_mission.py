#!/usr/bin/env python3
"""Closed-loop missions, every node its own process over DDS: one JSON line per mission.

    scripts/run.sh python scripts/bench_mission.py [MISSION ...] [--rtf N] [--gains sim|experiment]
                                                   [--wind SPEED_MPS FROM_DEG]

Default mission: the bundled thesis lake. Keys: mission, completed, returned_home, rmse_m,
max_cte_m, swept_fraction, sim_time_s, wall_time_s, rtf (achieved), requested_rtf.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import sys
import tempfile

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
]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "missions", nargs="*", default=[str(ROOT / "config" / "missions" / "paper_lake.geojson")]
    )
    parser.add_argument("--rtf", type=float, default=20.0, help="pacing factor (as mission.sh)")
    parser.add_argument("--gains", default="default", help="default|sim|experiment")
    parser.add_argument("--wind", nargs=2, type=float)
    args = parser.parse_args()
    failures = 0
    for mission in args.missions:
        out = pathlib.Path(tempfile.mkdtemp(prefix="bench-mission-")) / "run"
        argv = [
            "--mission",
            mission,
            "--out",
            str(out),
            "--rtf",
            str(args.rtf),
            "--gains",
            args.gains,
            "--quiet",
        ]
        if args.wind:
            argv += ["--wind", *map(str, args.wind)]
        code = mission_runner.main(argv)
        summary_path = out / "summary.json"
        summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
        line = {
            "mission": pathlib.Path(mission).stem,
            **{k: summary.get(k) for k in KEYS},
            "requested_rtf": args.rtf,
            "gains": args.gains,
            "wind": args.wind,
            "run": str(out),
        }
        print(json.dumps(line), flush=True)
        failures += code != 0
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
