"""Put IMU and GPS samples back in stamp order before they reach the filter.

IMU and GPS arrive on separate subscriptions; a busy executor can hand the filter an IMU sample
stamped after a GPS fix it has not seen yet. The filter's lag compensation copes with a late fix,
but a fix applied after 0.1 s of integration moves yaw through the position-yaw correlation, and
on a loaded machine that happens hundreds of times a mission. A short hold restores the order:
a sample is released once a sample stamped ``delay`` s later has arrived, so the filter (and the
odometry) runs ``delay`` behind the newest data. Pure Python, no rclpy.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Iterator
from typing import Any


class ReorderBuffer:
    """Releases items in stamp order, ``delay`` seconds (of stamp time) behind the newest.

    Items whose stamp cannot be ordered (not finite, or beyond ``max_future`` of the reference
    clock) pass straight through, so that the filter's own checks reject them with a reason and
    they never hold back or poison the order of the good ones.

    >>> buf = ReorderBuffer(delay=0.1)
    >>> [x for _, x in buf.push(1.00, "imu a")], [x for _, x in buf.push(0.98, "gps")]
    ([], [])
    >>> [x for _, x in buf.push(1.12, "imu b")]
    ['gps', 'imu a']
    """

    def __init__(self, delay: float, max_future: float = math.inf) -> None:
        if not delay >= 0.0:
            raise ValueError(f"reorder delay must be >= 0 s, got {delay}")
        self.delay = delay
        self.max_future = max_future
        self._heap: list[tuple[float, int, Any]] = []
        self._count = itertools.count()  # stable order for equal stamps
        self._newest = -math.inf

    def __len__(self) -> int:
        return len(self._heap)

    def push(self, stamp: float, item: Any, now: float | None = None) -> Iterator[tuple[float, Any]]:
        """Add ``item`` stamped ``stamp`` (s); yield (stamp, item) pairs now due, in order.

        ``now``: the reference clock (s), for the ``max_future`` check; None skips it.
        """
        if not math.isfinite(stamp) or (now is not None and stamp > now + self.max_future):
            yield stamp, item
            return
        if self.delay == 0.0:
            yield stamp, item
            return
        heapq.heappush(self._heap, (stamp, next(self._count), item))
        self._newest = max(self._newest, stamp)
        limit = self._newest - self.delay
        while self._heap and self._heap[0][0] <= limit + 1e-12:
            s, _, it = heapq.heappop(self._heap)
            yield s, it

    def drain(self) -> Iterator[tuple[float, Any]]:
        """Everything still held, in order (e.g. at a clock reset)."""
        while self._heap:
            s, _, it = heapq.heappop(self._heap)
            yield s, it
        self._newest = -math.inf
