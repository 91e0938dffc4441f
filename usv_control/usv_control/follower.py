"""Path follower: reference path + speed schedule + vector field + velocity tracking + end hold.

``PathFollower(path_xy, gains, vehicle).update(t, x, y, yaw, vx, vy, yaw_rate)`` is one control
cycle: pose in ``map`` (m, rad), velocity in ``map`` (m/s), yaw rate (rad/s), time t (s, any
monotonic clock: sim time works). It returns the body wrench to allocate and the follower's
status. No ROS here.

Behaviour:

* The plan's polyline is rounded (``corner_radius``, see ``path``) and the field's traversal
  norm eta(s) slows the boat on arcs, at sharp corners and towards the end (``profile``); the
  convergent part keeps the cruise norm ``eta`` (see ``vector_field``).
* The nearest point is searched around the current progress only (never jumps lanes), and
  never goes back over a sharp corner once past it: on a reversal the way back lies on the
  leg out, and a nearest point flipping back to that leg would shuttle the boat at the tip
  for ever.
* No progress (``progress_timeout`` s following with less than ``progress_distance`` m of
  progress, the avoidance layer not steering: a leg too short to turn on, a waypoint the boat
  circles): the progress advances ``search_ahead`` m past the best it reached (recorded in
  ``advanced``; the message says so) so that a mission never stalls on one piece of path.
  At the path's end the follower is then done, holding as near the end as it can.
* At the end (progress within ``arrival_radius`` of the path's end and the boat within
  ``arrival_radius`` of the end point) the follower holds position at the end point and the
  heading of the path's last leg, and reports ``done``; it stays so until a new follower is made.
* Obstacles (``avoidance``, an optional usv_control.avoidance.Avoidance fed with scans by its
  owner): while following, the layer may replace the field's desired velocity and yaw (status
  message says so); when it reports the way blocked, the follower skips ahead past the
  obstacles and records the stretch in ``skipped`` (arc-length intervals, m) for re-cleaning.
* Bad input never raises: an unusable path puts the follower in FAULT, non-finite odometry in
  STOPPED; both give a zero wrench and say why in ``message``.
* Operator commands (``command_follower``, used by the node's ``follower/command`` service):
  ``wait_for_start`` keeps a new path IDLE (zero wrench) until ``start``; ``pause`` holds the
  pose the boat had when paused (station keeping, PAUSED) until ``resume``; ``return_home``
  follows a transit home (RETURNING, then HOLDING there); ``stop`` gives a zero wrench at once
  (STOPPED) until ``resume`` or ``start``.
"""

from __future__ import annotations

import bisect
import enum
import math
from dataclasses import dataclass

import numpy as np

from usv_common.vehicle import DEFAULT_VEHICLE, VehicleModel
from usv_control.allocation import ThrustAllocator
from usv_control.controller import VelocityTracker
from usv_control.gains import FollowerGains
from usv_control.path import POINT_TOLERANCE, PathError, ReferencePath
from usv_control.profile import SpeedProfile
from usv_control.vector_field import FieldSample, hold_field, path_field

#: m past a sharp corner at which the nearest point is on the piece after it (passed).
CORNER_PASSED = 1e-9


class FollowerState(enum.IntEnum):
    """Same values as usv_msgs/FollowerStatus STATE_* (checked by the tests)."""

    IDLE = 0
    FOLLOWING = 1
    HOLDING = 2
    STOPPED = 3
    FAULT = 4
    PAUSED = 5
    RETURNING = 6


#: The operator's commands (usv_msgs/srv/FollowerCommand ``command``).
COMMANDS = ("start", "pause", "resume", "return_home", "stop")


@dataclass(frozen=True)
class FollowerOutput:
    """One control cycle's result.

    wrench : (3,) [Fx N, Fy N, Mz N m] in base_link; zeros unless FOLLOWING or HOLDING.
    cross_track_error : m, signed, + when the boat is left of the (reference) path.
    along_track : m, arc length of the nearest point from the path start.
    progress : along_track / path_length, 0..1.
    done : the end of the path was reached (holding there).
    state : FollowerState.
    yaw_error : rad, wrap(psi_d - psi).
    speed : m/s over ground.
    path_length : m (reference path).
    waypoint : index i of the plan's leg [i, i + 1] the nearest point lies on.
    desired_velocity : Psi (2,) m/s, map.
    desired_yaw : psi_d rad.
    message : why the state is what it is.
    """

    wrench: np.ndarray
    cross_track_error: float
    along_track: float
    progress: float
    done: bool
    state: FollowerState
    yaw_error: float = 0.0
    speed: float = 0.0
    path_length: float = 0.0
    waypoint: int = 0
    desired_velocity: np.ndarray | None = None
    desired_yaw: float = 0.0
    message: str = ""


def predict_pose(
    x: float, y: float, yaw: float, vx: float, vy: float, yaw_rate: float, age: float
) -> tuple[float, float, float]:
    """Pose (map m, m, rad) ``age`` seconds after a measured one, at constant velocity (vx, vy
    m/s in map) and yaw rate (rad/s): compensates the odometry's transport delay."""
    return x + vx * age, y + vy * age, yaw + yaw_rate * age


class PathFollower:
    """Follows one path from its start to its end, then holds there."""

    def __init__(
        self,
        path_xy: object,
        gains: FollowerGains | None = None,
        vehicle: VehicleModel = DEFAULT_VEHICLE,
        *,
        wait_for_start: bool = False,
        returning: bool = False,
    ) -> None:
        self.gains = gains or FollowerGains()
        self.waiting = wait_for_start  # IDLE with a path until start()
        self.returning = returning  # this path is a transit home
        self.hold_pose: tuple[float, float, float] | None = None  # paused at (x m, y m, yaw rad)
        self.stopped_by_operator = False
        self.vehicle = vehicle
        self.tracker = VelocityTracker(self.gains, vehicle)
        # The follower's own copy of the allocator decides when to pause the integrators.
        self.allocator = ThrustAllocator(vehicle)
        self.path: ReferencePath | None = None
        self.profile: SpeedProfile | None = None
        self.fault = ""
        try:
            self.path = ReferencePath.from_waypoints(path_xy, self.gains.corner_radius)
        except PathError as exc:
            self.fault = f"unusable path: {exc}"
        if self.path is not None:
            self.profile = self._speed_profile()
            end_t = self.path.end_tangent
            self.hold_heading = math.atan2(end_t[1], end_t[0])
        self.s = 0.0
        self.done = False
        self._t_prev: float | None = None
        self._saturated = False
        self.state = FollowerState.FAULT if self.fault else FollowerState.FOLLOWING
        self.avoidance = None  # usv_control.avoidance.Avoidance, or None: follow regardless
        self.skipped: list[tuple[float, float]] = []  # (from s, to s) m skipped when blocked
        self._s_floor = 0.0  # m: the progress never goes back before this (a skip, a corner)
        self.advanced: list[tuple[float, float]] = []  # (from s, to s) m passed for no progress
        self._progress_mark: tuple[float, float] | None = None  # (t s, s m) progress last grew

    def _speed_profile(self) -> SpeedProfile:
        g = self.gains
        return SpeedProfile(
            self.path,
            cruise_speed=g.eta,
            lateral_accel=g.lateral_accel,
            longitudinal_accel=g.longitudinal_accel,
            end_speed=g.end_speed,
            max_velocity_jump=g.max_velocity_jump,
            min_speed=g.min_speed,
        )

    def retune(self, gains: FollowerGains) -> None:
        """Use ``gains`` from the next ``update`` on, keeping the progress along the path.

        The speed schedule is rebuilt for the new speed and accelerations; the path keeps the
        shape it was loaded with (``corner_radius`` applies to the next path).
        """
        self.gains = gains
        self.tracker.gains = gains
        if self.path is not None:
            self.profile = self._speed_profile()

    def reject(self, reason: str) -> None:
        """Refuse to follow (e.g. the path came in a frame other than map): FAULT from now on."""
        self.path = None
        self.profile = None
        self.fault = reason
        self.state = FollowerState.FAULT

    @property
    def length(self) -> float:
        return self.path.length if self.path is not None else 0.0

    def _zero(self, state: FollowerState, message: str) -> FollowerOutput:
        length = self.length
        return FollowerOutput(
            wrench=np.zeros(3),
            cross_track_error=0.0,
            along_track=self.s,
            progress=self.s / length if length > 0 else 0.0,
            done=self.done,
            state=state,
            path_length=length,
            waypoint=self.path.waypoint_index(self.s) if self.path is not None else 0,
            message=message,
        )

    def halt(self, reason: str) -> FollowerOutput:
        """Zero wrench and STOPPED (e.g. odometry stale); integrators and filters restart."""
        if self.state == FollowerState.FAULT:
            return self._zero(FollowerState.FAULT, self.fault)
        self.tracker.reset()
        self._t_prev = None
        self._progress_mark = None
        self.state = FollowerState.STOPPED
        return self._zero(FollowerState.STOPPED, reason)

    def update(
        self, t: float, x: float, y: float, yaw: float, vx: float, vy: float, yaw_rate: float
    ) -> FollowerOutput:
        """One control cycle (see the module docstring for units and frames)."""
        if self.path is None or self.profile is None:
            return self._zero(FollowerState.FAULT, self.fault)
        values = (t, x, y, yaw, vx, vy, yaw_rate)
        if not all(math.isfinite(v) for v in values):
            names = ("t", "x", "y", "yaw", "vx", "vy", "yaw_rate")
            bad = ", ".join(n for n, v in zip(names, values, strict=True) if not math.isfinite(v))
            return self.halt(f"odometry not finite ({bad})")
        if self.stopped_by_operator:
            return self.halt("stopped by the operator: neutral thrust")
        if self.waiting:
            self.tracker.reset()
            self._t_prev = None
            self._progress_mark = None
            self.state = FollowerState.IDLE
            return self._zero(FollowerState.IDLE, "path loaded: waiting for the start command")
        g = self.gains
        dt = 0.0 if self._t_prev is None else t - self._t_prev
        if dt < 0.0 or dt > g.max_dt:
            # Clock jumped back (sim restart) or a long gap: start the dynamic terms afresh.
            self.tracker.restart_filters()
            self._progress_mark = None
            dt = 0.0
        self._t_prev = t
        position = np.array([x, y])
        velocity = np.array([vx, vy])
        proj = self._project(position)
        end = self.path.waypoints[-1]
        paused = self.hold_pose is not None
        if not self.done and not paused and proj.s >= self.path.length - g.arrival_radius:
            if math.hypot(x - end[0], y - end[1]) <= g.arrival_radius:
                self.done = True
                self.tracker.reset()
        if paused or self.done:
            self._progress_mark = None
        if paused:
            hx, hy, hyaw = self.hold_pose
            sample = hold_field(position, np.array([hx, hy]), velocity, g.eta, g.k_f, hyaw)
            state = FollowerState.PAUSED
            message = f"paused: holding position ({hx:.1f}, {hy:.1f}) m"
        elif self.done:
            sample = hold_field(position, end, velocity, g.eta, g.k_f, self.hold_heading)
            state = FollowerState.HOLDING
            message = (
                "home reached: holding position"
                if self.returning
                else "end of path reached: holding position"
            )
        else:
            eta, deta_ds = self.profile(proj.s)
            sample = path_field(proj, position, velocity, eta, deta_ds, g.k_f, g.eta)
            if self.returning:
                state, message = FollowerState.RETURNING, "returning home"
            else:
                state, message = FollowerState.FOLLOWING, "following the path"
            steered = False
            if self.avoidance is not None:
                sample, message, steered = self._avoid(t, position, velocity, sample, message)
            message = self._watch_progress(t, steered) or message
        wrench, e_psi = self.tracker.step(
            dt, sample, yaw, velocity, yaw_rate, integrate=not self._saturated
        )
        self._saturated = self.allocator.allocate(wrench).saturated
        self.state = state
        return FollowerOutput(
            wrench=wrench,
            cross_track_error=proj.offset,
            along_track=proj.s,
            progress=proj.s / self.path.length,
            done=self.done,
            state=state,
            yaw_error=e_psi,
            speed=math.hypot(vx, vy),
            path_length=self.path.length,
            waypoint=proj.waypoint,
            desired_velocity=sample.velocity,
            desired_yaw=sample.yaw,
            message=message,
        )

    def _project(self, position: np.ndarray):
        """The nearest point near the progress, never before the floor (a skip's end, a sharp
        corner passed); a sharp corner the nearest point is past becomes the floor."""
        g = self.gains
        proj = self.path.project(position, self.s, g.search_back, g.search_ahead)
        if proj.s < self._s_floor:  # never creep back before a skip's end or a corner passed
            proj = self.path.project(position, self._s_floor, 0.0, g.search_ahead)
        corners = self.path.sharp_corners
        passed = bisect.bisect_left(corners, proj.s - CORNER_PASSED) - 1
        if passed >= 0:
            self._s_floor = max(self._s_floor, corners[passed])
        self.s = proj.s
        return proj

    def _watch_progress(self, t: float, steered: bool) -> str:
        """The no-progress rule (module docstring) at time ``t`` (s); ``steered``: the avoidance
        layer steers this cycle (its own blocked clock rules then). Returns a message or ''."""
        g = self.gains
        mark = self._progress_mark
        if (
            g.progress_timeout <= 0.0
            or steered
            or mark is None
            or self.s >= mark[1] + g.progress_distance
        ):
            self._progress_mark = (t, self.s)
            return ""
        if t - mark[0] < g.progress_timeout:
            return ""
        start = self.s
        target = min(max(self.s, mark[1]) + g.search_ahead, self.path.length)
        self._progress_mark = (t, target)
        where = self.path.waypoint_index(start)
        if target <= start + POINT_TOLERANCE:  # at the end already: as near as the boat gets
            self.done = True
            self.tracker.reset()
            return (
                f"no progress for {g.progress_timeout:g} s at the end of the path: "
                "holding as near the end as the boat gets"
            )
        self.advanced.append((start, target))
        self.s = self._s_floor = max(self._s_floor, target)
        return (
            f"no progress for {g.progress_timeout:g} s near waypoint {where + 1}: "
            f"advanced {target - start:.2f} m along the path"
        )

    def _avoid(self, t, position, velocity, sample, message):
        """The avoidance layer's say on this cycle's field sample (see the module docstring):
        (sample, message, whether the layer steers)."""
        self.avoidance.follow_path(self)  # the blocked clock counts along this path
        ahead = None
        if self.avoidance.tracks(t):  # only then is there anything to check the path against
            ahead = self._path_ahead(self.avoidance.config.horizon * self.gains.eta)
        res = self.avoidance.step(
            t, position, velocity, sample.velocity, sample.yaw, self.s, path_ahead=ahead
        )
        note = self._skip_ahead(t) if res.skip else ""
        if not res.active:
            return sample, note or message, False
        avoided = FieldSample(res.velocity, np.zeros(2), res.yaw, 0.0, sample.convergence)
        return avoided, note or res.message, True

    def _path_ahead(self, distance: float) -> np.ndarray:
        """(P, 2) map m: the path from the progress on, ``distance`` m of it, every 0.5 m."""
        s = np.append(np.arange(self.s, min(self.s + distance, self.path.length), 0.5),
                      min(self.s + distance, self.path.length))  # fmt: skip
        return np.array([self.path.point_at(v) for v in s])

    def _skip_ahead(self, t: float) -> str:
        """Blocked: move the progress past the obstacles near the path ahead (recorded)."""
        from usv_control.avoidance import skip_target

        cfg = self.avoidance.config
        s = np.arange(self.s, min(self.s + 80.0, self.path.length), 0.5)
        if s.size < 2:
            return ""
        pts = np.array([self.path.point_at(v) for v in s])
        target = skip_target(pts, s, self.s, self.avoidance.tracks(t), t, cfg.keep_out)
        if target is None:
            return ""
        self.skipped.append((self.s, target))
        skipped = target - self.s
        self.s = self._s_floor = target
        return (
            f"path blocked for {cfg.blocked_time:g} s: skipped {skipped:.1f} m "
            "(re-cleaned at the end)"
        )


@dataclass(frozen=True)
class CommandResult:
    """What an operator command did: ``follower`` is the one to run from now on."""

    accepted: bool
    message: str
    follower: PathFollower | None


def command_follower(
    follower: PathFollower | None,
    command: str,
    pose: tuple[float, float, float] | None,
    plan_xy: np.ndarray | None = None,
    home_xy: np.ndarray | None = None,
) -> CommandResult:
    """Apply an operator ``command`` (one of COMMANDS) to the running ``follower``.

    pose : (x m, y m, yaw rad) in map, the latest odometry (None if there is none).
    plan_xy : (N, 2) m, the plan's path, for ``start`` after a return home or the end.
    home_xy : (M, 2) m, the transit home for ``return_home`` (default: straight from the pose
    to the plan's end, which is home). A command that cannot apply is refused with a reason and
    changes nothing; repeating the current state's command is accepted and changes nothing.
    """
    f = follower
    if command not in COMMANDS:
        return CommandResult(False, f"unknown command {command!r} (one of {COMMANDS})", f)
    if command == "stop":
        if f is None:
            return CommandResult(True, "stopped (no path: thrust already neutral)", f)
        f.stopped_by_operator = True
        f.hold_pose = None
        return CommandResult(True, "stopped: neutral thrust", f)
    if f is None or f.path is None:
        why = "no path yet" if f is None else f"path unusable: {f.fault}"
        return CommandResult(False, f"cannot {command}: {why}", f)
    if command == "start":
        if f.waiting or f.stopped_by_operator:
            f.waiting = f.stopped_by_operator = False
            return CommandResult(True, "started", f)
        if (f.done or f.returning) and plan_xy is not None and len(plan_xy) >= 2:
            new = PathFollower(plan_xy, f.gains, f.vehicle)
            return CommandResult(True, "started the plan again from its start", new)
        return CommandResult(True, "already running", f)
    if command == "pause":
        if f.hold_pose is not None:
            return CommandResult(True, "already paused", f)
        if f.waiting or f.stopped_by_operator or f.done:
            return CommandResult(False, f"cannot pause: {f.state.name.lower()}", f)
        if pose is None or not all(math.isfinite(v) for v in pose):
            return CommandResult(False, "cannot pause: no valid pose to hold", f)
        f.hold_pose = (float(pose[0]), float(pose[1]), float(pose[2]))
        return CommandResult(True, f"paused at ({pose[0]:.1f}, {pose[1]:.1f}) m", f)
    if command == "resume":
        if f.waiting:
            return CommandResult(False, "cannot resume: not started (use start)", f)
        if f.hold_pose is None and not f.stopped_by_operator:
            return CommandResult(True, "already running", f)
        f.hold_pose = None
        f.stopped_by_operator = False
        return CommandResult(True, "resumed", f)
    # return_home
    if pose is None or not all(math.isfinite(v) for v in pose):
        return CommandResult(False, "cannot return home: no valid pose", f)
    if home_xy is None or len(home_xy) < 2:
        target = plan_xy[-1] if plan_xy is not None and len(plan_xy) else f.path.waypoints[-1]
        home_xy = np.array([pose[:2], target], dtype=float)
    new = PathFollower(home_xy, f.gains, f.vehicle, returning=True)
    if new.path is None:
        return CommandResult(False, f"cannot return home: {new.fault}", f)
    return CommandResult(True, f"returning home ({new.length:.0f} m)", new)
