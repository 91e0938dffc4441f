"""The boat's recent poses, to place a sensor sample (a lidar scan) where the boat was at its
stamp. Pure Python, no ROS.

A scan is seen from the pose at its own stamp, not from the nearest odometry message: while the
boat turns at 0.5 rad/s, a pose 0.08 s off turns the shoreline 30 m away by 1.2 m, and an
avoidance layer that checks returns against the map then sees the shore as objects. On a loaded
machine the odometry of a scan's instant often arrives after the scan (the simulator's lockstep
lets the world run 0.1 s ahead of the estimate), so :meth:`PoseHistory.pose_at` interpolates
between the two poses around the stamp and says when the stamp is still ahead of the newest
pose (the caller keeps the sample until odometry reaches it).

Poses are (x m, y m, yaw rad) in the map frame (REP-105), stamps in s of the clock the odometry
carries.
"""

from __future__ import annotations

import bisect
import math
from collections import deque

#: What :meth:`PoseHistory.pose_at` says of a stamp it cannot place yet.
AHEAD = "ahead"


class PoseHistory:
    """The last ``size`` poses in stamp order (:meth:`add` refuses one older than the newest).

    >>> h = PoseHistory()
    >>> h.add(1.0, 0.0, 0.0, 0.0); h.add(1.1, 1.0, 0.0, 0.2)
    >>> [round(v, 6) for v in h.pose_at(1.05)]
    [0.5, 0.0, 0.1]
    >>> h.pose_at(1.2)
    'ahead'
    >>> h.pose_at(0.5) is None  # older than the history
    True
    """

    def __init__(self, size: int = 100, max_gap: float = 0.25) -> None:
        """``max_gap`` (s): two poses further apart are not interpolated between (an odometry
        outage: the boat may have done anything in between)."""
        if size < 2 or not max_gap > 0.0:
            raise ValueError(f"size must be >= 2 and max_gap > 0 s, got {size}, {max_gap}")
        self.max_gap = max_gap
        self._stamps: deque[float] = deque(maxlen=size)
        self._poses: deque[tuple[float, float, float]] = deque(maxlen=size)

    def __len__(self) -> int:
        return len(self._stamps)

    @property
    def newest_stamp(self) -> float | None:
        return self._stamps[-1] if self._stamps else None

    def add(self, stamp: float, x: float, y: float, yaw: float) -> bool:
        """Append a pose; False (not added) if ``stamp`` is not finite or older than the newest."""
        if not math.isfinite(stamp) or (self._stamps and stamp < self._stamps[-1]):
            return False
        if self._stamps and stamp == self._stamps[-1]:
            self._poses[-1] = (x, y, yaw)
            return True
        self._stamps.append(stamp)
        self._poses.append((x, y, yaw))
        return True

    def clear(self) -> None:
        self._stamps.clear()
        self._poses.clear()

    def pose_at(self, stamp: float) -> tuple[float, float, float] | str | None:
        """The pose (x, y, yaw) at ``stamp``, interpolated between the poses around it (yaw the
        short way round); :data:`AHEAD` if ``stamp`` is newer than the newest pose; None if it
        is older than the oldest, or falls in a gap longer than ``max_gap``."""
        stamps = self._stamps
        if not stamps or not math.isfinite(stamp):
            return None
        if stamp > stamps[-1]:
            return AHEAD
        i = bisect.bisect_left(stamps, stamp)
        if stamps[i] == stamp:
            return self._poses[i]
        if i == 0:
            return None
        t0, t1 = stamps[i - 1], stamps[i]
        if t1 - t0 > self.max_gap:
            return None
        (x0, y0, a0), (x1, y1, a1) = self._poses[i - 1], self._poses[i]
        f = (stamp - t0) / (t1 - t0)
        turn = math.remainder(a1 - a0, math.tau)
        yaw = math.remainder(a0 + f * turn, math.tau)
        return (x0 + f * (x1 - x0), y0 + f * (y1 - y0), yaw)
