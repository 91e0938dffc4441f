"""Which boats of a fleet have failed (pure): the coordinator's watch over its boats.

A boat has failed when, while it has work (its share not finished, not held by the schedule
or paused by the give-way rule), either
- its follower has gone quiet: no ``follower/status`` for ``stale_s`` s (the follower
  killed, its machine down; the bridge's failsafe puts its PWM to neutral), or
- it does not progress while commanded: in ``stall_s`` s it neither moved ``stall_m`` m nor
  turned ``stall_rad`` (a thruster failure, a fouled propeller).
A boat that failed stays failed (its share is given to the others once, ``usv_planner.fleet
.reshare_failed``). Times are sim s (the coordinator's clock), positions map m.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

STALE_S = 2.0  # the follower publishes its status at its control rate (20 Hz)
STALL_S = 3.0
STALL_M = 0.3
STALL_RAD = 0.3


@dataclass(frozen=True)
class HealthConfig:
    stale_s: float = STALE_S
    stall_s: float = STALL_S
    stall_m: float = STALL_M
    stall_rad: float = STALL_RAD

    def __post_init__(self) -> None:
        values = (self.stale_s, self.stall_s, self.stall_m, self.stall_rad)
        if not all(math.isfinite(v) and v > 0.0 for v in values):
            raise ValueError(f"every failure threshold must be > 0, got {values}")


class FailureWatch:
    """Feed it what the coordinator hears (``heard``) and ask it at its rule rate (``update``)."""

    def __init__(self, config: HealthConfig | None = None) -> None:
        self.cfg = config or HealthConfig()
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
