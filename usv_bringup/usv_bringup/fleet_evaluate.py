"""Evaluation of a fleet's recorded run: per boat and for the whole fleet, from ground truth.

``evaluate_fleet(bag, out, mission, boats, homes)`` reads each boat's topics (``/boatK/...``,
``evaluate.read_run``) and returns the fleet's figures under the single boat's keys
(``rmse_m``, ``max_cte_m``, ``swept_fraction``, ``distance_m``, ...) plus ``boats`` (per boat
``completed``, ``returned_home``, ``rmse_m``, ``distance_m``, ``cells``, ``finish_time_s``) and
``fleet`` (``makespan_s``, ``swept_fraction``, ``min_separation_m``, ``separation_violations``,
``reassigned_cells``). ``min_separation`` compares the hulls' true positions at the same
instants (one world, one clock: the simulator stamps every hull on one grid).
``plan_vs_track.png``: every boat's plan and track in its own colour over the lake.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np

from usv_bringup.evaluate import TRACK_MIN_DT, _draw_lake, read_run, thin_by_time, track_distance

SEPARATION_M = 3.0  # boats' hull centres never closer than this
HOME_TOLERANCE_M = 0.5


def min_separation(tracks: dict[str, np.ndarray], stamp_ms: int = 1) -> tuple[float, float, str]:
    """Least distance between two boats at one instant: (m, sim s, 'boatA-boatB').

    ``tracks``: boat -> (n, 3) [t, x, y]; instants are matched on stamps rounded to
    ``stamp_ms``. inf with fewer than two boats or no common instant."""
    best = (math.inf, math.nan, "")
    for (a, ta), (b, tb) in itertools.combinations(tracks.items(), 2):
        if not len(ta) or not len(tb):
            continue
        ka = np.round(ta[:, 0] * 1000.0 / stamp_ms).astype(np.int64)
        kb = np.round(tb[:, 0] * 1000.0 / stamp_ms).astype(np.int64)
        _, ia, ib = np.intersect1d(ka, kb, assume_unique=False, return_indices=True)
        if not len(ia):
            continue
        d = np.hypot(*(ta[ia, 1:3] - tb[ib, 1:3]).T)
        i = int(np.argmin(d))
        if d[i] < best[0]:
            best = (float(d[i]), float(ta[ia[i], 0]), f"{a}-{b}")
    return best


def separation_violations(tracks: dict[str, np.ndarray], limit: float = SEPARATION_M) -> int:
    """Instants (of any pair) at which two hulls were closer than ``limit``."""
    count = 0
    for ta, tb in itertools.combinations(tracks.values(), 2):
        if not len(ta) or not len(tb):
            continue
        _, ia, ib = np.intersect1d(
            np.round(ta[:, 0] * 1000).astype(np.int64),
            np.round(tb[:, 0] * 1000).astype(np.int64),
            return_indices=True,
        )
        count += int(np.sum(np.hypot(*(ta[ia, 1:3] - tb[ib, 1:3]).T) < limit))
    return count


def unreachable_round(mission, hulls: list[np.ndarray], homes=(), keep: float = SEPARATION_M):
    """What the separation rule takes out of the cleanable area once boats have failed: the
    reachable area (``usv_planner.api.reachable_area``) less the same area computed with a
    disc of ``keep`` m round each failed hull (``hulls``: where each lies at the end, m map)
    as one more obstacle for the boats' centres. That is the water within ``keep`` less half
    a lane of a hull, and the water the disc cuts off from every boat's home (``homes``, with
    the mission's; the hull between a shore and the lanes' ends). A shapely geometry (empty
    with no hulls); ``fleet_swept_fraction(..., blocked=)`` leaves it out of the area."""
    import shapely
    from shapely.geometry import Point, Polygon

    from usv_planner.api import SWEPT_QUAD_SEGS, reachable_area
    from usv_planner.sweep_cells import polygons_of

    w, s = mission.lane_spacing, mission.safety_distance
    region = reachable_area(mission, w)
    hulls = [np.asarray(h, float).reshape(2) for h in hulls if np.all(np.isfinite(h))]
    if not hulls or region.is_empty:
        return Polygon()
    discs = shapely.union_all([Point(h).buffer(keep, quad_segs=SWEPT_QUAD_SEGS) for h in hulls])
    eroded = polygons_of(mission.cleanable.buffer(-s, quad_segs=SWEPT_QUAD_SEGS).difference(discs))
    space = polygons_of(mission.free_water.buffer(-s, quad_segs=SWEPT_QUAD_SEGS).difference(discs))
    starts = [Point(h) for h in [mission.home, *homes]]
    reached = [c.buffer(1e-6) for c in space if any(c.distance(p) <= s + keep for p in starts)]
    kept = [p for p in eroded if any(c.covers(p.representative_point()) for c in reached)]
    if not kept:
        return region
    grown = shapely.union_all(kept).buffer(0.5 * w, quad_segs=SWEPT_QUAD_SEGS)
    return region.difference(grown.intersection(mission.cleanable))


def fleet_swept_fraction(mission, tracks: list[np.ndarray], blocked=None) -> float:
    """Share of the reachable cleanable area that the union of the boats' tracks sweeps;
    ``blocked`` (a shapely geometry, or None): water left out of that area (what the others
    cannot sweep round a failed hull without coming within 3 m of it)."""
    import shapely

    from usv_planner.api import overlap_area, reachable_area, swept_area

    w = mission.lane_spacing
    region = reachable_area(mission, w)
    if blocked is not None and not blocked.is_empty:
        region = region.difference(blocked)
    if region.is_empty or region.area <= 0.0:
        return 1.0
    # In chunks (``swept_area``): one buffer of a whole track with long holds (a boat home
    # early waits there for the last; the big lake's 15,000 s at 20 Hz) runs superlinearly.
    parts = [
        swept_area(xy, 0.5 * w)
        for xy in (a[np.all(np.isfinite(a), axis=1)] for a in tracks)
        if len(xy)
    ]
    if not parts:
        return 0.0
    return float(min(1.0, overlap_area(shapely.union_all(parts), region) / region.area))


def _cross_track(run, t: np.ndarray, xy: np.ndarray, cross_track) -> np.ndarray:
    """Cross-track error (m) of each sample from the plan in force at its time: a boat's first
    share until the coordinator sent it another (a re-share, a way round a failed hull)."""
    plans = run.plans or [(-math.inf, run.plan_xy)]
    starts = np.array([-math.inf] + [s for s, _ in plans[1:]])
    which = np.searchsorted(starts, t, side="right") - 1
    cte = np.empty(len(t))
    for k, (_, plan) in enumerate(plans):
        sel = which == k
        if sel.any():
            cte[sel] = cross_track(plan, xy[sel])
    return cte


def _boat_figures(run, home, cells: int) -> tuple[dict, np.ndarray, np.ndarray]:
    from usv_control.path import polyline_cross_track
    from usv_msgs.msg import FollowerStatus

    samples = sorted(run.track["ground_truth"])
    arr = np.asarray(samples, float).reshape(-1, 3)
    t, xy = arr[:, 0], arr[:, 1:3]
    done_t = next((s[0] for s in run.status if s[2]), None)
    following = [s[0] for s in run.status if s[1] == FollowerStatus.STATE_FOLLOWING]
    cte = np.empty(0)
    if run.plan_xy is not None and len(t) and following:
        t1 = done_t if done_t is not None else max(following)  # a failed boat: till it failed
        sel = np.flatnonzero((t >= min(following)) & (t <= t1))
        sel = sel[thin_by_time(t[sel], TRACK_MIN_DT)] if len(sel) else sel
        if len(sel):
            cte = _cross_track(run, t[sel], xy[sel], polyline_cross_track)
    final = xy[-1] if len(xy) else np.array([math.nan, math.nan])
    home_dist = float(np.hypot(*(final - np.asarray(home, float))))
    figures = {
        "completed": done_t is not None if cells else True,
        "returned_home": bool(home_dist <= HOME_TOLERANCE_M),
        "rmse_m": float(np.sqrt(np.mean(cte**2))) if len(cte) else None,
        "max_cte_m": float(np.max(cte)) if len(cte) else None,
        "distance_m": track_distance(xy) if len(xy) > 1 else 0.0,
        "cells": cells,
        "finish_time_s": float(done_t) if done_t is not None else None,
        "home_m": [round(float(v), 3) for v in home],
        "final_position_m": [round(float(v), 3) for v in final],
        "track_samples": int(len(t)),
    }
    return figures, arr, cte


def evaluate_fleet(
    bag: Path,
    out: Path,
    mission_file: str,
    boats: list[str],
    homes: np.ndarray,
    cells: list[int],
    reassigned_cells: int = 0,
    plots: bool = True,
    failed: tuple[str, ...] = (),
) -> dict:
    """The fleet's summary figures (module doc); writes plan_vs_track.png into ``out``.
    ``failed``: boats taken for failed; ``fleet.swept_fraction_clear`` is then the swept share
    of the cleanable area less what the 3 m rule makes unreachable round where their hulls
    lie at the end (``unreachable_round``; ``unreachable_m2`` its area)."""
    from usv_planner.mission import load_mission

    mission = load_mission(mission_file)
    per_boat, tracks, plans, all_cte = [], {}, {}, []
    for b, home, n_cells in zip(boats, homes, cells, strict=True):
        run = read_run([bag], namespace=f"/{b}")
        figures, arr, cte = _boat_figures(run, home, n_cells)
        per_boat.append({"boat": b, **figures})
        tracks[b], plans[b] = arr, run.plan_xy
        all_cte.append(cte)
    cte = np.concatenate(all_cte) if all_cte else np.empty(0)
    sep, sep_t, pair = min_separation(tracks)
    finish = [p["finish_time_s"] for p in per_boat if p["cells"]]
    swept = fleet_swept_fraction(mission, [a[:, 1:3] for a in tracks.values()])
    summary = {
        "rmse_m": float(np.sqrt(np.mean(cte**2))) if len(cte) else None,
        "max_cte_m": float(np.max(cte)) if len(cte) else None,
        "cross_track_rmse_m": float(np.sqrt(np.mean(cte**2))) if len(cte) else None,
        "swept_fraction": swept,
        "distance_m": float(sum(p["distance_m"] for p in per_boat)),
        "mission_file": mission_file,
        "boats": per_boat,
        "fleet": {
            "boats": len(boats),
            "makespan_s": max(finish) if finish and None not in finish else None,
            "swept_fraction": swept,
            "min_separation_m": sep if math.isfinite(sep) else None,
            "min_separation_at_s": sep_t if math.isfinite(sep) else None,
            "min_separation_pair": pair or None,
            "separation_violations": separation_violations(tracks),
            "reassigned_cells": int(reassigned_cells),
        },
    }
    dead = [tracks[b][-1, 1:3] for b in failed if b in tracks and len(tracks[b])]
    if dead:
        blocked = unreachable_round(mission, dead, homes)
        summary["fleet"]["swept_fraction_clear"] = fleet_swept_fraction(
            mission, [a[:, 1:3] for a in tracks.values()], blocked
        )
        summary["fleet"]["unreachable_m2"] = round(float(blocked.area), 2)
    if plots:
        summary["plots"] = [_plot(out, mission, tracks, plans)]
    return summary


def _plot(out: Path, mission, tracks: dict[str, np.ndarray], plans: dict) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 6))
    extra = _draw_lake(ax, mission)
    for k, (b, arr) in enumerate(tracks.items()):
        colour = f"C{k}"
        plan = plans.get(b)
        if plan is not None:
            ax.plot(plan[:, 0], plan[:, 1], "--", color=colour, lw=0.7, alpha=0.6)
        if len(arr):
            ax.plot(arr[:, 1], arr[:, 2], "-", color=colour, lw=1.2, label=f"{b} track")
            ax.plot(arr[0, 1], arr[0, 2], "o", color=colour)
    ax.set(xlabel="x east (m)", ylabel="y north (m)", title="fleet: plans (dashed) and tracks")
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    handles, _ = ax.get_legend_handles_labels()
    ax.legend(handles=handles + extra, loc="best", fontsize=8)
    ax.grid(True, lw=0.3)
    fig.savefig(out / "plan_vs_track.png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    return "plan_vs_track.png"
