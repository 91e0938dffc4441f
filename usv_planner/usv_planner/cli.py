"""Command-line planner: ``plan MISSION.geojson --out DIR [--lane-spacing M]``.

Writes DIR/plan.geojson (WGS84: the whole path as one LineString with ``properties.role =
"path"``, the cells as Polygons with their sweep angles, home as a Point), DIR/plan.json (the
plan statistics, with the energy estimate ``energy_wh`` and ``duration_s``; ``--wind-speed`` /
``--wind-direction`` give it the wind) and DIR/plan.png (the figure). Exit code 0 on success,
2 on a bad mission or request (one-line error on stderr), 1 if the outputs cannot be written.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

import numpy as np

from usv_common.energy import DEFAULT_RESERVE, Weather, check_capacity, check_reserve
from usv_common.mission_header import read_header
from usv_planner.api import Plan, PlanningError, plan_mission_file
from usv_planner.energy import targets_beyond_reach
from usv_planner.mission import MissionError
from usv_planner.sorties import Budget, SortieError, planner_for_plan


def _lonlat(plan: Plan, xy: np.ndarray) -> list[list[float]]:
    lat, lon = plan.mission.frame.to_geodetic(xy[:, 0], xy[:, 1])
    return [[round(float(a), 9), round(float(b), 9)] for a, b in zip(lon, lat, strict=True)]


def plan_geojson(plan: Plan) -> dict:
    """The plan as a GeoJSON FeatureCollection in WGS84 ([lon, lat], degrees)."""
    features = [
        {
            "type": "Feature",
            "properties": {
                "role": "path",
                "length_m": plan.stats["length_m"],
                "turns": plan.stats["turns"],
                "segments": [
                    {"kind": s.kind, "cell": s.cell_id, "start": s.start, "end": s.end}
                    for s in plan.segments
                ],
            },
            "geometry": {"type": "LineString", "coordinates": _lonlat(plan, plan.path)},
        }
    ]
    for cell in plan.cells:
        ring = np.asarray(cell.polygon.exterior.coords)
        features.append(
            {
                "type": "Feature",
                "properties": {
                    "role": "cell",
                    "id": cell.id,
                    "region_id": cell.region_id,
                    "sweep_angle_rad": cell.sweep_angle,
                    "sweep_angle_deg": math.degrees(cell.sweep_angle),
                    "altitude_m": cell.altitude,
                    "lane_count": cell.lane_count,
                    "visit_order": cell.visit_order,
                },
                "geometry": {"type": "Polygon", "coordinates": [_lonlat(plan, ring)]},
            }
        )
    features.append(
        {
            "type": "Feature",
            "properties": {"role": "home"},
            "geometry": {"type": "Point", "coordinates": _lonlat(plan, plan.mission.home[None])[0]},
        }
    )
    return {
        "type": "FeatureCollection",
        "usv_plan": {
            "mission": plan.mission.name,
            "datum": {"lat": plan.mission.frame.datum_lat, "lon": plan.mission.frame.datum_lon},
            "lane_spacing_m": plan.lane_spacing,
        },
        "features": features,
    }


def plan_stats(plan: Plan) -> dict:
    """plan.json: the statistics plus the mission name."""
    return {"mission": plan.mission.name, **plan.stats}


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return value


def _non_negative(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text}")
    return value


def _finite(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text}")
    return value


def _capacity(text: str) -> float:
    """--battery-wh: a finite number > 0 (Wh), else ValueError with one line."""
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"--battery-wh must be a number of Wh, got {text!r}") from None
    return check_capacity(value)


def _reserve(text: str) -> float:
    """--reserve in % -> a fraction in [0, 0.9], else ValueError with one line."""
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"--reserve must be a number (%), got {text!r}") from None
    return check_reserve(value / 100.0)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="plan.sh", description="Plan a minimum-turn coverage path for a mission file."
    )
    parser.add_argument("mission", help="mission GeoJSON (config/missions/README.md)")
    parser.add_argument("--out", required=True, help="output directory (created if needed)")
    parser.add_argument(
        "--lane-spacing", type=_positive, default=None, help="m; default: the file's"
    )
    parser.add_argument(
        "--safety-distance",
        type=_non_negative,
        default=None,
        help="m the boat's centre keeps from land, islands, dead zones (default 1.0)",
    )
    parser.add_argument(
        "--wind-speed", type=_non_negative, default=0.0, help="m/s the energy estimate assumes"
    )
    parser.add_argument(
        "--wind-direction",
        type=_finite,
        default=0.0,
        help="rad the wind blows TOWARD, from +x (east) CCW (default 0)",
    )
    parser.add_argument(
        "--battery-wh",
        default=None,
        metavar="WH",
        help="battery capacity, Wh (default: the file's usv.battery_wh): names targets no "
        "sortie can reach; plan.json sorties_needed and the sorties (usv_planner.sorties)",
    )
    parser.add_argument(
        "--reserve",
        default=None,
        metavar="PERCENT",
        help="%% of the battery each sortie brings home "
        f"(0-90, default {DEFAULT_RESERVE * 100:g} %%)",
    )
    parser.add_argument("--no-png", action="store_true", help="skip plan.png")
    args = parser.parse_args(argv)
    try:  # checked here, not by argparse: one line, no usage block (issue 19)
        battery_wh = None if args.battery_wh is None else _capacity(args.battery_wh)
        reserve = DEFAULT_RESERVE if args.reserve is None else _reserve(args.reserve)
    except ValueError as exc:
        print(f"plan: error: {exc}", file=sys.stderr)
        return 2
    weather = Weather(args.wind_speed, args.wind_direction)
    try:
        plan = plan_mission_file(
            args.mission, args.lane_spacing, None, args.safety_distance, weather=weather
        )
    except (MissionError, PlanningError) as exc:
        print(f"plan: error: {exc}", file=sys.stderr)
        return 2
    if battery_wh is None:  # the mission file's usv.battery_wh, if it gives one
        battery_wh = read_header(args.mission).battery_wh
    if battery_wh is not None:
        far = targets_beyond_reach(plan, battery_wh, reserve)
        if far:
            name, distance, half = far[0]
            more = f" (and {len(far) - 1} more)" if len(far) > 1 else ""
            print(
                f"plan: error: target '{name}' is {distance:.0f} m from home, beyond half the "
                f"range of {battery_wh:g} Wh less a {reserve * 100:g} % reserve ({half:.0f} m)"
                f": it cannot be cleaned even in sorties{more}",
                file=sys.stderr,
            )
            return 2
        try:
            split = planner_for_plan(plan, Budget(battery_wh, reserve), weather).split(plan.path)
        except SortieError as exc:
            print(f"plan: error: {exc}", file=sys.stderr)
            return 2
        plan.stats["battery_wh"] = battery_wh
        plan.stats["reserve"] = reserve
        plan.stats["sorties_needed"] = len(split)
        plan.stats["sorties"] = [
            {
                "clean_from_m": round(p.clean_from, 1),
                "clean_to_m": round(p.clean_to, 1),
                "length_m": round(p.length, 1),
                "energy_wh": round(p.energy_wh, 3),
                "duration_s": round(p.duration_s, 1),
            }
            for p in split
        ]
    try:
        os.makedirs(args.out, exist_ok=True)
        with open(os.path.join(args.out, "plan.geojson"), "w") as fh:
            json.dump(plan_geojson(plan), fh)
        with open(os.path.join(args.out, "plan.json"), "w") as fh:
            json.dump(plan_stats(plan), fh, indent=1)
        if not args.no_png:
            from usv_planner.plot import plot_plan

            plot_plan(plan, os.path.join(args.out, "plan.png"))
    except OSError as exc:
        print(f"plan: error: cannot write to {args.out}: {exc.strerror or exc}", file=sys.stderr)
        return 1
    st = plan.stats
    print(
        f"{plan.mission.name}: {st['cells']} cells, {st['turns']} turns, "
        f"{st['length_m']:.1f} m (lanes {st['lane_length_m']:.1f} m, transit "
        f"{st['transit_length_m']:.1f} m), swept {st['swept_fraction']:.4f}, "
        f"{st['energy_wh']:.1f} Wh in {st['duration_s'] / 60:.1f} min, "
        f"{st['cpu_s']:.3f} s CPU -> {args.out}"
    )
    for name in plan.unreachable_targets:
        print(
            f"warning: target '{name}': nothing cleanable can be reached from home "
            "(listed in unreachable_targets)",
            file=sys.stderr,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
