"""The mission runner's sorties: a thin ROS shell over ``usv_planner.sorties``.

With a battery (``mission.sh --battery-wh`` or the mission file's ``usv.battery_wh``) the
runner, not the planner node, gives the follower its paths: each sortie as a
usv_msgs/CoveragePlan on ``coverage/plan`` (latched). On every ``battery`` reading
(sensor_msgs/BatteryState, at most every ``CHECK_PERIOD_S`` sim s) ``EnergyWatch.check`` decides
from the measured state of charge whether the boat must turn home; if so the follower gets
``return_home`` with the planner's transit from where the boat is. At home the runner asks the
simulator for ``battery/recharge`` (std_srvs/Trigger) and sends the next sortie, re-split from
where cleaning stopped (``SortieMission``). All decisions are the core's; here only messages,
service calls and the order of the phases.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from usv_common import frames, topics
from usv_planner.sorties import EnergyWatch, Sortie, SortieMission

CHECK_PERIOD_S = 2.0  # sim s between two reserve checks
SEND_TIMEOUT_S = 30.0  # sim s for the follower to take a sent sortie before it is sent again
SERVICE_TIMEOUT_S = 20.0  # wall s for a service answer (discovery on a loaded machine)


@dataclass
class SortieLog:
    """What the summary reports of the sorties."""

    sorties: int = 0
    returned_for_energy: int = 0
    events: list[str] = field(default_factory=list)
    min_soc: float = math.inf


class SortieLink:
    """The monitor node's sortie ends: battery in, sortie plans out, two service clients."""

    def __init__(self, monitor) -> None:
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import BatteryState
        from std_srvs.srv import Trigger

        from usv_common.ros.qos import LATCHED
        from usv_msgs.msg import CoveragePlan
        from usv_msgs.srv import FollowerCommand

        node = monitor.node
        self.node = node
        self.soc: float | None = None
        self.readings = 0
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
        node.create_subscription(BatteryState, topics.BATTERY, self._on_battery, qos)
        self._plan_type = CoveragePlan
        self.plan_pub = node.create_publisher(CoveragePlan, topics.COVERAGE_PLAN, LATCHED)
        self._command_type = FollowerCommand
        self.command = node.create_client(FollowerCommand, topics.FOLLOWER_COMMAND_SERVICE)
        self._trigger = Trigger
        self.recharge = node.create_client(Trigger, topics.BATTERY_RECHARGE_SERVICE)

    def _on_battery(self, msg) -> None:
        if math.isfinite(msg.percentage) and 0.0 <= msg.percentage <= 1.0:
            self.soc = float(msg.percentage)
            self.readings += 1

    def send(self, sortie: Sortie, name: str, sim_time: float) -> None:
        from usv_planner.planner_node import path_message

        msg = self._plan_type()
        msg.header.frame_id = frames.MAP
        msg.header.stamp.sec = int(sim_time)
        msg.header.stamp.nanosec = int((sim_time % 1.0) * 1e9)
        msg.mission_name = name
        msg.path = path_message(sortie.path, msg.header)
        msg.length = float(sortie.length)
        self.plan_pub.publish(msg)

    def return_home(self, path_xy: np.ndarray):
        from nav_msgs.msg import Path

        from usv_planner.planner_node import path_message

        request = self._command_type.Request()
        request.command = request.RETURN_HOME
        header = Path().header
        header.frame_id = frames.MAP
        request.path = path_message(np.asarray(path_xy, dtype=float), header)
        return self.command.call_async(request)

    def ask_recharge(self):
        return self.recharge.call_async(self._trigger.Request())


class SortieDriver:
    """One mission's sorties, phase by phase; ``step()`` once per monitor tick.

    Phases: ``start`` (wait for a battery reading) -> ``sent`` (until the follower follows the
    sortie) -> ``flying`` (reserve checks) -> [``turning`` (return_home asked) -> ``returning``]
    -> ``home`` (hold confirmed) -> ``recharging`` -> ``start`` ... -> ``done`` / ``failed``.
    """

    def __init__(self, mission: SortieMission, link: SortieLink, name: str, log) -> None:
        self.mission = mission
        self.link = link
        self.name = name
        self.log = log
        self.phase = "start"
        self.sortie: Sortie | None = None
        self.watch: EnergyWatch | None = None
        self.since = 0.0
        self.last_check = -math.inf
        self.length_ratio = 1.0
        self.turn_s = 0.0
        self.future = None
        self.future_wall = 0.0
        self.seen_returning = False
        self.reason = ""
        self.record = SortieLog()

    def _await(self, what: str):
        """The pending service answer, None while pending; a timeout fails the run."""
        if self.future.done():
            return self.future.result()
        if time.monotonic() - self.future_wall > SERVICE_TIMEOUT_S:
            self._fail(f"no answer to {what} within {SERVICE_TIMEOUT_S:g} s")
        return None

    def _fail(self, reason: str) -> None:
        self.phase, self.reason = "failed", reason
        self.log(reason)

    def _call(self, future) -> None:
        self.future, self.future_wall = future, time.monotonic()

    def step(self, status, sim_time: float) -> None:
        soc = self.link.soc
        # The reserve is what a sortie brings home: the wait for the charger (a service call
        # whose wall time the simulated hull spends holding, longer on a slower machine) and the
        # hold after the last sortie are the dock's, not the sortie's.
        if soc is not None and self.phase not in ("recharging", "done", "failed"):
            self.record.min_soc = min(self.record.min_soc, soc)
        getattr(self, "_" + self.phase)(status, sim_time, soc)

    def _start(self, status, sim_time, soc) -> None:
        if soc is None or status is None:
            return
        self.sortie = self.mission.next_sortie()
        if self.sortie is None:
            self.phase, self.reason = "done", "end of path reached"
            return
        k = self.mission.flown + 1
        self.log(
            f"sortie {k}: cleaning {self.sortie.clean_from:.0f}-{self.sortie.clean_to:.0f} m of "
            f"{self.mission.work_length:.0f} m, {self.sortie.length:.0f} m, planned "
            f"{self.sortie.energy_wh:.1f} Wh, SoC {soc:.3f}"
        )
        self.link.send(self.sortie, self.name, sim_time)
        self.phase, self.since = "sent", sim_time
        self.start_soc = soc

    def _sent(self, status, sim_time, soc) -> None:
        if status.state == status.STATE_FOLLOWING and not status.done:
            self.watch = EnergyWatch(self.sortie, self.mission.planner, self.start_soc)
            self.length_ratio = self.sortie.length / max(status.path_length, 1e-6)
            self.phase = "flying"
        elif sim_time - self.since > SEND_TIMEOUT_S:
            self.log("the follower has not taken the sortie: sending it again")
            self.link.send(self.sortie, self.name, sim_time)
            self.since = sim_time

    def _flying(self, status, sim_time, soc) -> None:
        if status.done:
            self.mission.completed(self.sortie)
            self.record.sorties += 1
            self.phase, self.since = "home", sim_time
            return
        if soc is None or sim_time - self.last_check < CHECK_PERIOD_S:
            return
        self.last_check = sim_time
        s = status.along_track * self.length_ratio
        decision = self.watch.check(s, soc)
        if decision.return_home:
            self.log(f"returning for energy: {decision.reason}")
            self.turn_s = s
            self._call(self.link.return_home(self.mission.planner.way_home(self.sortie.point(s))))
            self.phase = "turning"

    def _turning(self, status, sim_time, soc) -> None:
        answer = self._await("follower/command return_home")
        if answer is None:
            return
        if not answer.success:
            self.log(f"return_home refused ({answer.message}); checking again")
            self.phase = "flying"
            return
        resume = self.mission.returned_early(self.sortie, self.turn_s)
        self.record.sorties += 1
        self.record.returned_for_energy += 1
        self.log(f"{answer.message}; the next sortie resumes at {resume:.0f} m of the work")
        self.phase, self.seen_returning = "returning", False
        if self.mission.stalled:
            self._fail(
                "the sortie had to turn home before it cleaned anything: the battery is too "
                "small for these conditions (the boat is on its way home)"
            )

    def _returning(self, status, sim_time, soc) -> None:
        if status.state == status.STATE_RETURNING:
            self.seen_returning = True
        elif self.seen_returning and status.done:
            self.phase, self.since = "home", sim_time

    def _home(self, status, sim_time, soc) -> None:
        if not status.done:
            self.since = sim_time
            return
        if sim_time - self.since < 2.0:  # the hold at home, confirmed
            return
        if self.mission.finished:
            self.phase, self.reason = "done", "end of path reached"
            return
        self._call(self.link.ask_recharge())
        self.phase = "recharging"

    def _recharging(self, status, sim_time, soc) -> None:
        answer = self._await("battery/recharge")
        if answer is None:
            return
        if not answer.success:
            self._fail(f"battery/recharge refused: {answer.message}")
            return
        self.log(f"battery/recharge: {answer.message}")
        self.link.soc = None  # the next sortie starts from the next (full) reading
        self.phase = "start"

    def _done(self, status, sim_time, soc) -> None:
        pass

    _failed = _done
