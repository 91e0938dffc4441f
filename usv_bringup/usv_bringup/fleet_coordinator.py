"""ROS 2 node ``fleet_coordinator``: plans the mission once and gives each boat its share.

Parameters (``CoordinatorConfig``): ``mission_file``, ``boats`` (namespaces, e.g. [boat1,
boat2]), ``boat_homes`` ([x1, y1, x2, y2, ...] m in map; [] = the mission's home and points
5 m apart: ``usv_planner.fleet.home_points``), ``lane_spacing``, ``safety_distance``.

At start it plans the mission (``usv_planner.api``), shares its lanes among the boats for the
least makespan (``usv_planner.fleet.share_plan``) and publishes boat k's part on
``/<boat>/coverage/plan`` (usv_msgs/CoveragePlan) and ``/<boat>/coverage/path``
(nav_msgs/Path), latched, so each boat's follower (``/<boat>/path_follower``) follows its own
share from its own home back to it. The same node serves a fleet of boats on separate machines
(one DDS domain): it is the only node that knows every boat.

Separation (hull centres >= 3 m): the share keeps each boat in its own run of lanes; the
schedule (``usv_planner.fleet.start_delays``) holds a boat back (sim s: paused at its home
on its share, then resumed) where its planned track would pass another's too closely; at run
time (``rule_hz``) the rule of
``usv_bringup.right_of_way`` reads every boat's ``odometry/filtered`` and pauses the boat that
gives way (``/<boat>/follower/command`` pause), resuming it once the pair is clear or after
``max_wait`` s (a boat that has stopped on another's path must not freeze it for ever; two
boats each waiting for the other: one of them after ``deadlock_wait`` s), the one let go
routed round the ones it waited for.

Failures (``usv_bringup.fleet_health.FailureWatch``, as in ``fleet_loop``): from each boat's
``follower/status``, ``odometry/filtered`` and ``thrusters/command`` it notices a follower gone
quiet or a hull that does not answer its thrusters, stops that boat's follower (if it still
answers), waits until the hull has coasted to rest (or ``fleet.DRIFT_WAIT_S``), and publishes
the re-share (``usv_planner.fleet.reshare_failed``): each boat taking lanes over gets its new
path from where it is on its ``coverage/plan``, held where it is first for the re-share's
delays. A failed hull is no boat that will move out of the way: from the moment it is noticed,
every boat whose way passes within ``fleet.FAILED_KEEP_M`` of where it is now (its last
odometry, and the stretch it may drift along) gets a new way from where it is, round it
(``usv_planner.fleet.KeepClear``; again whenever it drifts towards a way), and the give-way
rule never lets a boat that waits for it go on into it (``max_wait`` does not apply).
"""

from __future__ import annotations

# First, before rclpy: from here a Ctrl-C during start-up is a clean stop (usv_common.ros).
import usv_common.ros  # noqa: F401

# isort: split
import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from nav_msgs.msg import Odometry, Path
from rclpy.node import Node

from usv_bringup.fleet_health import FailureWatch
from usv_bringup.right_of_way import DEADLOCK_S, BoatState, GiveWayRule
from usv_common import frames, topics
from usv_common.frames import body_to_map, quaternion_to_yaw
from usv_common.ros import cdr, qos
from usv_common.ros.node import main_for
from usv_common.ros.params import ConfigError, declare_config
from usv_common.vehicle import DEFAULT_VEHICLE
from usv_msgs.msg import CoveragePlan, FollowerStatus, ThrusterCommand
from usv_msgs.srv import FollowerCommand
from usv_planner import fleet
from usv_planner.api import PlanningError, plan_mission_file
from usv_planner.mission import DEFAULT_SAFETY_DISTANCE, MissionError
from usv_planner.planner_node import plan_to_msg

REROUTE_SETTLE_S = 3.0  # sim s after a new share before its follower's status is judged by it
PATH_LENGTH_TOLERANCE_M = 0.5


def _spans(lanes: tuple[int, ...]) -> str:
    """Plan lanes as runs: '3-7, 12-15'."""
    runs = fleet.lane_runs(sorted(lanes))
    return ", ".join(f"{a}-{b - 1}" for a, b in runs) or "none"


@dataclass(frozen=True)
class CoordinatorConfig:
    mission_file: str = field(default="", metadata={"doc": "mission GeoJSON (required)"})
    boats: list[str] = field(
        default_factory=lambda: ["boat1"], metadata={"doc": "the boats' namespaces, 1-4"}
    )
    boat_homes: list[float] = field(
        default_factory=list,
        metadata={"doc": "[x1, y1, ...] m in map; [] = mission home, then 5 m apart"},
    )
    lane_spacing: float = field(
        default=0.0, metadata={"doc": "lane spacing w, m; <= 0: the mission file's"}
    )
    safety_distance: float = field(
        default=DEFAULT_SAFETY_DISTANCE,
        metadata={"doc": "m the boats' centres keep from land, islands and dead zones"},
    )

    schedule: bool = field(
        default=True, metadata={"doc": "hold plans back where planned tracks would meet"}
    )
    rule_hz: float = field(
        default=5.0, metadata={"doc": "run-time give-way rule rate (sim), Hz; 0 = off"}
    )
    max_wait: float = field(
        default=60.0, metadata={"doc": "longest a boat gives way before it goes on, s"}
    )
    deadlock_wait: float = field(
        default=DEADLOCK_S,
        metadata={"doc": "two boats each waiting for the other: one goes on after this, s"},
    )

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rule_hz) and self.rule_hz >= 0.0 and self.max_wait > 0.0):
            raise ValueError("rule_hz must be >= 0 and max_wait > 0")
        if not (math.isfinite(self.deadlock_wait) and self.deadlock_wait > 0.0):
            raise ValueError(f"deadlock_wait must be > 0 s, got {self.deadlock_wait}")
        if not 1 <= len(self.boats) <= fleet.MAX_BOATS:
            raise ValueError(f"boats must name 1-{fleet.MAX_BOATS} namespaces, got {self.boats}")
        if self.boat_homes and len(self.boat_homes) != 2 * len(self.boats):
            raise ValueError("boat_homes must hold an (x, y) pair for each of the boats")
        if not (math.isfinite(self.safety_distance) and self.safety_distance >= 0.0):
            raise ValueError(f"safety_distance must be >= 0 m, got {self.safety_distance}")


class FleetCoordinatorNode(Node):
    def __init__(self, **node_options) -> None:
        super().__init__("fleet_coordinator", **node_options)
        self.cfg = cfg = declare_config(self, CoordinatorConfig)
        if not cfg.mission_file:
            raise ConfigError("fleet_coordinator: parameter 'mission_file' is required")
        try:
            plan = plan_mission_file(
                cfg.mission_file,
                cfg.lane_spacing if cfg.lane_spacing > 0 else None,
                None,
                cfg.safety_distance,
            )
            listed = np.asarray(cfg.boat_homes, float).reshape(-1, 2)
            homes = fleet.home_points(plan, len(cfg.boats), listed)
            self.share = fleet.share_plan(plan, homes)
        except (MissionError, PlanningError, ValueError) as exc:
            raise ConfigError(f"fleet_coordinator: {exc}") from None
        self.plan = plan
        self.sent: dict[str, float] = {}  # boat -> sim s its current share was sent
        self._plan_pubs = {
            b: self.create_publisher(CoveragePlan, f"/{b}/{topics.COVERAGE_PLAN}", qos.LATCHED)
            for b in cfg.boats
        }
        self._path_pubs = {
            b: self.create_publisher(Path, f"/{b}/{topics.COVERAGE_PATH}", qos.LATCHED)
            for b in cfg.boats
        }
        delays, gap, makespan = (
            fleet.start_delays(self.share) if cfg.schedule else ([0.0] * len(cfg.boats), 0, 0)
        )
        self.pending = {}  # boat -> (sim s to publish at, share)
        for name, boat, delay in zip(cfg.boats, self.share.boats, delays, strict=True):
            if boat.lanes[1] <= boat.lanes[0]:  # more boats than the makespan can use
                # Its follower holds station at its home: a hull with no thrust drifts
                # downwind onto the others' homes (a one-leg path ending there, done at once).
                self.publish_share(name, fleet.holds(boat))
                self.get_logger().info(f"{name}: nothing to sweep (holds station at home)")
            else:
                # Every share goes out at once; a boat the schedule holds back keeps station at
                # its home (paused) until its start, rather than drifting without a path.
                self.publish_share(name, boat)
                if delay > 0.0:
                    self.pending[name] = (delay, boat)
                    self.get_logger().info(f"{name}: starts {delay:.0f} s late (schedule)")
        self.get_logger().info(
            f"planned '{plan.mission.name}' once: {plan.stats['lanes']} lanes shared among "
            f"{len(cfg.boats)} boats, makespan {self.share.makespan_s:.0f} s (one boat "
            f"{plan.stats.get('duration_s', math.nan):.0f} s)"
            + (f"; scheduled {makespan:.0f} s, tracks >= {gap:.1f} m apart" if delays else "")
        )
        self.active = {
            n: b.lanes[1] > b.lanes[0] for n, b in zip(cfg.boats, self.share.boats, strict=True)
        }
        self.odometry: dict[str, BoatState] = {}
        self.status: dict[str, FollowerStatus] = {}
        self.rule = GiveWayRule(cfg.max_wait, deadlock_wait=cfg.deadlock_wait)
        self.keep_clear = fleet.KeepClear(
            plan, homes=np.array([b.home for b in self.share.boats], float)
        )
        self.held: set[str] = set()  # pending boats paused at home
        self._command_clients = {}
        self.watch = FailureWatch()
        self.shares = dict(zip(cfg.boats, self.share.boats, strict=True))  # as sailed now
        self.velocity: dict[str, tuple[float, float]] = {}  # boat -> (u m/s, r rad/s) base_link
        self.adrift: dict[str, float] = {}  # failed boats coasting to rest: sim s noticed
        self.reshares: list[fleet.Reshare] = []
        self._thrust = DEFAULT_VEHICLE.thruster_matrix
        self._surge = [float(a) for a in self._thrust[0]]
        self._yaw = [float(a) for a in self._thrust[2]]
        for b in cfg.boats:
            # From the bytes (usv_common.ros.cdr): 25 a second per boat, and the Python
            # message's take and conversion is ~70 us an Odometry, its decode here ~5 us.
            self.create_subscription(
                Odometry,
                f"/{b}/{topics.ODOMETRY}",
                lambda data, b=b: self._on_odom(b, data),
                qos.SENSOR,
                raw=True,
            )
            self.create_subscription(
                FollowerStatus,
                f"/{b}/{topics.FOLLOWER_STATUS}",
                lambda m, b=b: self._on_status(b, m),
                qos.SENSOR,
            )
            self.create_subscription(
                ThrusterCommand,
                f"/{b}/{topics.THRUSTER_COMMAND}",
                lambda data, b=b: self._on_thrust(b, data),
                qos.COMMAND,
                raw=True,  # 20 a second per boat: its bytes, not the Python message's take
            )
            self._command_clients[b] = self.create_client(
                FollowerCommand, f"/{b}/{topics.FOLLOWER_COMMAND_SERVICE}"
            )
        self.create_timer(1.0 / (cfg.rule_hz or 2.0), self._on_timer)  # the watch runs always

    def publish_share(self, name: str, boat: fleet.BoatShare) -> None:
        self.sent[name] = self._now()
        header = CoveragePlan().header
        header.frame_id = frames.MAP
        header.stamp = self.get_clock().now().to_msg()
        msg = plan_to_msg(fleet.boat_plan(self.plan, boat), header)
        msg.home.x, msg.home.y = float(boat.home[0]), float(boat.home[1])
        self._plan_pubs[name].publish(msg)
        self._path_pubs[name].publish(msg.path)
        self.get_logger().info(
            f"{name}: lanes {boat.lanes[0]}-{boat.lanes[1] - 1}, cells {list(boat.cells)}, "
            f"{boat.length_m:.0f} m, {boat.duration_s:.0f} s, home ({boat.home[0]:.1f}, "
            f"{boat.home[1]:.1f})"
        )

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_odom(self, boat: str, data: bytes) -> None:
        """A serialized nav_msgs/Odometry (map -> base_link) of ``boat``'s EKF."""
        try:
            msg = cdr.odometry(data)
        except ValueError as exc:
            self.get_logger().warning(
                f"{boat}: odometry rejected: not a nav_msgs/Odometry ({exc})",
                throttle_duration_sec=5.0,
            )
            return
        (px, py, _), (qx, qy, qz, qw) = msg.position, msg.orientation
        u, v_body, _ = msg.linear
        yaw = quaternion_to_yaw(qx, qy, qz, qw)
        vx, vy = body_to_map(yaw, u, v_body)  # the twist is in base_link
        status = self.status.get(boat)
        active = self.active[boat] and boat not in self.pending and not (status and status.done)
        failed = boat in self.watch.failed
        self.odometry[boat] = BoatState(px, py, yaw, vx, vy, active, failed)
        self.velocity[boat] = (u, msg.angular[2])
        self.watch.pose(boat, self._now(), px, py, yaw)

    def _on_status(self, boat: str, msg: FollowerStatus) -> None:
        self.status[boat] = msg
        working = (
            msg.state == msg.STATE_FOLLOWING
            and not msg.done
            and boat not in self.pending
            and self.active[boat]
        )
        self.watch.heard(boat, self._now(), working)

    def _on_thrust(self, boat: str, data: bytes) -> None:
        """A serialized usv_msgs/ThrusterCommand of ``boat``'s allocator (N per thruster)."""
        try:
            force = cdr.thruster_command(data).force
        except ValueError:
            return  # not one: the watch judges the commands that are
        if boat not in self.velocity or len(force) != self._thrust.shape[1]:
            return
        # Surge force and yaw moment in plain floats (a 3 x 4 matrix product).
        fx = sum(a * f for a, f in zip(self._surge, force, strict=True))
        mz = sum(a * f for a, f in zip(self._yaw, force, strict=True))
        self.watch.effort(boat, self._now(), fx, mz, *self.velocity[boat])

    def _on_timer(self) -> None:
        now = self._now()
        self._watch_failures(now)
        self._keep_clear(now)
        for name, (delay, _) in list(self.pending.items()):
            if now >= delay:
                del self.pending[name]
                self.held.discard(name)
                self._command(name, "resume", "its scheduled start")
                self.watch.due(name)
            elif name not in self.held and self._following(name):
                self.held.add(name)
                self._command(name, "pause", f"held at home until {delay:.0f} s (schedule)")
        if self.cfg.rule_hz <= 0.0:
            return
        states = {b: self.odometry[b] for b in self.cfg.boats if b in self.odometry}
        for boat, command, why in self.rule.update(now, states):
            if why.startswith("waited"):
                self.get_logger().warning(f"{boat}: {why}")
                self._pass_round(boat)
            self._command(boat, command, why)

    def _pass_round(self, boat: str) -> None:
        """``boat``, let go (``max_wait``, ``deadlock_wait``), passes the boats it waited for
        (they wait on where they are) ``fleet.FAILED_KEEP_M`` round them: its way ahead routed
        round them."""
        odo, waypoint = self.odometry.get(boat), self._waypoint(boat)
        waiting = [self.odometry[o] for o in self.rule.let_go.get(boat, ()) if o in self.odometry]
        if odo is None or waypoint is None or not waiting:
            return
        still = [(np.array([o.x, o.y]), np.zeros(2)) for o in waiting]
        sailing = {boat: (self.shares[boat], waypoint, np.array([odo.x, odo.y]))}
        for b, new in self.keep_clear.reroutes(
            sailing, still, fleet.PASS_AHEAD_M, revisit=False
        ).items():
            self.shares[b] = new
            self.publish_share(b, new)
            self.get_logger().warning(f"{b}: routed round the boats it waited for")

    def _watch_failures(self, now: float) -> None:
        """Notice failed boats, stop them, and re-share a failed boat's lanes once at rest."""
        for name, why in self.watch.update(now):
            self.get_logger().error(f"{name}: failed ({why}); its unswept lanes go to the others")
            self.active[name] = False
            self.pending.pop(name, None)
            self._command(name, "stop", "failed")  # its PWM neutral if the thrusters recover
            self.adrift[name] = now
        for name, noticed in list(self.adrift.items()):
            odo = self.odometry.get(name)
            moving = odo is not None and math.hypot(odo.vx, odo.vy) > fleet.AT_REST_M_S
            if moving and now - noticed < fleet.DRIFT_WAIT_S:
                continue  # the others sweep their own lanes while its hull coasts to rest
            del self.adrift[name]
            self._reshare(name, now)

    def _keep_clear(self, now: float) -> None:
        """Route every boat still sailing whose way passes a failed hull round it, from where
        it is (the hull's odometry: where it is now, drifting)."""
        hulls = [
            (np.array([o.x, o.y]), np.array([o.vx, o.vy]))
            for b in self.watch.failed
            if (o := self.odometry.get(b)) is not None
        ]
        if not hulls:
            return
        sailing = {}
        for b in self.cfg.boats:
            odo, st = self.odometry.get(b), self.status.get(b)
            if b in self.watch.failed or odo is None or st is None or st.done:
                continue
            if now - self.sent.get(b, -math.inf) < REROUTE_SETTLE_S:
                continue  # its follower may not be on its newest way yet
            waypoint = self._waypoint(b)
            if waypoint is not None:
                sailing[b] = (self.shares[b], waypoint, np.array([odo.x, odo.y]))
        for b, new in self.keep_clear.reroutes(sailing, hulls).items():
            self.shares[b] = new
            self.publish_share(b, new)
            self.rule.forget(b)  # its follower restarts on the new way, not paused
            self.held.discard(b)  # one the schedule holds is paused again on it
            if b in self.keep_clear.went_back:
                self.get_logger().warning(
                    f"{b}: going back for lanes skipped round a failed hull (now clear of "
                    f"it), {new.length_m:.0f} m to go"
                )
                continue
            self.get_logger().warning(
                f"{b}: routed round the failed hull ({fleet.FAILED_KEEP_M:g} m clear), "
                f"{new.length_m:.0f} m to go"
            )

    def _waypoint(self, boat: str) -> int | None:
        """The follower's vertex on its share's path (the leg of its status' segment nearest
        its odometry); None while its status is not of that path (the follower smooths
        corners: its path is never longer)."""
        share, st, odo = self.shares[boat], self.status.get(boat), self.odometry.get(boat)
        if st is None:
            return 0
        if st.done or share.lanes[1] <= share.lanes[0] and not share.segments:
            return len(share.path)
        if st.path_length > share.length_m + PATH_LENGTH_TOLERANCE_M or odo is None:
            return None
        return fleet.waypoint_on(share, st.segment_index, np.array([odo.x, odo.y]))

    def _reshare(self, name: str, now: float) -> None:
        boats = list(self.cfg.boats)
        progress = {
            k: (np.array([self.odometry[b].x, self.odometry[b].y]), self._waypoint(b) or 0)
            for k, b in enumerate(boats)
            if b in self.odometry and (b == name or b not in self.watch.failed)
        }
        lost = boats.index(name)
        if lost not in progress:
            self.get_logger().error(f"{name}: no odometry heard: its lanes cannot be re-shared")
            return
        odo = self.odometry[name]
        current = dataclasses.replace(self.share, boats=[self.shares[b] for b in boats])
        reshare = fleet.reshare_failed(
            self.plan,
            current,
            lost,
            progress[lost][0],
            progress,
            np.array([odo.vx, odo.vy]) * fleet.DRIFT_AHEAD_S,
        )
        self.reshares.append(reshare)
        takers = []
        for k, new in reshare.boats.items():
            b = boats[k]
            self.shares[b], self.active[b] = new, True
            # Its new path replaces any hold of the first schedule: the re-share's own delays
            # hold it where it is (paused once it follows the new path), else it sails now.
            self.pending.pop(b, None)
            self.held.discard(b)
            self.publish_share(b, new)
            takers.append(b)
            delay = reshare.delays.get(k, 0.0)
            if delay > 0.0:
                self.pending[b] = (now + delay, new)
            else:
                self.watch.due(b)
        self.get_logger().warning(
            f"re-shared {name}'s lanes {_spans(reshare.lanes)} (cells "
            f"{list(reshare.cells)}) among {', '.join(takers) or 'nobody'}: reassigned_cells "
            f"{len(reshare.cells)}, makespan from now {reshare.makespan_s:.0f} s"
        )

    def _following(self, boat: str) -> bool:
        status = self.status.get(boat)
        return status is not None and status.state == status.STATE_FOLLOWING

    def _command(self, boat: str, command: str, why: str) -> None:
        client = self._command_clients[boat]
        if not client.service_is_ready():
            self.get_logger().warning(f"{boat}: follower command service not ready ({command})")
            return
        self.get_logger().info(f"{boat}: {command} ({why})")
        client.call_async(FollowerCommand.Request(command=command))


main = main_for(FleetCoordinatorNode)
