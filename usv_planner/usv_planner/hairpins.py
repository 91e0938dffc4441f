"""Hairpins: short legs at heading reversals, found and mended (map frame, m).

A path's *corners* are its vertices that turn by at least ``LEG_BEND_DEG`` (the smaller bends
of a jagged boundary do not end a leg); its *legs* are the runs between consecutive corners and
the path's ends. A *hairpin* is a leg shorter than the vehicle's ``min_reversal_leg``
(``usv_common.vehicle``: one hull length) that has a reversal at one of its corners (a turn of
at least ``turns.REVERSAL_DEG``, the yardstick's angle) or across it (its corners and the bends
between them turn that much together): the boat, still turning from one corner, cannot line up
with the leg before it stops and turns round at the other (the follower circled at the paper
lake's 0.35 m leg into a lane that starts the other way).

``mend_hairpins`` removes them: the short leg goes together with one of its corners (the
sharper first), a chord joining the neighbours, wherever that chord lies in free space; rounds
repeat until no hairpin is left or none can be mended. An excursion's tip on a jagged shore so
shrinks back along itself to its last leg of at least the minimum. Every round drops a point,
so the rounds end; with every chord free, no hairpin is left.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from usv_common.vehicle import DEFAULT_VEHICLE
from usv_planner.turns import REVERSAL_DEG

#: A vertex that turns by less than this (deg) does not end a leg.
LEG_BEND_DEG = 15.0
#: Consecutive points closer than this (m) are one point (legs shorter are no legs).
POINT_TOLERANCE = 1e-6
MIN_REVERSAL_LEG = DEFAULT_VEHICLE.min_reversal_leg


@dataclasses.dataclass(frozen=True)
class Hairpin:
    """A short leg at a reversal: ``start``, ``end`` indices into the path's points of the
    corners (or path ends) that bound it, its ``length`` (m) and the turns (deg, signed,
    counter-clockwise positive) at its two corners and across it."""

    start: int
    end: int
    length: float
    turn_start: float
    turn_end: float
    turn_across: float


def _distinct(points: np.ndarray) -> np.ndarray:
    """Indices of the points that differ from the previous kept point by more than
    ``POINT_TOLERANCE`` (the first point always kept)."""
    if len(points) == 0:
        return np.zeros(0, dtype=int)
    step = np.hypot(*np.diff(points, axis=0).T)
    return np.concatenate([[0], np.flatnonzero(step > POINT_TOLERANCE) + 1])


def _hairpins_of(pts: np.ndarray, min_leg: float) -> list[Hairpin]:
    """Hairpins of a polyline without repeated points (indices into ``pts``)."""
    n = len(pts)
    if n < 3:
        return []
    d = np.diff(pts, axis=0)
    length = np.hypot(d[:, 0], d[:, 1])
    heading = np.arctan2(d[:, 1], d[:, 0])
    turn = np.zeros(n)
    turn[1:-1] = np.degrees(np.angle(np.exp(1j * np.diff(heading))))
    bounds = np.concatenate([[0], np.flatnonzero(np.abs(turn) >= LEG_BEND_DEG), [n - 1]])
    bounds = np.unique(bounds)
    arc = np.concatenate([[0.0], np.cumsum(length)])
    cum_turn = np.cumsum(turn)
    a, b = bounds[:-1], bounds[1:]
    leg = arc[b] - arc[a]
    across = cum_turn[b] - cum_turn[a] + turn[a]
    rev = (np.abs(turn[a]) >= REVERSAL_DEG) | (np.abs(turn[b]) >= REVERSAL_DEG)
    rev |= np.abs(across) >= REVERSAL_DEG
    hits = np.flatnonzero((leg < min_leg) & rev)
    return [
        Hairpin(
            int(a[k]),
            int(b[k]),
            float(leg[k]),
            float(turn[a[k]]),
            float(turn[b[k]]),
            float(across[k]),
        )
        for k in hits
    ]


def hairpins(points: np.ndarray, min_leg: float = MIN_REVERSAL_LEG) -> list[Hairpin]:
    """The hairpins (module doc) of the path ``points`` (N, 2) m, indices into ``points``."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    keep = _distinct(pts)
    out = _hairpins_of(pts[keep], min_leg)
    return [Hairpin(int(keep[h.start]), int(keep[h.end]), *dataclasses.astuple(h)[2:]) for h in out]


def _options(h: Hairpin, n: int) -> list[tuple[int, int, int, int]]:
    """Ways to mend hairpin ``h`` of an n-point polyline: (first, last) distinct points
    dropped and the chord (from, to) that replaces them, the sharper corner dropped first;
    the path's own ends stay."""
    drop_end = (h.start + 1, h.end, h.start, h.end + 1) if h.end < n - 1 else None
    drop_start = (h.start, h.end - 1, h.start - 1, h.end) if h.start > 0 else None
    order = [drop_end, drop_start]
    if abs(h.turn_start) > abs(h.turn_end):
        order.reverse()
    return [o for o in order if o is not None]


def mend_hairpins(
    points: np.ndarray,
    visible: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
    min_leg: float = MIN_REVERSAL_LEG,
) -> np.ndarray:
    """Which points of the path ``points`` (N, 2) m to keep so that it has no hairpin
    (module doc): a boolean mask, all True when there is none. ``visible(a, b)`` ((k, 2)
    arrays) says where a chord a -> b lies in free space (default: everywhere). A hairpin
    that no safe chord mends stays (``hairpins`` of the kept points still reports it)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    keep = np.ones(len(pts), dtype=bool)
    for _ in range(len(pts)):  # each round mends every hairpin that overlaps no other
        live = np.flatnonzero(keep)
        distinct = _distinct(pts[live])
        q = pts[live[distinct]]
        found = _hairpins_of(q, min_leg)
        mended, touched = False, -2  # the last point index a mend this round has moved
        for h in found:
            if h.start - 1 <= touched:
                continue  # overlaps one mended this round: seen again in the next
            for first, last, a, b in _options(h, len(q)):
                if visible is not None and not bool(visible(q[a][None], q[b][None])[0]):
                    continue
                stop = live[distinct[last + 1]] if last + 1 < len(q) else live[-1] + 1
                keep[live[distinct[first]] : stop] = False
                mended, touched = True, b
                break
        if not mended:
            break
    return keep


def reindex(keep: np.ndarray, index: int) -> int:
    """Where point ``index`` of a path went once only the ``keep`` points stay: the last
    kept point at or before it (a path's first point is always kept)."""
    return int(np.count_nonzero(keep[: index + 1])) - 1


__all__ = ["LEG_BEND_DEG", "MIN_REVERSAL_LEG", "Hairpin", "hairpins", "mend_hairpins", "reindex"]
