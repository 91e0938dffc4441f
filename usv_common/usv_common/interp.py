"""``numpy.interp`` for one point, in plain floats.

The simulator drains its battery at every 10 ms physics step and the Teensy bridge maps four
forces to pulses at every command: there numpy's per-call cost (array conversion, dispatch)
was most of the work for a 9-point table. Same arithmetic as numpy's (bit for bit on finite
input: tests/usv_common/test_interp.py). Pure module.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence


def interp(x: float, xp: Sequence[float], fp: Sequence[float]) -> float:
    """``float(numpy.interp(x, xp, fp))`` for a scalar ``x``; ``xp`` increasing, len >= 1."""
    last = len(xp) - 1
    if x > xp[last]:
        return float(fp[last])
    if x < xp[0]:
        return float(fp[0])
    if x == xp[last]:
        return float(fp[last])
    if math.isnan(x):
        return math.nan
    j = bisect.bisect_right(xp, x) - 1
    if xp[j] == x:
        return float(fp[j])
    slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
    value = slope * (x - xp[j]) + fp[j]
    if math.isnan(value):
        value = slope * (x - xp[j + 1]) + fp[j + 1]
        if math.isnan(value) and fp[j] == fp[j + 1]:
            value = fp[j]
    return float(value)
