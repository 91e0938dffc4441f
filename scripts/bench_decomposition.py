#!/usr/bin/env python3
"""Benchmark of the planner geometry: decompose_region on synthetic and mission regions.

Prints one JSON line per case: vertices, reflex vertices (holes' convex corners included), holes,
convex pieces (Keil), cells after MSA merging, simple faces after the hole reduction, whether
every face got the exact programme, and the CPU seconds of decompose_region. Each case runs
once (the machine is shared). Run inside the environment:

    scripts/run.sh python scripts/bench_decomposition.py [--missions config/missions]
"""

from __future__ import annotations

import argparse
import glob
import json
import math
import os
import sys
import time

import numpy as np
from shapely.geometry import LineString, Point, Polygon, box

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path[:0] = [os.path.join(ROOT, "usv_planner"), os.path.join(ROOT, "usv_common")]

from benchref import ref_loop_s  # noqa: E402

from usv_planner.decomposition import (  # noqa: E402
    clean_polygon,
    decompose_region_detailed,
    reflex_mask,
)
from usv_planner.sweep import exterior_xy  # noqa: E402


def star(spikes: int, inner: float = 40.0, outer: float = 100.0, seed: int | None = None):
    """Star with ``spikes`` reflex vertices (radii jittered when a seed is given), metres."""
    t = np.linspace(0.0, 2 * math.pi, 2 * spikes + 1)[:-1]
    r = np.where(np.arange(2 * spikes) % 2 == 0, outer, inner)
    if seed is not None:
        r = r * np.random.default_rng(seed).uniform(0.8, 1.2, len(r))
    return Polygon(np.c_[r * np.cos(t), r * np.sin(t)])


def comb(teeth: int, width: float = 10.0, gap: float = 20.0, height: float = 60.0):
    """Comb with ``teeth`` teeth on a common base (2 (teeth - 1) reflex vertices, collinear)."""
    pts = [(0.0, 0.0), (teeth * width + (teeth - 1) * gap, 0.0)]
    x = pts[1][0]
    for k in range(teeth):
        pts += [(x, height), (x - width, height)]
        x -= width
        if k < teeth - 1:
            pts += [(x, 10.0), (x - gap, 10.0)]
            x -= gap
    return Polygon(pts)


def holey(nx: int, ny: int, spacing: float = 30.0, radius: float = 6.0, quad_segs: int = 2):
    """Rectangle with a grid of nx x ny polygonal islands (4 quad_segs-sided per quarter)."""
    holes = [
        Point(spacing * (i + 0.5), spacing * (j + 0.5))
        .buffer(radius, quad_segs=quad_segs)
        .exterior.coords[::-1]
        for i in range(nx)
        for j in range(ny)
    ]
    return Polygon(box(0, 0, spacing * nx, spacing * ny).exterior.coords, holes)


def meander(bends: int, amplitude: float = 40.0, wavelength: float = 60.0, width: float = 20.0):
    """A winding channel (like a reservoir arm): a zig-zag centreline buffered with mitres."""
    xs = np.linspace(0.0, bends * wavelength / 2, bends + 1)
    ys = np.where(np.arange(bends + 1) % 2 == 0, 0.0, amplitude)
    return LineString(np.c_[xs, ys]).buffer(width / 2, join_style="mitre", cap_style="flat")


def measure(name: str, region: Polygon, lane_spacing: float) -> dict:
    clean = clean_polygon(region)
    rings = [exterior_xy(clean)] + [np.asarray(r.coords)[:-1] for r in clean.interiors]
    start = time.process_time()
    result = decompose_region_detailed(region, lane_spacing)
    seconds = time.process_time() - start
    return {
        "case": name,
        "vertices": int(sum(len(r) for r in rings)),
        "reflex": int(sum(reflex_mask(r).sum() for r in rings)),
        "holes": len(clean.interiors),
        "pieces": result.pieces,
        "cells": len(result.cells),
        "faces": result.faces,
        "exact": result.exact,
        "lane_spacing_m": lane_spacing,
        "seconds": round(seconds, 4),
    }


def mission_cases(folder: str):
    from usv_planner.mission import load_mission

    for path in sorted(glob.glob(os.path.join(folder, "*.geojson"))):
        mission = load_mission(path)
        parts = getattr(mission.cleanable, "geoms", [mission.cleanable])
        for k, part in enumerate(p for p in parts if p.area > 0):
            stem = os.path.splitext(os.path.basename(path))[0]
            yield f"{stem}#{k}", part, mission.lane_spacing


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--missions",
        default=os.path.join(ROOT, "config", "missions"),
        help="folder of *.geojson missions whose cleanable parts are decomposed too",
    )
    args = ap.parse_args()
    cases = [
        ("star_10_reflex", star(10), 2.0),
        ("star_20_reflex", star(20), 2.0),
        ("star_40_reflex", star(40), 2.0),
        ("star_40_reflex_jittered", star(40, seed=1), 2.0),
        ("comb_10_teeth", comb(10), 2.0),
        ("comb_21_teeth_40_reflex", comb(21), 2.0),
        ("meander_20_bends", meander(20), 4.0),
        ("holes_1", holey(1, 1), 2.0),
        ("holes_5", holey(5, 1), 2.0),
        ("holes_15", holey(5, 3), 2.0),
        ("holes_15_round", holey(5, 3, quad_segs=4), 2.0),
    ]
    ref = {"ref_loop_s": ref_loop_s()}
    for name, region, w in cases:
        print(json.dumps(measure(name, region, w) | ref), flush=True)
    if os.path.isdir(args.missions):
        for name, region, w in mission_cases(args.missions):
            print(json.dumps(measure(name, region, w) | ref), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
