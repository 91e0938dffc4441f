"""The mission runner's re-cleaning at the end of a mission among obstacles (issue 18).

With ``mission.sh --obstacles`` the runner keeps the boat's own track (``odometry/filtered``,
the EKF: what the boat knows, not the simulator's truth). When the follower reports the end of
the mission's path, ``RecleanDriver`` hands it what the track left unswept of the reachable
area, the skipped and the detoured stretches (usv_bringup.obstacle_run.reclean_round:
re-planned from where the boat is with the same coverage planner, clear of the still objects
the follower's avoidance layer reported on ``avoidance/still_objects``), as a
usv_msgs/CoveragePlan on ``coverage/plan``; the follower takes it like any plan and follows it
(avoiding again if need be). What a round misses goes to the next (up to RECLEAN_ROUNDS, while
the missed area shrinks). The run ends when the last round is done, or at once when nothing
was missed. The in-process bench runs the same
handover (usv_bringup.obstacle_run.run_mission).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from usv_bringup.obstacle_run import RECLEAN_ROUNDS, reclean_round, still_keep_clear

SEND_TIMEOUT_S = 30.0  # sim s for the follower to take the re-clean plan before it is sent again
TRACK_STEP_M = 0.25  # the track keeps a point every this far (the odometry comes at 25 Hz)


class Track:
    """The boat's driven track (map m), thinned to a point every ``TRACK_STEP_M``."""

    def __init__(self) -> None:
        self.points: list[tuple[float, float]] = []

    def add(self, x: float, y: float) -> None:
        if not (math.isfinite(x) and math.isfinite(y)):
            return
        if self.points:
            px, py = self.points[-1]
            if math.hypot(x - px, y - py) < TRACK_STEP_M:
                return
        self.points.append((x, y))

    @property
    def xy(self) -> np.ndarray:
        return np.array(self.points, float).reshape(-1, 2)


class RecleanDriver:
    """The re-clean phases, one ``step()`` per monitor tick.

    Phases: ``cleaning`` (the mission's path) -> [``sent`` (until the follower follows the
    re-clean plan) -> ``recleaning``] x up to RECLEAN_ROUNDS (what a round misses goes to
    the next while the missed area shrinks) -> ``done``. ``send(plan, sim_time)`` publishes a
    usv_planner Plan (the ROS end is the runner's); ``plan`` is the mission's plan, the same
    as the planner node's (usv_planner.api.plan_mission_file with its defaults).
    """

    def __init__(self, plan, send: Callable, log: Callable[[str], None]) -> None:
        self.plan = plan
        self.send = send
        self.log = log
        self.track = Track()
        self.phase = "cleaning"
        self.again = None  # the re-clean plan
        self.recleaned_m = 0.0  # m: every round's plan
        self.rounds = 0  # re-clean rounds sent
        self.missed_m2 = math.inf  # m^2: the area the last round was planned for
        self.since: float | None = 0.0  # sim s of the last send (None: not looked since)
        #: Sim s the boat held at the end of a path while the runner planned the next round
        #: (wall time: at a factor of 13 on a starved machine, 110 wall s were 1,400 sim s).
        self.planning_hold_s = 0.0
        self._ended_at = 0.0
        self._ended_length: float | None = None  # the finished path's length, as reported
        self.error = ""  # why the re-clean could not be planned, if it could not
        #: (K, 3) [x m, y m, radius m]: the still objects the follower's avoidance layer has
        #: seen (avoidance/still_objects); the re-clean plan keeps clear of them.
        self.still = np.zeros((0, 3))

    @property
    def finished(self) -> bool:
        return self.phase == "done"

    @property
    def extra_length_m(self) -> float:
        """The re-clean plan's length (m)."""
        return self.recleaned_m

    @property
    def extra_time_s(self) -> float:
        """Sim s the runner's limit grows by: the re-clean plan is given the time the mission's
        path is (its length at a quarter of a m/s, + 5 min), once it is planned, and the time the
        boat held while each round was planned."""
        if self.recleaned_m <= 0.0:
            return 0.0
        return self.recleaned_m / 0.25 + 300.0 + self.planning_hold_s

    def step(self, status, sim_time: float) -> None:
        if status is None:
            return
        getattr(self, "_" + self.phase)(status, sim_time)

    def _cleaning(self, status, sim_time: float) -> None:
        if status.done and status.message.startswith("end of path"):
            self._plan_round(status, sim_time)

    def _plan_round(self, status, sim_time: float) -> None:
        """Plan and send the next re-clean round, or end: nothing (more) missed, the missed
        area no longer shrinking, RECLEAN_ROUNDS done, or a planner fault."""
        self._ended_at, self._ended_length = sim_time, getattr(status, "path_length", None)
        track = self.track.xy
        if len(track) < 2 or self.rounds >= RECLEAN_ROUNDS:
            self.phase = "done"
            return
        try:
            self.again, self.missed_m2 = reclean_round(
                self.plan, track, track[-1], circles=still_keep_clear(self.still),
                last_missed=self.missed_m2,
            )  # fmt: skip
        except Exception as exc:  # noqa: BLE001 - a planner fault must not end the run unsaved
            self.log(f"re-clean not planned ({type(exc).__name__}: {exc}); the boat is home")
            self.error = f"{type(exc).__name__}: {exc}"
            self.phase = "done"
            return
        if self.again is None:
            gained = self.missed_m2 <= 0.0 or self.rounds == 0
            self.log(
                f"re-clean: {self.missed_m2:.1f} m^2 left unswept"
                + ("" if gained else ", no less than the last round's: not re-planned")
            )
            self.phase = "done"
            return
        self.rounds += 1
        length = float(self.again.stats["length_m"])
        self.recleaned_m += length
        self.log(
            f"re-clean round {self.rounds}: {self.missed_m2:.1f} m^2 in {len(self.again.cells)} "
            f"piece(s) missed (skipped or detoured), re-planned: {length:.0f} m from where the "
            f"boat is, clear of {len(self.still)} still object(s)"
        )
        self.send(self.again, sim_time)
        # The sim ran on while this step planned; the next look's sim time starts the timeout.
        self.phase, self.since = "sent", None

    def _taken(self, status) -> bool:
        """The follower is on the re-clean plan: following it, or reporting another path (a
        runner that looks seldom, on a loaded machine, may see it only when it is done)."""
        if status.state == status.STATE_FOLLOWING and not status.done:
            return True
        length = getattr(status, "path_length", None)
        return None not in (length, self._ended_length) and abs(length - self._ended_length) > 1e-6

    def _sent(self, status, sim_time: float) -> None:
        if self.since is None:
            self.since = sim_time
            self.planning_hold_s += max(sim_time - self._ended_at, 0.0)
        if self._taken(status):
            self.phase = "recleaning"
            self._recleaning(status, sim_time)
        elif sim_time - self.since > SEND_TIMEOUT_S:
            self.log("the follower has not taken the re-clean plan: sending it again")
            self.send(self.again, sim_time)
            self.since = sim_time

    def _recleaning(self, status, sim_time: float) -> None:
        if status.done:
            self.log(f"re-clean round {self.rounds} done")
            self._plan_round(status, sim_time)

    def _done(self, status, sim_time: float) -> None:
        pass


def attach(monitor, plan, log: Callable[[str], None]) -> RecleanDriver:
    """A RecleanDriver on the monitor's node: the odometry feeds its track, its plans go out
    on ``coverage/plan`` (latched, as the planner node's)."""
    from nav_msgs.msg import Odometry
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from usv_common import frames, topics
    from usv_common.ros.qos import LATCHED
    from usv_msgs.msg import CoveragePlan, ObstacleArray
    from usv_planner.planner_node import plan_to_msg

    node = monitor.node
    pub = node.create_publisher(CoveragePlan, topics.COVERAGE_PLAN, LATCHED)

    def send(again, sim_time: float) -> None:
        header = CoveragePlan().header
        header.frame_id = frames.MAP
        header.stamp.sec = int(sim_time)
        header.stamp.nanosec = int((sim_time % 1.0) * 1e9)
        pub.publish(plan_to_msg(again, header))

    driver = RecleanDriver(plan, send, log)

    def on_odometry(msg) -> None:
        p = msg.pose.pose.position
        driver.track.add(p.x, p.y)

    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    node.create_subscription(Odometry, topics.ODOMETRY, on_odometry, qos)

    def on_still(msg) -> None:
        rows = [(o.position.x, o.position.y, o.radius) for o in msg.obstacles]
        rows = [r for r in rows if all(math.isfinite(v) for v in r) and r[2] >= 0.0]
        driver.still = np.array(rows, float).reshape(-1, 3)

    node.create_subscription(ObstacleArray, topics.AVOIDANCE_STILL_OBJECTS, on_still, LATCHED)
    return driver
