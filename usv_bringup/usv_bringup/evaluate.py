"""Offline evaluation of a recorded run: summary.json and plots from a run's mcap (no rclpy).

``evaluate_run(bags, out_dir, mission=None)`` reads the run (files or bag directories; an
unfinished file from a crashed recorder is read as far as it is intact), decodes the few topics
it needs with the schemas stored in the file (mcap-ros2 decoders, so no ROS installation is
needed), and writes:

* ``summary.json``: which topic gave the track (``sim/ground_truth`` when recorded, else
  ``odometry/filtered``) and the plan (``coverage/plan``, else ``coverage/path``); cross-track
  RMSE and maximum of the track against the planned polyline (progress-aware nearest point, as
  the follower measures it, over the part of the run the follower was following when
  ``follower/status`` was recorded); the swept fraction of the mission's cleanable area
  (planner API); duration, distance, mean speed; thruster effort (impulse of sum |f_i|, and
  the integral of sum f_i^2 as an energy proxy, from ``thrusters/command`` held between
  commands); whether and when the mission reported done; the reader's faults.
* ``plan_vs_track.png``, ``cross_track_error.png``, ``thruster_forces.png``.

Times are the messages' header stamps (the sim's time in a simulated run), falling back to
the log time for a message without a stamp. ``python -m usv_bringup.evaluate`` is the CLI that
``scripts/evaluate.sh`` runs.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from usv_common import topics
from usv_common.frames import quaternion_to_yaw
from usv_logging.mcap_reader import McapFile, McapFormatError, bag_files

NS = 1e9
#: Largest gap (s) over which a thruster command is held when integrating effort.
MAX_HOLD_S = 1.0
#: Track samples closer in time than this (s) are thinned out for the cross-track walk.
TRACK_MIN_DT = 0.05

_WANTED = {
    topics.GROUND_TRUTH: "ground_truth",
    topics.ODOMETRY: "odometry",
    topics.COVERAGE_PLAN: "plan",
    topics.COVERAGE_PATH: "path",
    topics.THRUSTER_COMMAND: "thrusters",
    topics.FOLLOWER_STATUS: "status",
    topics.BATTERY: "battery",
    topics.OBSTACLES_TRUTH: "obstacles",
}


class EvaluationError(ValueError):
    """The run cannot be evaluated; the message says which file and why, in one line."""


@dataclass
class RunData:
    """The decoded series of one run (times in s)."""

    track: dict[str, list[tuple[float, float, float]]] = field(
        default_factory=lambda: {"ground_truth": [], "odometry": []}
    )
    plan_xy: np.ndarray | None = None
    plan_source: str | None = None
    plans: list[tuple[float, np.ndarray]] = field(default_factory=list)  # every coverage/plan
    # in order, (its stamp s, its path): a fleet's boat gets new ones (re-shares, detours)
    mission_name: str = ""
    plan_stats: dict[str, float] = field(default_factory=dict)
    thrust_t: list[float] = field(default_factory=list)
    thrust_f: list[list[float]] = field(default_factory=list)
    status: list[tuple[float, int, bool, float]] = field(default_factory=list)
    battery: list[tuple[float, float, float, float]] = field(default_factory=list)  # t, V, A, SoC
    truth_yaw: list[float] = field(default_factory=list)  # rad, per ground-truth sample
    obstacles: list[tuple[float, np.ndarray]] = field(default_factory=list)  # t, (K, 3) x y r
    status_messages: list[tuple[float, str]] = field(default_factory=list)  # when it changed
    counts: dict[str, int] = field(default_factory=dict)
    faults: list[str] = field(default_factory=list)
    undecodable: dict[str, str] = field(default_factory=dict)


def _topic_key(topic: str) -> str | None:
    """Which series a recorded topic feeds (any namespace: ``/boat1/imu/data`` too)."""
    for name, key in _WANTED.items():
        if topic == "/" + name or topic.endswith("/" + name):
            return key
    return None


def _stamp(msg: Any, log_time: int) -> float:
    try:
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
    except AttributeError:
        t = 0.0
    return t if t > 0 else log_time / NS


def _path_xy(path_msg: Any) -> np.ndarray:
    return np.array(
        [[p.pose.position.x, p.pose.position.y] for p in path_msg.poses], dtype=float
    ).reshape(-1, 2)


def read_run(paths: Iterable[os.PathLike | str], namespace: str = "") -> RunData:
    """Decode the evaluation topics of every file of the run, in order; with ``namespace``
    (e.g. ``/boat1``) only that boat's."""
    from mcap.records import Schema
    from mcap_ros2.decoder import DecoderFactory

    run = RunData()
    for bag in paths:
        for path in bag_files(bag):
            f = McapFile(path)
            factory = DecoderFactory()  # decoders are cached by schema id: one per file
            decoders: dict[int, Any] = {}
            for m in f.messages():
                key = _topic_key(m.channel.topic)
                if namespace and not m.channel.topic.startswith(namespace + "/"):
                    key = None
                run.counts[m.channel.topic] = run.counts.get(m.channel.topic, 0) + 1
                if key is None or m.channel.topic in run.undecodable:
                    continue
                dec = decoders.get(m.channel.id)
                if dec is None:
                    try:
                        s = m.schema
                        if s is None:
                            raise ValueError("no schema in the file")
                        dec = factory.decoder_for(
                            m.channel.message_encoding,
                            Schema(id=s.id, name=s.name, encoding=s.encoding, data=s.data),
                        )
                        if dec is None:
                            raise ValueError(f"not a cdr/ros2msg channel ({s.encoding})")
                    except Exception as exc:  # noqa: BLE001 - any schema fault: skip the topic
                        run.undecodable[m.channel.topic] = f"{path}: {exc}"
                        continue
                    decoders[m.channel.id] = dec
                try:
                    msg = dec(m.data)
                except Exception as exc:  # noqa: BLE001 - one bad message: count and go on
                    run.faults.append(f"{path}: {m.channel.topic}: undecodable message ({exc})")
                    continue
                _collect(run, key, msg, m.log_time)
            run.faults.extend(f.faults)
    return run


def _collect(run: RunData, key: str, msg: Any, log_time: int) -> None:
    if key in ("ground_truth", "odometry"):
        p = msg.pose.pose.position
        run.track[key].append((_stamp(msg, log_time), p.x, p.y))
        if key == "ground_truth":
            q = msg.pose.pose.orientation
            run.truth_yaw.append(quaternion_to_yaw(q.x, q.y, q.z, q.w))
    elif key == "obstacles":
        xyr = [(o.position.x, o.position.y, o.radius) for o in msg.obstacles]
        run.obstacles.append((_stamp(msg, log_time), np.array(xyr, float).reshape(-1, 3)))
    elif key == "plan":
        xy = _path_xy(msg.path)
        if len(xy) >= 2:
            run.plan_xy, run.plan_source = xy, topics.COVERAGE_PLAN
            run.plans.append((_stamp(msg, log_time), xy))
            run.mission_name = msg.mission_name
            run.plan_stats = {
                "plan_length_m": float(msg.length),
                "plan_turns": int(msg.turns),
                "plan_swept_fraction": float(msg.swept_fraction),
            }
    elif key == "path":
        xy = _path_xy(msg)
        if len(xy) >= 2 and run.plan_source != topics.COVERAGE_PLAN:
            run.plan_xy, run.plan_source = xy, topics.COVERAGE_PATH
    elif key == "thrusters":
        run.thrust_t.append(_stamp(msg, log_time))
        run.thrust_f.append([float(x) for x in msg.force])
    elif key == "battery":
        run.battery.append(
            (_stamp(msg, log_time), float(msg.voltage), float(msg.current), float(msg.percentage))
        )
    elif key == "status":
        run.status.append(
            (_stamp(msg, log_time), int(msg.state), bool(msg.done), float(msg.cross_track_error))
        )
        if not run.status_messages or run.status_messages[-1][1] != msg.message:
            run.status_messages.append((_stamp(msg, log_time), str(msg.message)))


# ---------------------------------------------------------------------- metrics (pure numpy)
def battery_figures(
    samples: Sequence[tuple[float, float, float, float]], done_t: float | None = None
) -> dict[str, Any]:
    """From sensor_msgs/BatteryState samples (t s, V, A negative = discharging, SoC 0-1):
    ``energy_used_wh`` (the integral of the power delivered, V x -I, trapezoids, gaps held at
    most MAX_HOLD_S; recharges do not subtract), ``energy_to_done_wh`` (up to the follower's
    done), ``min_soc``, ``battery_samples``. None values without a battery topic."""
    if len(samples) < 2:
        return {"energy_used_wh": None, "energy_to_done_wh": None, "min_soc": None,
                "battery_samples": len(samples)}  # fmt: skip
    b = np.asarray(sorted(samples), dtype=float)
    power = np.maximum(b[:, 1] * -b[:, 2], 0.0)
    dt = np.minimum(np.diff(b[:, 0]), MAX_HOLD_S)
    cum = np.concatenate(([0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * dt))) / 3600.0
    to_done = float(np.interp(done_t, b[:, 0], cum)) if done_t is not None else None
    soc = b[:, 3][np.isfinite(b[:, 3])]
    return {
        "energy_used_wh": float(cum[-1]),
        "energy_to_done_wh": to_done,
        "min_soc": float(soc.min()) if len(soc) else None,
        "battery_samples": int(len(b)),
    }


def track_distance(xy: np.ndarray) -> float:
    """Length (m) of a polyline (N, 2)."""
    return float(np.sum(np.linalg.norm(np.diff(xy, axis=0), axis=1))) if len(xy) > 1 else 0.0


def thin_by_time(t: np.ndarray, min_dt: float) -> np.ndarray:
    """Indices keeping samples at least ``min_dt`` s apart (first sample always kept)."""
    keep, last = [], -math.inf
    for i, ti in enumerate(t):
        if ti - last >= min_dt:
            keep.append(i)
            last = ti
    return np.asarray(keep, dtype=int)


def thruster_effort(t: np.ndarray, forces: np.ndarray, max_hold: float = MAX_HOLD_S) -> dict:
    """Impulse (N s) of sum |f_i| and integral (N^2 s) of sum f_i^2, zero-order hold.

    Each command (K, n) is held until the next one, at most ``max_hold`` s (a silent link
    means neutral thrust on the boat); the last command counts for nothing.
    """
    if len(t) < 2:
        return {
            "thruster_impulse_Ns": 0.0,
            "thruster_energy_proxy_N2s": 0.0,
            "thruster_mean_abs_force_N": 0.0,
            "thruster_max_abs_force_N": 0.0,
        }
    order = np.argsort(t, kind="stable")
    t, forces = t[order], forces[order]
    dt = np.clip(np.diff(t), 0.0, max_hold)
    f = forces[:-1]
    impulse = float(np.sum(np.sum(np.abs(f), axis=1) * dt))
    energy = float(np.sum(np.sum(f**2, axis=1) * dt))
    span = float(np.sum(dt))
    return {
        "thruster_impulse_Ns": impulse,
        "thruster_energy_proxy_N2s": energy,
        "thruster_mean_abs_force_N": impulse / span / forces.shape[1] if span > 0 else 0.0,
        "thruster_max_abs_force_N": float(np.max(np.abs(forces))),
    }


def _mission_for(run: RunData, mission: os.PathLike | str | None, missions_dir: Path):
    """(Mission or None, file used or None, reason when None)."""
    path = Path(mission) if mission else None
    if path is None:
        if not run.mission_name:
            return None, None, "no --mission given and no coverage/plan with a mission name"
        path = missions_dir / f"{run.mission_name}.geojson"
    if not path.is_file():
        return None, str(path), f"mission file {path} not found"
    try:
        from usv_planner.mission import load_mission
    except ImportError as exc:
        return None, str(path), f"usv_planner is not available ({exc})"
    try:
        return load_mission(path), str(path), None
    except Exception as exc:  # noqa: BLE001 - MissionError and friends: one line
        return None, str(path), f"{path}: {exc}"


def evaluate_run(
    bags: os.PathLike | str | Sequence[os.PathLike | str],
    out_dir: os.PathLike | str,
    mission: os.PathLike | str | None = None,
    missions_dir: os.PathLike | str | None = None,
    plots: bool = True,
) -> dict[str, Any]:
    """Evaluate a run; writes ``summary.json`` (+ PNGs) into ``out_dir`` and returns the summary.

    ``bags``: one or more .mcap files or bag directories of the run. ``mission``: GeoJSON
    mission file; default ``<missions_dir>/<plan.mission_name>.geojson`` (``missions_dir``
    defaults to ``$USV_ROOT/config/missions``, else ``./config/missions``).

    Raises EvaluationError (or McapFormatError) naming the file and fault when the run has no
    track to evaluate.
    """
    paths = [bags] if isinstance(bags, (str, os.PathLike)) else list(bags)
    if missions_dir is None:
        root = os.environ.get("USV_ROOT", ".")
        missions_dir = Path(root) / "config" / "missions"
    run = read_run(paths)
    if run.track["ground_truth"]:
        source, samples = topics.GROUND_TRUTH, run.track["ground_truth"]
    elif run.track["odometry"]:
        source, samples = topics.ODOMETRY, run.track["odometry"]
    else:
        raise EvaluationError(
            f"{', '.join(map(str, paths))}: no {topics.GROUND_TRUTH} or {topics.ODOMETRY} "
            "messages to take a track from"
        )
    arr = np.asarray(sorted(samples), dtype=float)
    t, xy = arr[:, 0], arr[:, 1:3]
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary: dict[str, Any] = {
        "bags": [str(p) for p in paths],
        "track_source": source,
        "track_samples": int(len(t)),
        "plan_source": run.plan_source,
        "mission_name": run.mission_name or None,
        "duration_s": float(t[-1] - t[0]),
        "distance_m": track_distance(xy),
    }
    summary["mean_speed_m_s"] = (
        summary["distance_m"] / summary["duration_s"] if summary["duration_s"] > 0 else 0.0
    )
    summary.update(run.plan_stats)

    # Cross-track error over the following phase (whole track when no status was recorded).
    t0, t1 = float(t[0]), float(t[-1])
    done_t = next((s[0] for s in run.status if s[2]), None)
    from usv_msgs.msg import FollowerStatus

    following_state = FollowerStatus.STATE_FOLLOWING
    following = [s[0] for s in run.status if s[1] == following_state]
    if following:
        t0 = min(following)
    if done_t is not None:
        t1 = done_t
    summary["mission_done"] = done_t is not None if run.status else None
    summary["time_to_done_s"] = (done_t - float(t[0])) if done_t is not None else None
    cte_t = np.empty(0)
    cte = np.empty(0)
    if run.plan_xy is not None:
        from usv_control.path import polyline_cross_track

        sel = np.flatnonzero((t >= t0) & (t <= t1))
        sel = sel[thin_by_time(t[sel], TRACK_MIN_DT)] if len(sel) else sel
        if len(sel):
            cte_t, cte = t[sel], polyline_cross_track(run.plan_xy, xy[sel])
    summary["cross_track_window_s"] = [t0 - float(t[0]), t1 - float(t[0])]
    summary["cross_track_samples"] = int(len(cte))
    summary["cross_track_rmse_m"] = float(np.sqrt(np.mean(cte**2))) if len(cte) else None
    summary["cross_track_max_m"] = float(np.max(cte)) if len(cte) else None
    if run.status:
        st = np.array([s[3] for s in run.status if s[1] == following_state])
        summary["follower_cross_track_rmse_m"] = float(np.sqrt(np.mean(st**2))) if len(st) else None

    mission_obj, mission_file, why = _mission_for(run, mission, Path(missions_dir))
    summary["mission_file"] = mission_file
    summary["swept_fraction"] = None
    if mission_obj is not None:
        try:
            from usv_planner.api import swept_fraction

            summary["swept_fraction"] = float(swept_fraction(mission_obj, xy))
        except Exception as exc:  # noqa: BLE001 - report, keep the other figures
            why = f"swept fraction failed: {exc}"
    if why:
        summary["swept_fraction_error"] = why

    # Commands of different lengths (a malformed one) are cut to the common width.
    width = min((len(f) for f in run.thrust_f), default=4)
    forces = np.array([f[:width] for f in run.thrust_f], dtype=float).reshape(-1, width)
    ft = np.array(run.thrust_t, dtype=float)
    summary.update(thruster_effort(ft, forces))
    summary.update(battery_figures(run.battery, done_t))
    summary.update(obstacle_figures(run))
    summary["thruster_commands"] = int(len(ft))
    summary["topics"] = dict(sorted(run.counts.items()))
    summary["undecodable_topics"] = run.undecodable
    summary["faults"] = run.faults
    if plots:
        summary["plots"] = _plots(
            out, run, t, xy, cte_t - float(t[0]), cte, ft - float(t[0]), forces, mission_obj
        )
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def obstacle_figures(run: RunData) -> dict[str, Any]:
    """Clearance between the hull (ground truth) and the true obstacles (sim/obstacles),
    collisions (contact episodes), and the follower's avoidance events and skips (its status
    messages, usv_control.avoidance / follower)."""
    import re

    from usv_bringup.obstacle_run import hull_clearance

    events = skipped = 0.0
    previous = ""
    numbered: set[str] = set()  # the layer numbers its (debounced) events: "avoiding (event 3)"
    for _, text in run.status_messages:
        avoiding = text.startswith(("avoiding", "head-on"))
        events += avoiding and not previous.startswith(("avoiding", "head-on"))
        number = re.search(r"\(event ([0-9]+)\)", text) if avoiding else None
        if number:
            numbered.add(number.group(1))
        hit = re.search(r"skipped ([0-9.]+) m", text)
        skipped += float(hit.group(1)) if hit else 0.0
        previous = text
    if numbered:
        events = len(numbered)
    out: dict[str, Any] = {
        "min_obstacle_clearance_m": None,
        "collisions": 0,
        "avoidance_events": int(events),
        "skipped_m": round(skipped, 2),
        "recleaned_m": 0.0,  # the full stack does not re-clean yet (the in-process run does)
    }
    truth = run.track["ground_truth"]
    if not run.obstacles or not truth or len(run.truth_yaw) != len(truth):
        return out
    ot = np.array([t for t, _ in run.obstacles])
    least, contact, collisions = math.inf, None, 0
    for (t, x, y), yaw in zip(truth, run.truth_yaw, strict=True):
        i = int(np.clip(np.searchsorted(ot, t), 0, len(ot) - 1))
        obs = run.obstacles[i][1]
        if len(obs) == 0:
            continue
        clear = hull_clearance(x, y, yaw, obs[:, :2], obs[:, 2])
        least = min(least, float(clear.min()))
        now = clear < 0.0
        if contact is not None and len(contact) == len(now):
            collisions += int(np.count_nonzero(now & ~contact))
        else:
            collisions += int(np.count_nonzero(now))
        contact = now
    out["min_obstacle_clearance_m"] = round(least, 3) if math.isfinite(least) else None
    out["collisions"] = collisions
    return out


def force_bands(t: np.ndarray, forces: np.ndarray, window: float) -> tuple[np.ndarray, ...]:
    """Per window of ``window`` s: centre times (M,), mean, min and max force (M, n).

    Commands (K, n) at times t (s) are binned by time; empty windows are left out.
    """
    if len(t) == 0:
        empty = np.empty((0, forces.shape[1] if forces.ndim == 2 else 0))
        return np.empty(0), empty, empty, empty
    k = np.floor((t - t.min()) / window).astype(int)
    bins, inverse = np.unique(k, return_inverse=True)
    count = np.bincount(inverse)
    n = forces.shape[1]
    mean = np.stack([np.bincount(inverse, forces[:, i]) / count for i in range(n)], axis=1)
    lo = np.full((len(bins), n), np.inf)
    hi = np.full((len(bins), n), -np.inf)
    np.minimum.at(lo, inverse, forces)
    np.maximum.at(hi, inverse, forces)
    return t.min() + (bins + 0.5) * window, mean, lo, hi


def _draw_lake(ax, mission) -> list:
    """Draw the shoreline (water), islands, targets and dead zones of a usv_planner Mission;
    return their legend handles."""
    from matplotlib.patches import Polygon as Patch

    def polys(geom):
        return list(getattr(geom, "geoms", [geom])) if geom is not None else []

    for water in polys(mission.water):
        ax.add_patch(Patch(np.asarray(water.exterior.coords), fc="#dcecf7", ec="#2b6a99", lw=1.2))
        for hole in water.interiors:
            ax.add_patch(Patch(np.asarray(hole.coords), fc="#d9c7a3", ec="#8a6d3b", lw=0.8))
    for target in mission.targets:
        for poly in polys(target):
            ax.add_patch(
                Patch(np.asarray(poly.exterior.coords), fill=False, ec="tab:green", lw=1.0, ls="--")
            )
    for zone in mission.dead_zones:
        for poly in polys(zone):
            ax.add_patch(
                Patch(np.asarray(poly.exterior.coords), fc="#f4c7c3", ec="tab:red", lw=0.8,
                      hatch="//", alpha=0.8)
            )  # fmt: skip
    from matplotlib.lines import Line2D

    has_island = any(len(w.interiors) for w in polys(mission.water))
    handles = [Line2D([], [], color="#2b6a99", lw=1.2, label="shoreline")]
    if has_island:
        handles.append(Line2D([], [], color="#8a6d3b", lw=4, alpha=0.6, label="island"))
    if mission.targets:
        handles.append(Line2D([], [], color="tab:green", ls="--", label="target"))
    if mission.dead_zones:
        handles.append(Line2D([], [], color="tab:red", lw=4, alpha=0.5, label="dead zone"))
    return handles


def _plots(out: Path, run: RunData, t, xy, cte_t, cte, ft, forces, mission=None) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = []
    fig, ax = plt.subplots(figsize=(8, 6))
    extra = []
    if mission is not None:
        extra = _draw_lake(ax, mission)
    if run.plan_xy is not None:
        ax.plot(run.plan_xy[:, 0], run.plan_xy[:, 1], "-", color="0.6", lw=1.0, label="plan")
    ax.plot(xy[:, 0], xy[:, 1], "-", color="tab:blue", lw=1.2, label="track")
    if run.obstacles and len(run.obstacles[-1][1]):
        k = min(len(o) for _, o in run.obstacles)
        paths = np.array([o[:k] for _, o in run.obstacles])  # (T, K, 3)
        for j in range(k):
            label = "obstacle tracks" if j == 0 else None
            ax.plot(paths[:, j, 0], paths[:, j, 1], "-", color="tab:red", lw=0.7, alpha=0.7,
                    label=label)  # fmt: skip
            ax.add_patch(plt.Circle(paths[-1, j, :2], paths[-1, j, 2], color="tab:red", alpha=0.5))
    ax.plot(xy[0, 0], xy[0, 1], "o", color="tab:green", label="start")
    ax.set(xlabel="x east (m)", ylabel="y north (m)", title="plan vs. track (map frame)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    handles, _ = ax.get_legend_handles_labels()
    ax.legend(handles=handles + extra, loc="best", fontsize=8)
    names.append(_save(plt, fig, ax, out, "plan_vs_track.png"))

    fig, ax = plt.subplots(figsize=(8, 3.5))
    if len(cte):
        ax.plot(cte_t, cte * 100.0, lw=0.8)
        rmse = float(np.sqrt(np.mean(cte**2)))
        ax.axhline(
            rmse * 100.0, color="tab:red", ls="--", lw=0.8, label=f"RMSE {rmse * 100:.1f} cm"
        )
        ax.legend(loc="upper right")
    else:
        ax.text(0.5, 0.5, "no planned path recorded", ha="center", transform=ax.transAxes)
    ax.set(xlabel="time (s)", ylabel="cross-track error (cm)", title="cross-track error")
    names.append(_save(plt, fig, ax, out, "cross_track_error.png"))

    n = max(forces.shape[1], 1)
    fig, axes = plt.subplots(n, 1, figsize=(8, 1.6 * n + 1.0), sharex=True, squeeze=False)
    axes = axes[:, 0]
    if len(ft):
        span = float(ft.max() - ft.min()) if len(ft) > 1 else 1.0
        window = max(1.0, span / 300.0)  # ~300 bands over the mission
        tc, mean, lo, hi = force_bands(ft, forces, window)
        for i, ax in enumerate(axes):
            ax.fill_between(tc, lo[:, i], hi[:, i], color=f"C{i}", alpha=0.25, lw=0,
                            label="min-max")  # fmt: skip
            ax.plot(tc, mean[:, i], color=f"C{i}", lw=1.0, label=f"mean over {window:.0f} s")
            ax.axhline(0.0, color="0.5", lw=0.5)
            ax.set_ylabel(f"T{i + 1} (N)")
            ax.grid(True, lw=0.3)
            ax.legend(loc="upper right", fontsize=7, ncol=2)
    else:
        axes[0].text(
            0.5, 0.5, "no thruster commands recorded", ha="center", transform=axes[0].transAxes
        )
    axes[0].set_title("thruster forces (commanded): rolling mean and envelope")
    ax = axes[-1]
    ax.set_xlabel("time (s)")
    names.append(_save(plt, fig, ax, out, "thruster_forces.png"))
    return names


def _save(plt, fig, ax, out: Path, name: str) -> str:
    ax.grid(True, lw=0.3)
    fig.savefig(out / name, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return name


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="evaluate.sh", description="Evaluate a recorded run: summary.json and plots."
    )
    parser.add_argument("bags", nargs="+", help="the run's .mcap file(s) or bag directory")
    parser.add_argument("--out", required=True, help="output directory")
    parser.add_argument("--mission", help="mission GeoJSON (default: from the recorded plan)")
    parser.add_argument("--missions-dir", help="where <mission_name>.geojson files are")
    parser.add_argument("--no-plots", action="store_true", help="write summary.json only")
    args = parser.parse_args(argv)
    try:
        summary = evaluate_run(
            args.bags, args.out, args.mission, args.missions_dir, plots=not args.no_plots
        )
    except (EvaluationError, McapFormatError, OSError) as exc:
        print(f"evaluate: error: {exc}", file=sys.stderr)
        return 1
    keys = (
        "track_source",
        "duration_s",
        "distance_m",
        "cross_track_rmse_m",
        "cross_track_max_m",
        "swept_fraction",
        "thruster_impulse_Ns",
    )
    print(json.dumps({k: summary.get(k) for k in keys}))
    for fault in summary["faults"]:
        print(f"evaluate: note: {fault}", file=sys.stderr)
    if summary.get("swept_fraction_error"):
        print(f"evaluate: note: {summary['swept_fraction_error']}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
