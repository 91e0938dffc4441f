"""The closed loop, headless: a whole cleaning mission in the simulator.

``scripts/mission.sh`` runs this module. It starts the Teensy stand-in and the nodes of
``usv_bringup.stack`` (recorder, simulator, ekf, allocator, bridge, follower, planner), by
default composed in one ``stack_host`` process on one executor (``--processes one``: real DDS
topics between them, a fraction of the CPU of eight processes), or each its own process exactly
as ``ros2 run`` would start it (``--processes per-node``, the boat's layout). It watches
``follower/status`` and ``sim/ground_truth`` over DDS while it prints progress, stops every
process cleanly when the boat is home (or on a failure or Ctrl-C), and evaluates the recorded
mcap into a run folder::

    RUN/bag/            the mcap log (rosbag2 layout)
    RUN/plan/           plan.geojson, plan.json, plan.png (the planner's own outputs)
    RUN/summary.json    completed, returned_home, rmse_m, max_cte_m, swept_fraction, sim_time_s,
                        wall_time_s, rtf, energy_used_wh, ... ; with a battery also sorties,
                        min_soc, returned_for_energy; plus the evaluation's plots (PNG)
    RUN/logs/           one log per process (stack.yaml: the composed nodes' ROS arguments)

With a battery (``--battery-wh`` or the mission file's ``usv.battery_wh``; ``--reserve``, default
20 %) the plan is flown in sorties that each come home with the reserve (usv_planner.sorties,
driven by usv_bringup.sortie_runner): the boat turns home early when its measured state of
charge says the rest would break the reserve, is recharged at home, and the next sortie starts
where cleaning stopped. A lake no sortie can clean is named before the start (exit 2).

Exit code 0 only when the mission completed.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import pathlib
import resource
import secrets
import signal
import sys
import time
from dataclasses import dataclass, field

import numpy as np
import yaml

from usv_bringup.launcher import NodeProcess, ros_arguments
from usv_bringup.operator_http import TOKEN_ENV
from usv_bringup.stack import GAIN_SETS, NodeSpec, StackOptions, stack_nodes, teensy_standin
from usv_common import topics
from usv_common.energy import DEFAULT_RESERVE, check_capacity, check_reserve
from usv_common.ros import cdr, domain
from usv_control.manoeuvre import DEFAULT_SEQUENCE, SEQUENCES

ONE_PROCESS, PER_NODE = "one", "per-node"  # --processes
OPERATOR_PORT = 8080  # --operator without a port
HOME_TOLERANCE_M = 0.5  # the boat counts as home within this distance of the mission's home
#: Wall s between the monitor's looks at whether a spin_for period is over (see there).
PERIOD_CHECK_S = 0.05
HOLD_CONFIRM_S = 2.0  # sim s the follower must report done before the run ends
#: Wall seconds without sim time advancing after which a run is called stalled (start-up of
#: the processes on a loaded machine included).
STALL_TIMEOUT_S = 60.0
FAILSAFE_GRACE_S = 2.0  # wall s the survivors keep running after a node died, so that the
#                         fail-safes (not our shutdown) bring the thrusters to neutral, on record


@dataclass
class MissionResult:
    """What the monitor saw (sim time from /clock, positions from the ground truth)."""

    completed: bool = False
    returned_home: bool = False
    reason: str = ""
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0
    final_xy: tuple[float, float] = (math.nan, math.nan)
    dead_processes: list[str] = field(default_factory=list)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    root = pathlib.Path(os.environ.get("USV_ROOT", pathlib.Path.cwd()))
    parser = argparse.ArgumentParser(
        prog="mission.sh",
        description="Run a simulated cleaning mission.",
    )
    parser.add_argument(
        "--mission",
        default=str(root / "config" / "missions" / "paper_lake.geojson"),
        help="mission GeoJSON (default: the bundled thesis lake)",
    )
    parser.add_argument("--out", help="run folder (default: runs/<UTC time>)")
    parser.add_argument(
        "--rtf",
        type=float,
        default=StackOptions.real_time_factor,
        help=f"the simulator's pacing factor (default {StackOptions.real_time_factor:g}); "
        "the control loop's lockstep "
        "(max_command_lead) sets the factor achieved, reported as rtf",
    )
    parser.add_argument(
        "--gains",
        choices=sorted(GAIN_SETS),
        default="default",
        help="controller gains: default = the shipped tuning (config/follower.yaml), sim or "
        "experiment = the thesis' Table 5.1a/b (config/gains_sim.yaml, gains_experiment.yaml)",
    )
    parser.add_argument(
        "--wind",
        nargs=2,
        type=float,
        metavar=("SPEED_MPS", "FROM_DEG"),
        help="wind speed and the compass direction it blows FROM (deg clockwise from north, "
        "270 = a west wind); the launch argument and simulator parameter wind_from_deg",
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of disturbances and sensor noise")
    parser.add_argument(
        "--obstacles",
        default="",
        metavar="FILE|random:K",
        help="obstacles on the water: an obstacle GeoJSON (config/missions/README.md) or K "
        "seeded random ones (--seed); the simulator's lidar publishes scan, the follower avoids",
    )
    parser.add_argument(
        "--stall-timeout",
        type=float,
        default=STALL_TIMEOUT_S,
        help="end the run when sim time has not advanced for this long, wall s "
        f"(default {STALL_TIMEOUT_S:g}); a slow machine only makes the run longer",
    )
    parser.add_argument(
        "--plant-seed",
        default=None,
        metavar="N",
        help="simulate a hull that differs from the controller's model, drawn from seed N "
        "(usv_sim.plant; the true values go to RUN/plant.json); default: the model's hull",
    )
    parser.add_argument(
        "--identify",
        nargs="?",
        const=DEFAULT_SEQUENCE,
        default=None,
        choices=sorted(SEQUENCES),
        metavar="SEQUENCE",
        help="fly the system-identification manoeuvre (usv_control.manoeuvre.SEQUENCES; "
        f"default {DEFAULT_SEQUENCE}) instead of the mission, then: scripts/identify.sh "
        "RUN/bag --out DIR",
    )
    parser.add_argument(
        "--params-file",
        action="append",
        default=[],
        metavar="FILE",
        help="parameter file layered on path_follower and thrust_allocator (e.g. the "
        "identified.yaml of scripts/identify.sh); repeatable",
    )
    parser.add_argument(
        "--gusts",
        action="store_true",
        help="gusts and short waves on top of the wind, with the 5 m/s day's surface drift and "
        "chop (config/sim_wind.yaml + config/sim_gusty.yaml; give the wind with --wind)",
    )
    parser.add_argument(
        "--timeout",
        type=float,
        default=0.0,
        help="optional wall-clock limit of the whole run, s (default 0: none)",
    )
    parser.add_argument(
        "--operator",
        nargs="?",
        type=int,
        const=OPERATOR_PORT,
        default=None,
        metavar="PORT",
        help=f"serve the operator station's page on 127.0.0.1:PORT (default {OPERATOR_PORT}); "
        "the boat then waits for the operator's start, and the run lasts until Ctrl-C (or "
        "--timeout); the token is $USV_OPERATOR_TOKEN or a new one, printed with the address",
    )
    parser.add_argument(
        "--processes",
        choices=(ONE_PROCESS, PER_NODE),
        default=ONE_PROCESS,
        help="'one': the stack's nodes composed in one process on one executor "
        "(usv_bringup stack_host, real DDS topics between them; the default: a fifth of the "
        "CPU); 'per-node': every node its own process, as ros2 run / launch start them on the "
        "boat",
    )
    parser.add_argument(
        "--boats",
        type=int,
        default=1,
        metavar="N",
        help="a fleet of N boats (1-4) sharing the lake, each its own stack under /boatK in one "
        "world (usv_bringup.fleet_run); 1 (default): the single boat",
    )
    parser.add_argument(
        "--fail-boat",
        default=None,
        metavar="K@T[:thrusters]",
        help="with --boats N > 1: boat K's follower runs in its own process and is killed "
        "(SIGKILL) at sim T s (':thrusters': the simulator gives its hull no thrust from then "
        "on), for the coordinator to notice and re-share its lanes",
    )
    parser.add_argument(
        "--battery-wh",
        default=None,
        metavar="WH",
        help="battery capacity, Wh (default: the mission file's usv.battery_wh, else none): "
        "the plan is flown in sorties that each bring the reserve home",
    )
    parser.add_argument(
        "--reserve",
        default=None,
        metavar="PERCENT",
        help="%% of the battery each sortie brings home "
        f"(0-90, default {DEFAULT_RESERVE * 100:g} %%)",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    args = parser.parse_args(argv)
    try:
        args.plant_seed = plant_seed(args.plant_seed)
    except ValueError as exc:
        parser.exit(2, f"mission: {exc}\n")  # one line, no usage block
    if not args.stall_timeout > 0 or args.timeout < 0:
        parser.error("--stall-timeout must be > 0 s and --timeout >= 0 s")
    if not 1 <= args.boats <= 4:
        parser.error(f"--boats must be 1-4, got {args.boats}")
    if args.fail_boat is not None and args.boats < 2:
        parser.error("--fail-boat needs --boats N > 1 (a fleet: the others take its lanes)")
    if args.boats > 1:
        given = {
            "--operator": args.operator is not None,
            "--identify": args.identify,
            "--obstacles": bool(args.obstacles),
            "--battery-wh": args.battery_wh is not None,
            "--reserve": args.reserve is not None,
        }
        if any(given.values()):  # the fleet has no sorties, operator link or avoidance yet
            parser.error(
                f"--boats N > 1 runs without {', '.join(k for k, v in given.items() if v)} "
                "(a fleet has no sorties, operator link, identification or obstacles yet)"
            )
    if args.operator is not None and not 0 < args.operator < 65536:
        parser.error(f"--operator: port must be in [1, 65535], got {args.operator}")
    args.out = pathlib.Path(
        args.out or root / "runs" / time.strftime("%Y%m%d-%H%M%S", time.gmtime())
    )
    return args


class Monitor:
    """An rclpy node in this process that follows the mission over DDS.

    Sim time comes from the follower status' stamps (control time, 10 Hz): no /clock
    subscription, and the ground truth (the simulator's 20 Hz odometry, the costliest message
    to carry between processes) only once the follower reports done, for the final pose.
    """

    def __init__(self, name: str = "mission_monitor") -> None:
        import rclpy
        from rclpy.clock import Clock, ClockType
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rclpy.task import Future

        from usv_common.ros.node import make_executor

        self._rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(
            context=self.context, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO
        )
        self.node = rclpy.create_node(name, context=self.context)
        self._qos = QoSProfile(depth=50, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.sim_time = 0.0
        self._subscribe()
        self._future = Future
        self._period_over: Future | None = None  # spin_for's period: ended by _end_period
        self._period_end = 0.0
        self.node.create_timer(
            PERIOD_CHECK_S, self._end_period, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )
        self.executor = make_executor(self.context)
        self.executor.add_node(self.node)

    def _subscribe(self) -> None:
        from nav_msgs.msg import Odometry

        from usv_msgs.msg import FollowerStatus

        self.status: FollowerStatus | None = None
        self.pose: tuple[float, float] | None = None
        self.cte_sq_sum = 0.0
        self.cte_count = 0
        self.cte_max = 0.0
        self.node.create_subscription(
            FollowerStatus, topics.FOLLOWER_STATUS, self._on_status, self._qos
        )
        self._truth = (Odometry, self._qos)  # subscribed by watch_pose()

    def _stamped(self, msg) -> None:
        self.sim_time = max(self.sim_time, msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)

    def watch_pose(self) -> None:
        """Subscribe the ground truth (once): ``pose`` is set from the next message on.

        Raw, its position and stamp read from the bytes (usv_common.ros.cdr): ~5 us a message
        instead of an Odometry object's ~100 us. At 25-30x real time the truth comes at 500-600
        messages per wall second, and a runner starved on a loaded machine fell behind them:
        the end was seen up to 18 s (wall) late while the sim ran on."""
        if self._truth is not None:
            self.node.create_subscription(
                self._truth[0], topics.GROUND_TRUTH, self._on_truth_bytes, self._truth[1], raw=True
            )
            self._truth = None

    def _on_status(self, msg) -> None:
        self.status = msg
        self._stamped(msg)
        if msg.state == msg.STATE_FOLLOWING and math.isfinite(msg.cross_track_error):
            self.cte_sq_sum += msg.cross_track_error**2
            self.cte_count += 1
            self.cte_max = max(self.cte_max, abs(msg.cross_track_error))

    def _on_truth_bytes(self, data: bytes) -> None:
        try:
            truth = cdr.odometry(data)
        except ValueError:
            return
        self.pose = truth.position[:2]
        self.sim_time = max(self.sim_time, truth.stamp)

    @property
    def cte_rms(self) -> float:
        return math.sqrt(self.cte_sq_sum / self.cte_count) if self.cte_count else math.nan

    def spin_for(self, seconds: float) -> None:
        # One call into the executor for the whole period, not one per message: its loop and
        # queue run in C++ (EventsExecutor). It does not honour the timeout while messages keep
        # coming (the ground truth, 20 Hz of sim time at 25x, once the run is done): the node's
        # one steady timer (``_end_period``, made once: a timer made and destroyed per period
        # once left the monitor deaf to the status) ends the period.
        self._period_end = time.monotonic() + seconds
        self._period_over = self._future()
        self.executor.spin_until_future_complete(self._period_over, timeout_sec=seconds)

    def _end_period(self) -> None:
        over = self._period_over
        if over is not None and not over.done() and time.monotonic() >= self._period_end:
            over.set_result(True)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self._rclpy.shutdown(context=self.context)


class MissionRun:
    """Start, watch and stop one simulated mission."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self.out: pathlib.Path = args.out
        self.processes: list[NodeProcess] = []
        self.stopping = False
        if args.identify:  # the manoeuvre node's start delay, its steps and a settled stop
            from usv_control.manoeuvre import SEQUENCES, sequence_duration
            from usv_control.manoeuvre_node import ManoeuvreConfig

            steps = SEQUENCES[args.identify]
            self.identify_until = ManoeuvreConfig().start_delay + sequence_duration(steps) + 2.0
        self._runner_cpu_start: float | None = None
        self.battery_wh = 0.0  # > 0: the simulated pack's capacity (sorties)
        self.sorties = False  # True: the runner sends the sorties (the planner waits)

    @staticmethod
    def _own_cpu() -> float:
        usage = resource.getrusage(resource.RUSAGE_SELF)
        return usage.ru_utime + usage.ru_stime

    def cpu_seconds(self) -> dict[str, float | None]:
        """CPU s of every process of the run (after ``stop()``: final), and of this one (the
        monitor) from the start of the stack; planning and evaluation here are not counted."""
        cpu = {p.name: p.cpu_seconds() for p in self.processes}
        if self._runner_cpu_start is not None:
            cpu["mission_runner"] = self._own_cpu() - self._runner_cpu_start
        return cpu

    def log(self, text: str) -> None:
        print(f"[mission] {text}", flush=True)

    def _obstacles(self) -> str:
        spec = self.args.obstacles
        return spec if not spec or spec.startswith("random:") else str(pathlib.Path(spec).resolve())

    # -- processes ----------------------------------------------------------------------------
    def start(self) -> None:
        self._runner_cpu_start = self._own_cpu()
        logs = self.out / "logs"
        logs.mkdir(parents=True, exist_ok=True)
        device = str(self.out / "teensy.pty")
        wind = self.args.wind or (StackOptions.wind_speed, StackOptions.wind_from_deg)
        options = StackOptions(
            mission_file=str(pathlib.Path(self.args.mission).resolve()),
            gains=self.args.gains,
            real_time_factor=self.args.rtf,
            wind_speed=wind[0],
            wind_from_deg=wind[1],
            seed=self.args.seed,
            plant_seed=self.args.plant_seed,
            obstacles=self._obstacles(),
            gusts=self.args.gusts,
            identify=bool(self.args.identify),
            identify_sequence=self.args.identify or "",
            params_files=os.pathsep.join(
                str(pathlib.Path(f).resolve()) for f in self.args.params_file
            ),
            teensy_device=device,
            bag_output=str(self.out / "bag"),
            operator=self.args.operator is not None,
            operator_port=self.args.operator or OPERATOR_PORT,
            operator_save_dir=str(self.out / "missions"),
            battery_wh=self.battery_wh,
            plan_at_start=not self.sorties,
        )
        if options.operator:
            # The children inherit it: the token never appears on a command line.
            token = os.environ.setdefault(TOKEN_ENV, secrets.token_urlsafe(18))
            self.log(
                f"operator station: http://127.0.0.1:{options.operator_port}/?token={token} "
                "(the boat waits for Start on the page)"
            )
        program = teensy_standin(options, record=str(self.out / "teensy_received.jsonl"))
        standin = NodeProcess(
            program.package,
            program.executable,
            args=program.args,
            name=program.name,
            log_dir=logs,
            ros_args=False,
        )
        self.processes.append(standin)
        deadline = time.monotonic() + 10.0
        while not os.path.exists(device) and time.monotonic() < deadline:
            time.sleep(0.05)
        if not os.path.exists(device):
            raise RuntimeError(
                f"the Teensy stand-in did not create {device}:\n{standin.output()[-1500:]}"
            )
        if self.args.processes == ONE_PROCESS:
            self.processes.append(self._host(stack_nodes(options), logs))
        for spec in stack_nodes(options) if self.args.processes == PER_NODE else ():
            self.processes.append(
                NodeProcess(
                    spec.package,
                    spec.executable,
                    params=spec.params,
                    params_files=spec.params_files,
                    remaps=spec.remaps,
                    name=spec.name,
                    log_dir=logs,
                )
            )
        self.log(
            f"started {len(self.processes)} processes: " + ", ".join(p.name for p in self.processes)
        )

    @staticmethod
    def _host(specs: list[NodeSpec], logs: pathlib.Path) -> NodeProcess:
        """The stack's nodes in one ``stack_host`` process, each with the ROS arguments its own
        process would have (the spec, ``logs/stack.yaml``, is the record of them)."""
        nodes = [
            {
                "package": s.package,
                "executable": s.executable,
                "ros_args": ros_arguments(s.params, s.params_files, s.remaps, s.name, logs, s.name),
            }
            for s in specs
        ]
        spec_path = logs / "stack.yaml"
        spec_path.write_text(yaml.safe_dump({"nodes": nodes}, sort_keys=False))
        return NodeProcess(
            "usv_bringup",
            "stack_host",
            args=[str(spec_path)],
            name="stack",
            log_dir=logs,
            ros_args=False,
        )

    def dead(self) -> list[str]:
        return [p.name for p in self.processes if not p.alive()]

    def stop(self) -> dict[str, int]:
        """Stop in reverse start order (planner first, recorder and stand-in last)."""
        codes: dict[str, int] = {}
        for proc in reversed(self.processes):
            codes[proc.name] = proc.stop(signal.SIGINT, timeout=15.0)
        return codes

    # -- the run ------------------------------------------------------------------------------
    def watch(self, monitor: Monitor, plan_length: float, reclean=None) -> MissionResult:
        """Follow the run until it completes, fails, or hits a limit.

        ``reclean`` (usv_bringup.reclean_runner.RecleanDriver, with obstacles): the end of the
        path is the end of the run only once the missed stretches are re-cleaned.

        Limits: sim time (from the plan's length), a stall (sim time not advancing for
        ``--stall-timeout`` wall s) and, only if given, ``--timeout`` wall s. Never a wall
        limit derived from the requested factor: a slower machine runs longer, not shorter.
        """
        result = MissionResult()
        sim_limit = plan_length / 0.25 + 300.0  # the follower cruises at 0.5 m/s; allow half
        operated = self.args.operator is not None
        if operated:  # the operator decides when the boat goes: no sim-time limit
            sim_limit = math.inf
        start = time.monotonic()
        last_print = 0.0
        done_since: float | None = None
        last_sim, last_advance = monitor.sim_time, start
        extra_s = 0.0
        while True:
            monitor.spin_for(0.25)
            now = time.monotonic()
            wall = now - start
            if monitor.sim_time > last_sim:
                last_sim, last_advance = monitor.sim_time, now
            status = monitor.status
            if reclean is not None:
                reclean.step(status, monitor.sim_time)
                extra_s = reclean.extra_time_s  # the re-clean plan's time, as the path's
            if not self.args.quiet and wall - last_print >= 2.0 and status is not None:
                last_print = wall
                rtf = monitor.sim_time / wall if wall > 0 else 0.0
                self.log(
                    f"{100.0 * status.progress:5.1f} % of {status.path_length:.0f} m | "
                    f"cte {status.cross_track_error:+.3f} m (rms {monitor.cte_rms:.3f}) | "
                    f"sim {monitor.sim_time:6.1f} s | rtf {rtf:4.1f} | {status.message}"
                )
            if self.args.identify and monitor.sim_time >= self.identify_until:
                result.completed = True
                result.reason = "identification manoeuvre flown"
                break
            if status is not None and status.done and (reclean is None or reclean.finished):
                done_since = monitor.sim_time if done_since is None else done_since
                monitor.watch_pose()
                held = monitor.sim_time - done_since
                # The final pose needs one ground-truth message (a new subscription's discovery
                # takes wall time); without one for long, the run ends as not returned home.
                if held >= HOLD_CONFIRM_S and (
                    monitor.pose is not None or held >= 5 * HOLD_CONFIRM_S
                ):
                    if not operated:
                        result.completed = True
                        result.reason = "end of path reached"
                        break
                    if status.message.startswith("end of path") and not result.completed:
                        result.completed = True
                        self.log("end of path reached (the station keeps running: Ctrl-C ends)")
            else:
                done_since = None
            dead = self.dead()
            if dead:
                result.dead_processes = dead
                result.reason = f"process(es) exited early: {', '.join(dead)}"
                self.log(
                    f"{result.reason}; the others keep running {FAILSAFE_GRACE_S:g} s "
                    "for the fail-safes"
                )
                monitor.spin_for(FAILSAFE_GRACE_S)
                break
            if self.stopping:
                result.reason = "end of path reached" if result.completed else "interrupted"
                break
            if monitor.sim_time > sim_limit + extra_s:
                result.reason = (
                    f"sim-time limit {sim_limit + extra_s:.0f} s reached (wall {wall:.0f} s)"
                )
                break
            if now - last_advance > self.args.stall_timeout:
                result.reason = (
                    f"sim time stopped advancing at {monitor.sim_time:.1f} s for more than "
                    f"{self.args.stall_timeout:g} s (wall)"
                )
                break
            if self.args.timeout and wall > self.args.timeout:
                result.reason = f"wall-clock limit --timeout {self.args.timeout:g} s reached"
                break
        result.sim_time_s = monitor.sim_time
        result.wall_time_s = time.monotonic() - start
        if monitor.pose is not None:
            result.final_xy = monitor.pose
        return result

    def _stop_reason(self, monitor: Monitor, wall: float, stalled_s: float, sim_limit: float):
        """Why the run must end now (a dead process, Ctrl-C, a limit), or ''."""
        dead = self.dead()
        if dead:
            self.log(f"process(es) exited early: {', '.join(dead)}")
            monitor.spin_for(FAILSAFE_GRACE_S)  # the fail-safes bring the thrusters to neutral
            return f"process(es) exited early: {', '.join(dead)}", dead
        if self.stopping:
            return "interrupted", []
        if monitor.sim_time > sim_limit:
            return f"sim-time limit {sim_limit:.0f} s reached (wall {wall:.0f} s)", []
        if stalled_s > self.args.stall_timeout:
            return (
                f"sim time stopped advancing at {monitor.sim_time:.1f} s for more than "
                f"{self.args.stall_timeout:g} s (wall)",
                [],
            )
        if self.args.timeout and wall > self.args.timeout:
            return f"wall-clock limit --timeout {self.args.timeout:g} s reached", []
        return "", []

    def watch_sorties(self, monitor: Monitor, driver, sim_limit: float) -> MissionResult:
        """Follow a mission flown in sorties (usv_bringup.sortie_runner.SortieDriver) until its
        last sortie is home, it fails, or a limit of ``watch`` ends it."""
        result = MissionResult()
        start = time.monotonic()
        last_print = 0.0
        done_since: float | None = None
        last_sim, last_advance = monitor.sim_time, start
        while True:
            monitor.spin_for(0.25)
            now = time.monotonic()
            wall = now - start
            if monitor.sim_time > last_sim:
                last_sim, last_advance = monitor.sim_time, now
            status = monitor.status
            if status is not None:
                driver.step(status, monitor.sim_time)
            if not self.args.quiet and wall - last_print >= 2.0 and status is not None:
                last_print = wall
                soc = driver.link.soc
                self.log(
                    f"sortie {driver.mission.flown + 1} ({driver.phase}) | "
                    f"{100.0 * status.progress:5.1f} % of {status.path_length:.0f} m | "
                    f"SoC {soc if soc is not None else math.nan:.3f} | "
                    f"sim {monitor.sim_time:6.1f} s | {status.message}"
                )
            if driver.phase == "done":
                done_since = monitor.sim_time if done_since is None else done_since
                monitor.watch_pose()
                if monitor.pose is not None or monitor.sim_time - done_since >= 5 * HOLD_CONFIRM_S:
                    result.completed, result.reason = True, driver.reason
                    break
            if driver.phase == "failed":
                result.reason = driver.reason
                break
            reason, dead = self._stop_reason(monitor, wall, now - last_advance, sim_limit)
            if reason:
                result.reason, result.dead_processes = reason, dead
                break
        result.sim_time_s = monitor.sim_time
        result.wall_time_s = time.monotonic() - start
        if monitor.pose is not None:
            result.final_xy = monitor.pose
        return result


def energy_request(args: argparse.Namespace) -> tuple[float | None, float]:
    """(battery capacity Wh or None, reserve fraction) from --battery-wh (else the mission
    file's usv.battery_wh) and --reserve; ValueError with one line for a bad value."""
    reserve = DEFAULT_RESERVE
    if args.reserve is not None:
        try:
            value = float(args.reserve)
        except ValueError:
            raise ValueError(f"--reserve: not a number: {args.reserve!r}") from None
        reserve = check_reserve(value / 100.0)
    if args.battery_wh is not None:
        try:
            value = float(args.battery_wh)
        except ValueError:
            raise ValueError(f"--battery-wh: not a number: {args.battery_wh!r}") from None
        return check_capacity(value), reserve
    from usv_common.mission_header import MissionFileError, read_header

    try:
        return read_header(args.mission).battery_wh, reserve
    except MissionFileError:
        return None, reserve  # the planner names the fault


def wind_weather(wind: list[float] | None):
    """usv_common.energy.Weather of ``--wind SPEED FROM_DEG`` (compass, from) for the planner's
    estimate: the direction it blows toward, rad from +x (east) CCW."""
    from usv_common.energy import Weather
    from usv_sim.environment import EnvironmentConfig

    if not wind:
        return Weather()
    env = EnvironmentConfig(wind_speed=float(wind[0]), wind_from_deg=float(wind[1]))
    return Weather(env.wind_speed, env.wind_toward)


def sortie_mission(args: argparse.Namespace, battery_wh: float, reserve: float):
    """The mission's sorties (usv_planner.sorties) and the planned split; SortieError or a
    planning error (one line) when no split fits the battery."""
    from usv_planner.api import plan_mission_file
    from usv_planner.sorties import Budget, SortieMission, planner_for_plan

    weather = wind_weather(args.wind)
    plan = plan_mission_file(args.mission, weather=weather)
    planner = planner_for_plan(plan, Budget(battery_wh, reserve), weather)
    planned = planner.split(plan.path)
    return SortieMission(planner, plan.path), planned


def cpu_figures(cpu: dict[str, float | None], sim_time_s: float) -> dict:
    """``cpu_s`` per process and ``cpu_ms_per_sim_s``: the CPU of all of them per simulated
    second (None if any process' CPU is unknown or no sim time passed)."""
    known = [v for v in cpu.values() if v is not None]
    per_sim_s = (
        round(1000.0 * sum(known) / sim_time_s, 1)
        if sim_time_s > 0 and len(known) == len(cpu)
        else None
    )
    return {
        "cpu_s": {k: (round(v, 2) if v is not None else None) for k, v in cpu.items()},
        "cpu_total_s": round(sum(known), 2),
        "cpu_ms_per_sim_s": per_sim_s,
    }


def _plan(
    args: argparse.Namespace, out: pathlib.Path, extra: tuple[str, ...] = ()
) -> tuple[dict, np.ndarray, str] | None:
    """Plan once here too, with the planner's command line, for the run folder's plan/ files.

    The coverage_planner node plans the same file independently (both use usv_planner.api).
    Returns (plan statistics, home in map, mission name), or None for a bad mission (the
    planner has printed the one-line error).
    """
    from usv_planner import cli
    from usv_planner.api import load_mission

    if cli.main([args.mission, "--out", str(out / "plan"), *extra]) != 0:
        return None
    mission = load_mission(args.mission)
    stats = json.loads((out / "plan" / "plan.json").read_text())
    return stats, np.asarray(mission.home, dtype=float), mission.name


def _write_plant(seed: int, path: pathlib.Path) -> None:
    """The true hull the simulator runs (the same pure draw as its node's plant_seed)."""
    from usv_sim.plant import draw_plant

    path.write_text(json.dumps(draw_plant(seed).to_dict(), indent=2) + "\n")


def check_obstacles(args) -> None:
    """--obstacles is read as the simulator will read it; ValueError (one line) if it is bad."""
    if not args.obstacles:
        return
    from usv_common.water import read_water
    from usv_sim.obstacles import obstacle_source

    header, water = read_water(args.mission)
    obstacle_source(args.obstacles, header, water, args.seed)


def plant_seed(text: str | None) -> int:
    """--plant-seed's value: an integer >= 0, or -1 (the model's hull) when not given."""
    if text is None:
        return -1
    try:
        seed = int(text)
    except ValueError:
        raise ValueError(f"--plant-seed must be an integer >= 0, got {text!r}") from None
    if seed < 0:
        raise ValueError(f"--plant-seed must be an integer >= 0, got {seed}")
    return seed


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    missing = [f for f in args.params_file if not os.path.isfile(f)]
    if missing:
        print(f"mission: --params-file not found: {', '.join(missing)}", file=sys.stderr)
        return 2
    try:
        battery_wh, reserve = energy_request(args)
        check_obstacles(args)
    except ValueError as exc:
        print(f"mission: {exc}", file=sys.stderr)
        return 2
    out: pathlib.Path = args.out
    if out.exists() and any(out.iterdir()):
        print(f"mission: run folder {out} exists and is not empty", file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    try:  # before any rclpy and any process: two runs in one domain feed each other's nodes
        _claim, note = domain.claim_for_run(f"mission.sh {out}")  # held until main returns
    except RuntimeError as exc:
        print(f"mission: {exc}", file=sys.stderr)
        return 2
    if note:
        print(f"[mission] {note}", flush=True)
    if args.boats > 1:
        from usv_bringup.fleet_run import run_fleet

        return run_fleet(args)
    energy_args: tuple[str, ...] = ()
    if battery_wh is not None:  # the planner names targets beyond reach (exit 2)
        energy_args = ("--battery-wh", repr(battery_wh), "--reserve", repr(100.0 * reserve))
        if args.wind:
            weather = wind_weather(args.wind)
            energy_args += (
                "--wind-speed",
                repr(weather.wind_speed),
                "--wind-direction",
                repr(weather.wind_direction),
            )
    planned = _plan(args, out, energy_args)
    if planned is None:
        return 2
    stats, home, name = planned
    sorties = None
    if battery_wh is not None and not args.identify:
        from usv_planner.api import PlanningError
        from usv_planner.sorties import SortieError

        try:
            sorties, planned_sorties = sortie_mission(args, battery_wh, reserve)
        except (SortieError, PlanningError) as exc:
            print(f"mission: {exc}", file=sys.stderr)
            return 2
    if args.plant_seed >= 0:
        _write_plant(args.plant_seed, out / "plant.json")
    run = MissionRun(args)
    if sorties is not None:
        run.battery_wh, run.sorties = battery_wh, True
        run.log(
            f"battery {battery_wh:g} Wh, reserve {reserve:.0%}: {len(planned_sorties)} sorties "
            f"planned ({', '.join(f'{p.energy_wh:.1f}' for p in planned_sorties)} Wh)"
        )
    run.log(
        f"{name}: {stats['cells']} cells, {stats['turns']} turns, "
        f"{stats['length_m']:.0f} m; rtf {args.rtf:g}, gains {args.gains}"
        + (f", wind {args.wind[0]:g} m/s from {args.wind[1]:g} deg" if args.wind else "")
    )

    def interrupt(signum, frame):  # first Ctrl-C: stop cleanly; the log stays complete
        run.stopping = True

    previous = signal.signal(signal.SIGINT, interrupt)
    signal.signal(signal.SIGTERM, interrupt)
    monitor = None
    driver = None
    reclean = None
    try:
        run.start()
        monitor = Monitor()
        if sorties is not None:
            from usv_bringup.sortie_runner import SortieDriver, SortieLink

            driver = SortieDriver(sorties, SortieLink(monitor), name, run.log)
            lengths = sum(p.length for p in planned_sorties)
            sim_limit = 2.0 * lengths / 0.25 + 300.0 * (len(planned_sorties) + 1)
            result = run.watch_sorties(monitor, driver, sim_limit)
        else:
            reclean = None
            if args.obstacles and not args.identify and args.operator is None:
                from usv_bringup.reclean_runner import attach
                from usv_planner.api import plan_mission_file

                # The planner node's plan (the same call, its defaults): what the track misses.
                reclean = attach(monitor, plan_mission_file(args.mission), run.log)
            result = run.watch(monitor, stats["length_m"], reclean)
    except (RuntimeError, ValueError) as exc:  # ValueError: e.g. a bad USV_EXECUTOR
        result = MissionResult(reason=str(exc))
    finally:
        if monitor is not None:
            monitor.close()
        codes = run.stop()
        signal.signal(signal.SIGINT, previous)
    if args.identify:
        result.returned_home = result.completed  # the manoeuvre does not return
    elif math.isfinite(result.final_xy[0]):
        result.returned_home = bool(
            np.hypot(*(np.asarray(result.final_xy) - home)) <= HOME_TOLERANCE_M
        )
    cpu = run.cpu_seconds()
    unclean = {name: code for name, code in codes.items() if code != 0}
    left = [p.name for p in run.processes if p.alive()]
    run.log(f"stopped: {result.reason}" + (f"; non-zero exits {unclean}" if unclean else ""))

    summary: dict = {}
    try:
        from usv_bringup.evaluate import evaluate_run

        summary.update(evaluate_run(out / "bag", out, mission=args.mission))
    except Exception as exc:  # an unreadable log must not hide the run's own result
        summary["evaluation_error"] = f"{type(exc).__name__}: {exc}"
    completed = result.completed and result.returned_home and not left
    summary.update(
        # Against the planned path, from the ground truth (the evaluation's figures).
        rmse_m=summary.get("cross_track_rmse_m"),
        max_cte_m=summary.get("cross_track_max_m"),
    )
    summary.update(
        completed=completed,
        returned_home=result.returned_home,
        end_of_path=result.completed,
        reason=result.reason,
        sim_time_s=round(result.sim_time_s, 3),
        wall_time_s=round(result.wall_time_s, 3),
        rtf=round(result.sim_time_s / result.wall_time_s, 2) if result.wall_time_s > 0 else 0.0,
        final_position_m=[round(float(v), 3) for v in result.final_xy],
        home_m=[round(float(v), 3) for v in home],
        exit_codes=codes,
        processes_left=left,
        planned=stats,
        gains=args.gains,
        wind=list(args.wind) if args.wind else None,
        gusts=args.gusts,
        identify=bool(args.identify),
        params_files=args.params_file,
        plant_seed=args.plant_seed if args.plant_seed >= 0 else None,
        requested_rtf=args.rtf,
        **cpu_figures(cpu, result.sim_time_s),
    )
    if reclean is not None:
        summary["recleaned_m"] = round(reclean.recleaned_m, 2)
        if reclean.error:
            summary["reclean_error"] = reclean.error
        if reclean.again is not None and monitor is not None:
            # Cross-track from the follower's status, against each plan's own path (the
            # evaluation's are against the last plan on record: the re-clean's).
            summary.update(rmse_m=monitor.cte_rms, max_cte_m=monitor.cte_max)
    if sorties is not None:
        record = driver.record if driver is not None else None
        summary.update(
            battery_wh=battery_wh,
            reserve=reserve,
            sorties_planned=len(planned_sorties),
            sorties=record.sorties if record else 0,
            returned_for_energy=record.returned_for_energy if record else 0,
            # Cross-track from the follower's status, against each sortie's own path (the
            # evaluation's figures are against the last plan on record: the last sortie).
            rmse_m=monitor.cte_rms if monitor is not None else None,
            max_cte_m=monitor.cte_max if monitor is not None else None,
        )
        if record and math.isfinite(record.min_soc):
            # The sorties' reserve (SortieDriver: at sea and at home until the recharge is
            # asked for). The bag's minimum also counts the sim time the hull holds at home
            # while a service call or the run's stop takes wall time (more at a higher rtf):
            # kept as min_soc_run.
            summary["min_soc_run"] = summary.get("min_soc")
            summary["min_soc"] = record.min_soc
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
    keys = [
        "completed",
        "returned_home",
        "rmse_m",
        "max_cte_m",
        "swept_fraction",
        "sim_time_s",
        "wall_time_s",
        "rtf",
        "cpu_ms_per_sim_s",
    ] + (["sorties", "returned_for_energy", "min_soc", "energy_used_wh"] if sorties else [])
    print(json.dumps({k: summary.get(k) for k in keys}))
    run.log(f"run folder: {out}")
    return 0 if completed else 1


if __name__ == "__main__":
    sys.exit(main())
