#!/usr/bin/env python3
"""Coverage-planner benchmark: one JSON line per scenario file in DIR, plus stress lines.

    scripts/run.sh python scripts/bench_planner.py config/missions

Per scenario: the planner's turns, lengths, cells, swept fraction and CPU seconds; the same for
baseline (a) (survey: whole piece at its best single angle) and (b) (boustrophedon cell
decomposition, per-cell best angle); and the tour heuristic's gap to the exact optimum on the
same cells (exact DP forced up to 16 cells); then the heuristic's gap on random instances of
10-16 cells; then "stress" lines: a region with 15 island holes
and one with 40 reflex vertices. Run once (2-core machine); it takes about a minute.

Turns compare like for like only at like coverage: every line reports each planner's swept
fraction, and the summary names the scenarios where the survey baseline sweeps less than the
0.99 target (on the paper lake 0.949: it leaves the crescents between line ends on sides
oblique to its lines and the bands beside the nets, which the planner's lane-end excursions
and lanes beside exposed edges sweep).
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
from usv_planner.tour import solve_exact, solve_heuristic

SWEPT_TARGET = 0.99  # the planner's swept-fraction target (issue 3)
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


def _tour_instance(rng: np.random.Generator, n: int):
    """Rectangular cells scattered over 400 m x 400 m, corners = rectangle corners."""
    centre = rng.uniform(0, 400, (n, 2))
    half = rng.uniform(3, 20, (n, 2))
    signs = np.array([(-1, -1), (1, -1), (-1, 1), (1, 1)])
    corners = centre[:, None, :] + signs[None] * half[:, None, :]
    lanes = rng.integers(1, 12, n)
    flip = np.array(
        [[(k ^ 2 ^ (1 if lanes[i] % 2 else 0)) % 4 for k in range(4)] for i in range(n)]
    )
    exits = corners[np.arange(n)[:, None], flip]
    cover = (2 * half[:, 0] * lanes)[:, None] + rng.uniform(0, 5, (n, 4))
    home = rng.uniform(0, 400, 2)
    start = np.linalg.norm(corners - home, axis=2) + cover
    step = (
        np.linalg.norm(exits[:, :, None, None] - corners[None, None], axis=-1) + cover[None, None]
    )
    for i in range(n):
        step[i, :, i, :] = np.inf
    return start, step, np.linalg.norm(exits - home, axis=2)


def tour_gap_lines() -> list[dict]:
    """The tour heuristic against the exact DP on random instances of 10-16 cells."""
    rng = np.random.default_rng(2024)
    out = []
    for n in (10, 12, 14, 16):
        gaps, t_exact, t_heur = [], 0.0, 0.0
        for _ in range(5):
            costs = _tour_instance(rng, n)
            t0 = time.process_time()
            exact = solve_exact(*costs)
            t1 = time.process_time()
            heur = solve_heuristic(*costs)
            t2 = time.process_time()
            gaps.append(heur.cost / exact.cost - 1.0)
            t_exact += t1 - t0
            t_heur += t2 - t1
        out.append(
            {
                "tour_gap_random": n,
                "instances": 5,
                "max_gap": round(max(gaps), 6),
                "mean_gap": round(float(np.mean(gaps)), 6),
                "exact_cpu_s": round(t_exact / 5, 4),
                "heuristic_cpu_s": round(t_heur / 5, 4),
            }
        )
    return out


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print("usage: bench_planner.py DIR", file=sys.stderr)
        return 2
    files = sorted(pathlib.Path(argv[0]).glob("*.geojson"))
    if not files:
        print(f"bench_planner: no *.geojson in {argv[0]}", file=sys.stderr)
        return 2
    totals = {"ours": 0, "survey": 0, "bcd": 0}
    all_hold, under = True, []  # under: scenarios where the survey sweeps < the 0.99 target
    for path in files:
        try:
            line = scenario_line(path)
        except MissionError as exc:
            print(json.dumps({"scenario": path.stem, "error": str(exc)}), flush=True)
            continue
        totals["ours"] += line["turns"]
        totals["survey"] += line["baseline_survey"]["turns"]
        totals["bcd"] += line["baseline_bcd"]["turns"]
        all_hold &= line["fewer_or_equal_turns"]
        if line["baseline_survey"]["swept_fraction"] < SWEPT_TARGET:
            under.append(path.stem)
        print(json.dumps(line), flush=True)
    summary = {
        "summary": "turn totals",
        **totals,
        "every_scenario_fewer_or_equal": all_hold,
        "survey_swept_below_target": under,
    }
    print(json.dumps(summary), flush=True)
    for line in tour_gap_lines():
        print(json.dumps(line), flush=True)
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
