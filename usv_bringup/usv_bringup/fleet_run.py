"""``scripts/mission.sh --boats N`` (N = 2..4): a fleet cleaning one lake in one world.

The mission is planned once and its lanes shared for the least makespan
(``usv_planner.fleet``; the ``fleet_coordinator`` node gives each boat its share at run time).
One ``stack_host`` process runs every boat's stack under ``/boatK`` and the one simulator
holding every hull (``usv_bringup.fleet_stack``); each boat's bridge talks to its own Teensy
stand-in. The run ends when every boat with work has reported the end of its path and held it
(or on a failure, a limit or Ctrl-C); the recorded mcap is evaluated per boat and for the fleet
(``usv_bringup.fleet_evaluate``) into ``RUN/summary.json`` and ``RUN/plan_vs_track.png``.
"""

from __future__ import annotations

import json
import math
import os
import pathlib
import re
import signal
import time

import numpy as np
import yaml

from usv_bringup import fleet_stack
from usv_bringup.fleet_health import FAILURES
from usv_bringup.launcher import NodeProcess, ros_arguments
from usv_bringup.mission_runner import (
    HOLD_CONFIRM_S,
    MissionResult,
    MissionRun,
    Monitor,
    _plan,
    cpu_figures,
)
from usv_bringup.stack import StackOptions
from usv_common import topics


class FleetMonitor(Monitor):
    """``mission_runner.Monitor`` for every boat: each one's ``follower/status`` (and, once a
    boat is done, its ground truth for the final pose)."""

    def __init__(self, boats: list[str]) -> None:
        self.boats = list(boats)
        super().__init__("fleet_monitor")

    def _subscribe(self) -> None:
        from usv_msgs.msg import FollowerStatus

        self.status: dict = dict.fromkeys(self.boats)
        self.pose: dict[str, tuple[float, float] | None] = dict.fromkeys(self.boats)
        self._watched: set[str] = set()
        for b in self.boats:
            self.node.create_subscription(
                FollowerStatus,
                f"/{b}/{topics.FOLLOWER_STATUS}",
                lambda m, b=b: self._on_boat_status(b, m),
                self._qos,
            )

    def _on_boat_status(self, boat: str, msg) -> None:
        self.status[boat] = msg
        self._stamped(msg)

    def watch_pose(self, boat: str) -> None:
        if boat not in self._watched:
            from nav_msgs.msg import Odometry

            self._watched.add(boat)

            def on_truth(msg, b=boat):
                self.pose[b] = (msg.pose.pose.position.x, msg.pose.pose.position.y)

            self.node.create_subscription(
                Odometry, f"/{boat}/{topics.GROUND_TRUTH}", on_truth, self._qos
            )


def parse_kill(text: str | None, boats: int) -> tuple[str, float, str] | None:
    """``--fail-boat K@T[:follower|thrusters]`` -> (boat name, sim s, kind); ValueError (one
    line) if it is bad."""
    if text is None:
        return None
    head, _, kind = text.partition(":")
    boat, at, when = head.partition("@")
    kind = kind or FAILURES[0]
    try:
        k, t = int(boat), float(when)
    except ValueError:
        k, t = 0, math.nan
    if not at or not 1 <= k <= boats or not (0.0 <= t < math.inf) or kind not in FAILURES:
        raise ValueError(
            f"--fail-boat: expected K@T[:{'|'.join(FAILURES)}] with boat K 1-{boats} and sim "
            f"T >= 0 s, got {text!r}"
        )
    return f"boat{k}", t, kind


class FleetRun(MissionRun):
    """Start, watch and stop a fleet's mission (processes: stand-ins, then the stack)."""

    def __init__(self, args, homes: np.ndarray, active: list[bool], kill=None) -> None:
        super().__init__(args)
        self.homes = homes
        self.boats = fleet_stack.boat_names(len(homes))
        self.active = dict(zip(self.boats, active, strict=True))
        self.finish: dict[str, float | None] = dict.fromkeys(self.boats)
        self.kill = kill  # (boat, sim s, kind): its follower's own process is killed then
        # ("follower"), or the simulator's thrusters of that hull give nothing ("thrusters")
        self.victim: NodeProcess | None = None
        self.killed_at: float | None = None

    def dead(self) -> list[str]:
        """Dead processes, less the follower killed on purpose (``--fail-boat``)."""
        return [n for n in super().dead() if self.victim is None or n != self.victim.name]

    def options(self) -> StackOptions:
        wind = self.args.wind or (StackOptions.wind_speed, StackOptions.wind_from_deg)
        return StackOptions(
            mission_file=str(pathlib.Path(self.args.mission).resolve()),
            gains=self.args.gains,
            real_time_factor=self.args.rtf,
            wind_speed=wind[0],
            wind_from_deg=wind[1],
            seed=self.args.seed,
            plant_seed=self.args.plant_seed,
            gusts=self.args.gusts,
            params_files=os.pathsep.join(
                str(pathlib.Path(f).resolve()) for f in self.args.params_file
            ),
            bag_output=str(self.out / "bag"),
        )

    def start(self) -> None:
        self._runner_cpu_start = self._own_cpu()
        logs = self.out / "logs"
        logs.mkdir(parents=True, exist_ok=True)
        for program in fleet_stack.fleet_programs(self.boats, self.out):
            self.processes.append(
                NodeProcess(
                    program.package,
                    program.executable,
                    args=program.args,
                    name=program.name,
                    log_dir=logs,
                    ros_args=False,
                )
            )
        deadline = time.monotonic() + 10.0
        devices = [fleet_stack.boat_device(self.out, b) for b in self.boats]
        while not all(map(os.path.exists, devices)) and time.monotonic() < deadline:
            time.sleep(0.05)
        missing = [d for d in devices if not os.path.exists(d)]
        if missing:
            raise RuntimeError(f"a Teensy stand-in did not create {', '.join(missing)}")
        thrusters = {self.kill[0]: self.kill[1]} if self.kill and self.kill[2] != "follower" else {}
        specs = fleet_stack.fleet_nodes(
            self.options(), [tuple(h) for h in self.homes], self.out, thrusters
        )
        nodes = []
        for s in specs:
            label = fleet_stack.label(s)
            killed = self.kill and self.kill[2] == "follower"
            if killed and label == f"{self.kill[0]}.path_follower":  # its own process
                self.victim = NodeProcess(
                    s.package,
                    s.executable,
                    params=s.params,
                    params_files=s.params_files,
                    remaps=s.remaps,
                    name=label,
                    node_name=s.name,
                    log_dir=logs,
                )
                self.processes.append(self.victim)
                continue
            args = ros_arguments(s.params, s.params_files, s.remaps, s.name, logs, label)
            nodes.append({"package": s.package, "executable": s.executable, "ros_args": args})
        spec_path = logs / "stack.yaml"
        spec_path.write_text(yaml.safe_dump({"nodes": nodes}, sort_keys=False))
        self.processes.append(
            NodeProcess(
                "usv_bringup",
                "stack_host",
                args=[str(spec_path)],
                name="stack",
                log_dir=logs,
                ros_args=False,
            )
        )
        self.log(
            f"started {len(self.processes)} processes for {len(self.boats)} boats: "
            + ", ".join(p.name for p in self.processes)
        )

    def watch_fleet(self, monitor: FleetMonitor, sim_limit: float) -> MissionResult:
        """Until every boat with work has held the end of its path (or a failure / limit)."""
        result = MissionResult()
        start = time.monotonic()
        last_print = 0.0
        done_since: dict[str, float | None] = dict.fromkeys(self.boats)
        last_sim, last_advance = monitor.sim_time, start
        while True:
            monitor.spin_for(0.25)
            now = time.monotonic()
            wall = now - start
            if monitor.sim_time > last_sim:
                last_sim, last_advance = monitor.sim_time, now
            if self.kill is not None and self.killed_at is None:
                if monitor.sim_time >= self.kill[1]:
                    self.killed_at = monitor.sim_time
                    if self.victim is not None:
                        self.victim.send_signal(signal.SIGKILL)
                        self.log(f"{self.kill[0]}: follower killed at sim {monitor.sim_time:.1f} s")
                    else:  # the simulator cuts its thrust at kill[1] itself
                        self.log(f"{self.kill[0]}: thrusters fail at sim {self.kill[1]:.1f} s")
            finished = []
            for b in self.boats:
                st = monitor.status[b]
                if not self.active[b] or (self.killed_at is not None and b == self.kill[0]):
                    finished.append(b)
                    continue
                if st is None or not st.done:
                    done_since[b] = None
                    continue
                if done_since[b] is None:
                    done_since[b] = monitor.sim_time
                    self.finish[b] = self.finish[b] or monitor.sim_time
                monitor.watch_pose(b)
                held = monitor.sim_time - done_since[b]
                if held >= HOLD_CONFIRM_S and (
                    monitor.pose[b] is not None or held >= 5 * HOLD_CONFIRM_S
                ):
                    finished.append(b)
            if not self.args.quiet and wall - last_print >= 2.0:
                last_print = wall
                parts = [
                    f"{b} {100.0 * st.progress:5.1f} % cte {st.cross_track_error:+.3f}"
                    for b in self.boats
                    if (st := monitor.status[b]) is not None and self.active[b]
                ]
                rtf = monitor.sim_time / wall if wall > 0 else 0.0
                self.log(f"sim {monitor.sim_time:6.1f} s | rtf {rtf:4.1f} | " + " | ".join(parts))
            if len(finished) == len(self.boats):
                result.completed = True
                result.reason = "every boat reached the end of its path"
                break
            reason, dead = self._stop_reason(monitor, wall, now - last_advance, sim_limit)
            if reason:
                result.reason, result.dead_processes = reason, dead
                break
        result.sim_time_s = monitor.sim_time
        result.wall_time_s = time.monotonic() - start
        return result


def _share(args, out: pathlib.Path):
    """Plan in-process too (the coordinator plans the same file the same way) for the
    share's figures: homes, lanes and cells per boat, the planned makespan."""
    from usv_planner import fleet
    from usv_planner.api import plan_mission_file

    plan = plan_mission_file(args.mission)
    homes = fleet.home_points(plan, args.boats)
    share = fleet.share_plan(plan, homes)
    doc = {
        "boats": [
            {
                "boat": f"boat{b.index + 1}",
                "home_m": [round(float(v), 3) for v in b.home],
                "lanes": list(b.lanes),
                "cells": list(b.cells),
                "planned_duration_s": round(b.duration_s, 1),
                "planned_length_m": round(b.length_m, 1),
            }
            for b in share.boats
        ],
        "planned_makespan_s": round(share.makespan_s, 1),
        "one_boat_duration_s": plan.stats.get("duration_s"),
        "exact": share.exact,
    }
    (out / "plan" / "fleet_share.json").write_text(json.dumps(doc, indent=2) + "\n")
    return plan, share, homes


def reassigned_cells(log: pathlib.Path) -> int:
    """Cells the coordinator re-shared from failed boats (its 're-shared ...' log lines)."""
    try:
        text = log.read_text(errors="replace")
    except OSError:
        return 0
    return sum(int(n) for n in re.findall(r"re-shared .*?reassigned_cells (\d+)", text))


def coordinator_events(log: pathlib.Path) -> dict:
    """From the coordinator's log lines: the boats it took for failed (``failed_boats``) and how
    many ways it routed round a failed hull (``reroutes``)."""
    try:
        text = log.read_text(errors="replace")
    except OSError:
        text = ""
    failed = re.findall(r"\[fleet_coordinator\]: (\w+): failed \(", text)
    return {
        "failed_boats": failed,
        "reroutes": text.count("routed round the failed hull"),
        "revisits": text.count("going back for lanes skipped round a failed hull"),
    }


def _file_battery(mission) -> float | None:
    """The mission file's ``usv.battery_wh`` (None if it gives none)."""
    from usv_common.mission_header import read_header

    return read_header(mission).battery_wh


def run_fleet(args) -> int:
    """The fleet's mission (``args`` of ``mission_runner.parse_args``, ``args.boats`` >= 2)."""
    out: pathlib.Path = args.out
    planned = _plan(args, out)
    if planned is None:
        return 2
    stats, _, name = planned
    try:
        plan, share, homes = _share(args, out)
    except ValueError as exc:
        print(f"mission: --boats {args.boats}: {exc}", flush=True)
        return 2
    try:
        kill = parse_kill(args.fail_boat, args.boats)
    except ValueError as exc:
        print(f"mission: {exc}", flush=True)
        return 2
    active = [b.lanes[1] > b.lanes[0] for b in share.boats]
    run = FleetRun(args, homes, active, kill)
    if _file_battery(args.mission):
        run.log(
            f"the mission file's usv.battery_wh ({_file_battery(args.mission):g} Wh) is not used: "
            "a fleet runs without sorties (each boat's battery as the simulator's default)"
        )
    run.log(
        f"{name}: {stats['lanes']} lanes shared among {args.boats} boats, planned makespan "
        f"{share.makespan_s:.0f} s (one boat {stats.get('duration_s', math.nan):.0f} s); "
        f"rtf {args.rtf:g}"
    )

    def interrupt(signum, frame):
        run.stopping = True

    previous = signal.signal(signal.SIGINT, interrupt)
    signal.signal(signal.SIGTERM, interrupt)
    monitor = None
    longest = max(b.length_m for b in share.boats)
    try:
        run.start()
        monitor = FleetMonitor(run.boats)
        result = run.watch_fleet(monitor, longest / 0.25 + 300.0)
    except (RuntimeError, ValueError) as exc:
        result = MissionResult(reason=str(exc))
    finally:
        if monitor is not None:
            monitor.close()
        codes = run.stop()
        signal.signal(signal.SIGINT, previous)
    cpu = run.cpu_seconds()
    left = [p.name for p in run.processes if p.alive()]
    unclean = {k: c for k, c in codes.items() if c != 0}
    run.log(f"stopped: {result.reason}" + (f"; non-zero exits {unclean}" if unclean else ""))
    summary: dict = {}
    events = coordinator_events(out / "logs" / "stack.log")
    try:
        from usv_bringup.fleet_evaluate import evaluate_fleet

        summary.update(
            evaluate_fleet(
                out / "bag",
                out,
                str(pathlib.Path(args.mission).resolve()),
                run.boats,
                homes,
                [len(b.cells) for b in share.boats],
                reassigned_cells(out / "logs" / "stack.log"),
                failed=tuple(events["failed_boats"]),
            )
        )
    except Exception as exc:  # an unreadable log must not hide the run's own result
        summary["evaluation_error"] = f"{type(exc).__name__}: {exc}"
    if isinstance(summary.get("fleet"), dict):
        finish = [
            b["finish_time_s"]
            for b in summary.get("boats", [])
            if b["cells"] and b["boat"] not in events["failed_boats"]
        ]
        # The last boat home of those that did not fail (makespan_s: of every boat).
        events["survivors_makespan_s"] = max(finish) if finish and None not in finish else None
        summary["fleet"].update(events)
    boats = summary.get("boats", [])
    returned = bool(boats) and all(b["returned_home"] for b in boats)
    completed = result.completed and returned and not left and all(b["completed"] for b in boats)
    summary.update(
        completed=completed,
        returned_home=returned,
        end_of_path=result.completed,
        reason=result.reason,
        sim_time_s=round(result.sim_time_s, 3),
        wall_time_s=round(result.wall_time_s, 3),
        rtf=round(result.sim_time_s / result.wall_time_s, 2) if result.wall_time_s > 0 else 0.0,
        home_m=[round(float(v), 3) for v in homes[0]],
        exit_codes=codes,
        processes_left=left,
        planned=stats,
        planned_makespan_s=round(share.makespan_s, 1),
        gains=args.gains,
        wind=list(args.wind) if args.wind else None,
        requested_rtf=args.rtf,
        **cpu_figures(cpu, result.sim_time_s),
    )
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
    keys = ["completed", "returned_home", "rmse_m", "swept_fraction", "sim_time_s", "rtf"]
    line = {k: summary.get(k) for k in keys}
    line["fleet"] = summary.get("fleet")
    print(json.dumps(line))
    run.log(f"run folder: {out}")
    return 0 if completed else 1
