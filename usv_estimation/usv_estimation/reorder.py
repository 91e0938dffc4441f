"""Feed IMU and GPS to the filter in stamp order, with the IMU stream as the clock.

IMU and GPS arrive on separate subscriptions, each in order, but not in order with each other: a
busy executor (or a faster-than-real-time run, where 5 ms of wall time are 50 ms of sim time) can
hand the filter a fix stamped ahead of IMU samples it has not taken yet. The filter would then
predict to the fix without those samples and drop them as old: yaw error, then cross-track error.

:class:`ImuClockedMerge` fixes the order without delaying the estimate: an IMU sample passes at
once; a fix waits only until the IMU stream has reached its stamp. A fix that arrives behind the
IMU passes at once (the filter's lag compensation takes it). When the IMU falls silent (a fix
``max_hold`` s ahead of the newest IMU sample), held fixes pass, and fixes keep passing until
the IMU returns. Pure Python, no rclpy.
"""

from __future__ import annotations

import heapq
import itertools
import math
from typing import Any

#: An IMU stamp this far (s) behind the newest one is a clock reset (a bag replayed again).
CLOCK_RESET_S = 1.0


class ImuClockedMerge:
    """Orders (stamp, item) pairs of two streams: IMU (the clock) and fixes (held to it).

    Every method returns the (kind, stamp, item) triples now due, in the order to apply them;
    kind is "imu" or "fix". Stamps are seconds on one clock (message header stamps).

    >>> m = ImuClockedMerge(max_hold=0.5)
    >>> [k for k, _, _ in m.imu(0.99, "imu a")], m.fix(1.00, "gps")
    (['imu'], [])
    >>> [(k, x) for k, _, x in m.imu(1.01, "imu b")]
    [('fix', 'gps'), ('imu', 'imu b')]
    >>> [x for _, _, x in m.fix(0.95, "late gps")]  # behind the IMU: straight to the filter
    ['late gps']
    """

    def __init__(self, max_hold: float) -> None:
        if not max_hold > 0.0:
            raise ValueError(f"max_hold must be > 0 s, got {max_hold}")
        self.max_hold = max_hold
        self._held: list[tuple[float, int, Any]] = []
        self._count = itertools.count()  # stable order for equal stamps
        self._newest_imu = -math.inf
        self.held_max = 0  #: most fixes held at once (diagnostics)

    def __len__(self) -> int:
        return len(self._held)

    @property
    def newest_imu(self) -> float:
        """Stamp of the newest IMU sample seen (s); -inf before the first."""
        return self._newest_imu

    def imu(self, stamp: float, item: Any) -> list[tuple[str, float, Any]]:
        """An IMU sample: the fixes it has overtaken, then the sample, then fixes of its stamp."""
        if not math.isfinite(stamp):
            return [("imu", stamp, item)]  # the filter rejects it with a reason
        out: list[tuple[str, float, Any]] = []
        if stamp < self._newest_imu - CLOCK_RESET_S:
            out += self._release(math.inf)  # the old run's fixes go first; the filter restarts
            self._newest_imu = stamp
        out += self._release(stamp, strict=True)
        out.append(("imu", stamp, item))
        self._newest_imu = max(self._newest_imu, stamp)
        out += self._release(stamp)
        return out

    def fix(self, stamp: float, item: Any) -> list[tuple[str, float, Any]]:
        """A GPS fix: due now if the IMU has reached its stamp or is silent, else held."""
        if not math.isfinite(stamp) or stamp <= self._newest_imu:
            return [("fix", stamp, item)]
        if stamp - self._newest_imu > self.max_hold:  # no IMU to wait for
            return self._release(stamp) + [("fix", stamp, item)]
        heapq.heappush(self._held, (stamp, next(self._count), item))
        self.held_max = max(self.held_max, len(self._held))
        return []

    def expire(self, now: float) -> list[tuple[str, float, Any]]:
        """Fixes held more than ``max_hold`` behind the clock ``now`` (s): both streams stopped."""
        return self._release(now - self.max_hold)

    def _release(self, limit: float, strict: bool = False) -> list[tuple[str, float, Any]]:
        out = []
        while self._held and (self._held[0][0] < limit if strict else self._held[0][0] <= limit):
            s, _, it = heapq.heappop(self._held)
            out.append(("fix", s, it))
        return out
