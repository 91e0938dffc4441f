"""Turns as the plan's users count them: heading reversals along a path.

A *reversal* is at least ``REVERSAL_DEG`` of heading change within ``REVERSAL_WINDOW`` x w of
arc length (w the lane spacing): one per U-turn between lanes, and also one per out-and-back
excursion at a lane end, or per spike of a turn that follows a jagged boundary. The path is
sampled every max(w/8, 5 cm) of arc length and scanned from its start; after a reversal the
scan resumes past it. This is the definition of the independent yardstick
(``../shared/yardstick/README.md``), implemented here so that the planner's choice between
candidate routes and its ``turns`` statistic count what the yardstick counts. Map frame, m.
"""

from __future__ import annotations

import math

import numpy as np

REVERSAL_DEG = 150.0
REVERSAL_WINDOW = 3.0  # lane spacings of arc


def _samples(points: np.ndarray, width: float) -> np.ndarray:
    """Points every length / n of arc (n = length // step), as the yardstick interpolates them;
    by linear interpolation over the cumulative arc length (GEOS's interpolation walks the line
    from its start for every sample: quadratic on a long path)."""
    seg = np.hypot(*np.diff(points, axis=0).T)
    keep = np.concatenate([[True], seg > 0.0])
    pts = points[keep]
    cum = np.concatenate([[0.0], np.cumsum(seg[seg > 0.0])])
    length = float(cum[-1])
    step = max(width / 8.0, 0.05)
    n = max(int(length / step), 2)
    at = np.arange(n + 1) * (length / n)
    return np.column_stack([np.interp(at, cum, pts[:, 0]), np.interp(at, cum, pts[:, 1])])


def count_reversals(points: np.ndarray, width: float) -> int:
    """Heading reversals (module doc) of the polyline ``points`` (N, 2) m for lane spacing w."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(pts) < 2 or not width > 0:
        return 0
    if float(np.hypot(*np.diff(pts, axis=0).T).sum()) <= 1e-9:
        return 0
    d = np.diff(_samples(pts, width), axis=0)
    step = np.hypot(d[:, 0], d[:, 1])
    keep = step > 1e-9
    h = np.unwrap(np.arctan2(d[keep, 1], d[keep, 0]))
    s = np.cumsum(step[keep])
    if len(h) < 2:
        return 0
    thr = math.radians(REVERSAL_DEG)
    win = REVERSAL_WINDOW * width
    end = np.searchsorted(s, s + win, side="right") - 1  # last j with s[j] - s[i] <= win
    # candidates: some heading in the window differs by >= thr (sliding extremes, superset)
    span = int(np.max(end - np.arange(len(h)))) + 1
    pad = np.concatenate([h, np.full(span, np.nan)])
    windows = np.lib.stride_tricks.sliding_window_view(pad, span + 1)[: len(h)]
    idx = np.arange(span + 1)[None, :]
    inside = idx <= (end - np.arange(len(h)))[:, None]
    vals = np.where(inside, windows, np.nan)
    with np.errstate(invalid="ignore"):
        dev = np.nanmax(np.abs(vals - h[:, None]), axis=1)
    candidate = np.flatnonzero(dev >= thr)
    turns, i, k = 0, 0, 0
    while k < len(candidate):
        i = max(i, int(candidate[k]))
        if candidate[k] < i:
            k += 1
            continue
        j = i
        found = False
        while j + 1 < len(h) and s[j + 1] - s[i] <= win:
            j += 1
            if abs(h[j] - h[i]) >= thr:
                found = True
                break
        if found:
            turns += 1
            i = j + 1
        else:
            i += 1
        k = int(np.searchsorted(candidate, i))
    return turns


def _signed(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Signed angle (rad) from direction u to direction v (..., 2); 0 where either is zero."""
    return np.arctan2(u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0], (u * v).sum(-1))


def junction_reverses(
    before: np.ndarray,
    first: np.ndarray,
    last: np.ndarray,
    length: np.ndarray,
    after: np.ndarray,
    width: float,
) -> np.ndarray:
    """Whether a transit joining two routes is a heading reversal as ``count_reversals``
    counts it, vectorised: ``before`` the heading the first route ends with, ``first`` and
    ``last`` the transit's first and last leg directions, ``length`` its length (m),
    ``after`` the heading the next route starts with (all (..., 2); a zero vector where there
    is none: the start or home). A reversal at either bend, or, on a transit shorter than the
    window, in the turning of both bends together (the net turn along the transit taken
    from its first leg to its last)."""
    thr = math.radians(REVERSAL_DEG)
    a1, a2 = _signed(before, first), _signed(last, after)
    bend = _signed(first, last)
    short = length < REVERSAL_WINDOW * width
    direct = np.abs(_signed(before, after)) >= thr
    rev = (np.abs(a1) >= thr) | (np.abs(a2) >= thr) | (short & (np.abs(a1 + bend + a2) >= thr))
    return np.where(length <= 1e-9, direct, rev)
