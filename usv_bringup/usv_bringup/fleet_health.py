"""Which boats of a fleet have failed (pure): the coordinator's watch over its boats.

A boat has failed when, while it has work (its share not finished, not held by the schedule
or paused by the give-way rule), either
- its follower has gone quiet: no ``follower/status`` for ``stale_s`` s (the follower
  killed, its machine down; the bridge's failsafe puts its PWM to neutral), or
- its hull does not answer the follower's commands (a thruster failure, a fouled propeller):
  over the last ``effort_s`` s the push the hull shows (its inertia times its change of speed,
  plus the drag of the speeds it had: ``HullResponse``) is under ``effort_ratio`` of the push
  the follower commanded (its wrench), in surge and in yaw alike (an axis is judged once its
  commanded impulse passes ``EFFORT_MIN``), the push missing on one of them is more than wind,
  current, waves and the random disturbance take (``EXTERNAL``), and both hold for
  ``EFFORT_HOLD_S``.
  A hull that coasts on after its thrusters die still moves, but it slows while its follower
  pushes harder: noticed in ~4 s, not once it has drifted to rest; or
- it does not progress while commanded: in ``stall_s`` s it neither moved ``stall_m`` m nor
  turned ``stall_rad`` (without the wrench: the last resort).
A boat that failed stays failed (its share is given to the others once, ``usv_planner.fleet
.reshare_failed``). Times are sim s (the coordinator's clock), positions map m.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from usv_common.vehicle import DEFAULT_VEHICLE, VehicleModel

FAILURES = ("follower", "thrusters")  # the failures injected in runs: its follower killed, or
# its thrusters giving nothing while the follower runs on
STALE_S = 2.0  # the follower publishes its status at its control rate (20 Hz)
STALL_S = 3.0
STALL_M = 0.3
STALL_RAD = 0.3
EFFORT_S = 2.5  # s of commands and response judged together
EFFORT_RATIO = 0.35  # achieved / commanded impulse under this: the hull does not answer
EFFORT_MIN = (2.0, 0.5)  # N s (surge), N m s (yaw): a smaller commanded impulse is not judged
# What wind, current, waves and the random disturbance can take from a push on average over the
# window (N surge, N m yaw; the 5 m/s gusty lake day: ~1.5 N of headwind, 0.5 N from a
# 0.05 m/s current, the disturbance's mean): a smaller shortfall is the weather, not the hull.
EXTERNAL = (4.0, 0.6)
EFFORT_HOLD_S = 1.0  # s the hull must go on not answering (a gust's moment is not a failure)


@dataclass(frozen=True)
class HullResponse:
    """The hull's surge and yaw as the watch models them (``usv_common.vehicle``): inertia with
    added mass (kg, kg m^2), linear and quadratic drag (N per m/s and (m/s)^2; N m per rad/s)."""

    m_surge: float
    drag_surge: tuple[float, float]
    i_yaw: float
    drag_yaw: tuple[float, float]
    lag_s: float  # the thrusters' first-order lag behind their command, s

    @classmethod
    def of(cls, vehicle: VehicleModel = DEFAULT_VEHICLE) -> HullResponse:
        v = vehicle
        return cls(
            v.mass + v.added_mass_surge,
            (v.drag_lin_surge, v.drag_quad_surge),
            v.iz + v.added_inertia_yaw,
            (v.drag_lin_yaw, v.drag_quad_yaw),
            v.thruster_time_constant,
        )

    def ratios(self, t, fx, mz, u, r) -> list[tuple[int, float, float]]:
        """Per judged axis over the samples (arrays: s, N, N m, m/s, rad/s in base_link):
        (the axis: 0 surge, 1 yaw; the least-squares gain from the impulse commanded since the
        window's start, through the thrusters' first-order lag, to the one the hull shows: 1
        for a hull that answers, 0 for one that does not, a speed controller's push and brake
        both counted; the mean push missing at the end, N or N m, along the command); [] if
        neither axis was commanded enough (``EFFORT_MIN``)."""
        dt = np.diff(t)
        out = []
        for axis, (cmd, vel, inertia, (dl, dq), least) in enumerate(
            (
                (fx, u, self.m_surge, self.drag_surge, EFFORT_MIN[0]),
                (mz, r, self.i_yaw, self.drag_yaw, EFFORT_MIN[1]),
            )
        ):
            thrust = np.empty(len(cmd))  # what the thrusters give: the command, lagged
            thrust[0] = cmd[0]
            for k in range(1, len(cmd)):
                a = min(dt[k - 1] / self.lag_s, 1.0)
                thrust[k] = thrust[k - 1] + a * (cmd[k - 1] - thrust[k - 1])
            drag = (dl + dq * np.abs(vel)) * vel
            commanded = np.concatenate(([0.0], np.cumsum(0.5 * (thrust[1:] + thrust[:-1]) * dt)))
            shown = inertia * (vel - vel[0]) + np.concatenate(
                ([0.0], np.cumsum(0.5 * (drag[1:] + drag[:-1]) * dt))
            )
            excitation = float(commanded @ commanded) / len(commanded)
            if excitation >= least**2:
                gain = float(shown @ commanded) / (excitation * len(commanded))
                missing = (commanded[-1] - shown[-1]) * math.copysign(1.0, commanded[-1])
                out.append((axis, gain, missing / max(t[-1] - t[0], 1e-9)))
        return out


@dataclass(frozen=True)
class HealthConfig:
    stale_s: float = STALE_S
    stall_s: float = STALL_S
    stall_m: float = STALL_M
    stall_rad: float = STALL_RAD
    effort_s: float = EFFORT_S
    effort_ratio: float = EFFORT_RATIO

    def __post_init__(self) -> None:
        values = (
            self.stale_s,
            self.stall_s,
            self.stall_m,
            self.stall_rad,
            self.effort_s,
            self.effort_ratio,
        )
        if not all(math.isfinite(v) and v > 0.0 for v in values):
            raise ValueError(f"every failure threshold must be > 0, got {values}")


class FailureWatch:
    """Feed it what the coordinator hears (``heard``) and ask it at its rule rate (``update``)."""

    def __init__(
        self, config: HealthConfig | None = None, hull: HullResponse | None = None
    ) -> None:
        self.cfg = config or HealthConfig()
        self.hull = hull or HullResponse.of()
        self.efforts: dict[str, deque] = {}  # boat -> (t, Fx, Mz, u, r) while working
        self.unanswered: dict[str, float] = {}  # boat -> sim s its commands went unanswered
        self.last_heard: dict[str, float] = {}
        self.working: dict[str, bool] = {}
        self.poses: dict[str, deque] = {}  # boat -> (t, x, y, yaw) while working
        self.failed: dict[str, tuple[float, str]] = {}  # boat -> (sim s noticed, why)

    def heard(self, boat: str, now: float, working: bool) -> None:
        """A follower status from ``boat`` at ``now``; ``working``: it is following its path
        (not paused, held, done or idle)."""
        self.last_heard[boat] = now
        if not working:
            self.poses.pop(boat, None)
            self.efforts.pop(boat, None)
            self.unanswered.pop(boat, None)
        self.working[boat] = working

    def due(self, boat: str) -> None:
        """``boat`` should be working from now (its scheduled start): a follower that died
        while it was held is noticed as soon as its status is overdue."""
        if boat in self.last_heard:
            self.working[boat] = True

    def pose(self, boat: str, now: float, x: float, y: float, yaw: float) -> None:
        """Where ``boat`` is (its odometry) at ``now``."""
        if self.working.get(boat):
            track = self.poses.setdefault(boat, deque())
            track.append((now, x, y, yaw))
            while track and now - track[0][0] > 2.0 * self.cfg.stall_s:
                track.popleft()

    def effort(self, boat: str, now: float, fx: float, mz: float, u: float, r: float) -> None:
        """The follower's command at ``now`` (surge force N, yaw moment N m, base_link) with the
        hull's velocity then (surge m/s, yaw rate rad/s: its odometry)."""
        if self.working.get(boat):
            track = self.efforts.setdefault(boat, deque())
            track.append((now, fx, mz, u, r))
            while track and now - track[0][0] > 2.0 * self.cfg.effort_s:
                track.popleft()

    def response(self, boat: str, now: float) -> list[tuple[int, float, float]] | None:
        """``HullResponse.ratios`` of ``boat``'s last ``effort_s`` s; None while there is too
        little to judge."""
        track = self.efforts.get(boat)
        if not track or now - track[0][0] < self.cfg.effort_s:
            return None
        window = np.array([e for e in track if now - e[0] <= self.cfg.effort_s + 1e-9])
        if len(window) < 3:
            return None
        return self.hull.ratios(*window.T)

    def update(self, now: float) -> list[tuple[str, str]]:
        """Boats noticed failed now: (boat, why); each boat once."""
        out = []
        for boat, working in self.working.items():
            if boat in self.failed or not working:
                continue
            why = self._why(boat, now)
            if why:
                self.failed[boat] = (now, why)
                out.append((boat, why))
        return out

    def _why(self, boat: str, now: float) -> str:
        quiet = now - self.last_heard[boat]
        if quiet > self.cfg.stale_s:
            return f"no follower status for {quiet:.1f} s (follower gone)"
        axes = self.response(boat, now)
        # Every judged axis unanswered, and on one of them more push missing than the weather
        # takes (a boat slowing into a turn commands little surge: its yaw alone then tells).
        unanswered = (
            bool(axes)
            and all(gain < self.cfg.effort_ratio for _, gain, _ in axes)
            and any(missing > EXTERNAL[axis] for axis, _, missing in axes)
        )
        if not unanswered:
            self.unanswered.pop(boat, None)
        elif now - self.unanswered.setdefault(boat, now) >= EFFORT_HOLD_S - 1e-9:
            _, gain, missing = max(axes, key=lambda a: a[2] / EXTERNAL[a[0]])
            return (
                f"the hull does not answer its commands: {100.0 * gain:.0f} % of the commanded "
                f"push in {self.cfg.effort_s:g} s, {missing:.1f} missing, for "
                f"{EFFORT_HOLD_S:g} s (thrusters?)"
            )
        track = self.poses.get(boat)
        if not track or now - track[0][0] < self.cfg.stall_s:
            return ""
        window = [p for p in track if now - p[0] <= self.cfg.stall_s + 1e-9]
        _, x0, y0, yaw0 = window[0]
        moved = max(math.hypot(x - x0, y - y0) for _, x, y, _ in window)
        turned = max(abs(math.atan2(math.sin(a - yaw0), math.cos(a - yaw0))) for *_, a in window)
        if moved < self.cfg.stall_m and turned < self.cfg.stall_rad:
            return (
                f"no progress while commanded: {moved:.2f} m, {math.degrees(turned):.0f} deg "
                f"in {self.cfg.stall_s:g} s (thrusters?)"
            )
        return ""
