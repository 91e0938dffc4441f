#!/usr/bin/env python3
"""Coverage-planner benchmark: one JSON line per scenario file in DIR, plus stress lines.

    scripts/run.sh python scripts/bench_planner.py config/missions

Per scenario: the planner's turns, lengths, cells, swept fraction and CPU seconds; the same for
baseline (a) (survey: whole piece at its best single angle) and (b) (boustrophedon cell
decomposition, per-cell best angle); and the tour heuristic's gap to the exact optimum on the
same cells (exact DP forced up to 16 cells). Then "stress" lines: a region with 15 island holes
and one with 40 reflex vertices. Run once (2-core machine); it takes about a minute.
"""

from __future__ import annotations

import json
import math
import pathlib
import sys
import tempfile
import time

import numpy as np
from usv_common.geodesy import LocalFrame
from usv_planner.api import plan_mission
from usv_planner.baselines import bcd_plan, survey_plan
from usv_planner.mission import MissionError, load_mission

KEYS = (
    "turns",
    "length_m",
    "lane_length_m",
    "transit_length_m",
    "cells",
    "swept_fraction",
    "cpu_s",
)


def _pick(stats: dict) -> dict:
    return {k: round(stats[k], 4) if isinstance(stats[k], float) else stats[k] for k in KEYS}


def scenario_line(path: pathlib.Path) -> dict:
    mission = load_mission(path)
    plan = plan_mission(mission)
    line = {"scenario": path.stem, **_pick(plan.stats), "tour_exact": plan.stats["tour_exact"]}
    heur = plan_mission(mission, exact_max_cells=0)
    if plan.stats["cells"] <= 16:
        exact = plan if plan.stats["tour_exact"] else plan_mission(mission, exact_max_cells=16)
        line["tour_gap"] = round(heur.stats["tour_cost_m"] / exact.stats["tour_cost_m"] - 1.0, 6)
    line["baseline_survey"] = _pick(survey_plan(mission))
    line["baseline_bcd"] = _pick(bcd_plan(mission).stats)
    line["fewer_or_equal_turns"] = line["turns"] <= min(
        line["baseline_survey"]["turns"], line["baseline_bcd"]["turns"]
    )
    return line


def _ring(frame: LocalFrame, xy) -> list:
    xy = np.asarray(xy, float)
    lat, lon = frame.to_geodetic(xy[:, 0], xy[:, 1])
    pts = [[float(a), float(b)] for a, b in zip(lon, lat, strict=True)]
    return pts + [pts[0]]


def _stress_file(kind: str, directory: str) -> pathlib.Path:
    frame = LocalFrame(45.0, 7.0)
    shore = [(-300, -200), (300, -200), (300, 200), (-300, 200)]
    holes = []
    if kind == "15_holes":
        target = [(-250, -150), (250, -150), (250, 150), (-250, 150)]
        for i in range(5):
            for j in range(3):
                cx, cy = -200 + 100 * i, -100 + 100 * j
                holes.append(
                    [(cx - 12, cy - 9), (cx - 12, cy + 9), (cx + 12, cy + 9), (cx + 12, cy - 9)]
                )
    else:  # a 40-point star: 40 reflex vertices
        t = np.arange(80) * math.pi / 40
        r = np.where(np.arange(80) % 2 == 0, 150.0, 110.0)
        target = list(zip(r * np.cos(t), r * np.sin(t), strict=True))
    feats = [
        {
            "type": "Feature",
            "properties": {"role": "shoreline"},
            "geometry": {
                "type": "Polygon",
                "coordinates": [_ring(frame, shore)] + [_ring(frame, h) for h in holes],
            },
        },
        {
            "type": "Feature",
            "properties": {"role": "target", "name": kind},
            "geometry": {
                "type": "Polygon",
                "coordinates": [_ring(frame, target)] + [_ring(frame, h) for h in holes],
            },
        },
    ]
    home = _ring(frame, [(0, -190)])[0]
    doc = {
        "type": "FeatureCollection",
        "usv": {
            "name": kind,
            "datum": {"lat": 45.0, "lon": 7.0},
            "lane_spacing_m": 4.0,
            "home": home,
        },
        "features": feats,
    }
    path = pathlib.Path(directory) / f"stress_{kind}.geojson"
    path.write_text(json.dumps(doc))
    return path


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print("usage: bench_planner.py DIR", file=sys.stderr)
        return 2
    files = sorted(pathlib.Path(argv[0]).glob("*.geojson"))
    if not files:
        print(f"bench_planner: no *.geojson in {argv[0]}", file=sys.stderr)
        return 2
    totals = {"ours": 0, "survey": 0, "bcd": 0}
    for path in files:
        try:
            line = scenario_line(path)
        except MissionError as exc:
            print(json.dumps({"scenario": path.stem, "error": str(exc)}), flush=True)
            continue
        totals["ours"] += line["turns"]
        totals["survey"] += line["baseline_survey"]["turns"]
        totals["bcd"] += line["baseline_bcd"]["turns"]
        print(json.dumps(line), flush=True)
    print(json.dumps({"summary": "turn totals", **totals}), flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        for kind in ("15_holes", "star_40_reflex"):
            t0 = time.process_time()
            plan = plan_mission(load_mission(_stress_file(kind, tmp)))
            print(
                json.dumps(
                    {
                        "stress": kind,
                        **_pick(plan.stats),
                        "total_cpu_s": round(time.process_time() - t0, 3),
                    }
                ),
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
