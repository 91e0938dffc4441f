"""The area a candidate covering is judged on: the yardstick's swept fraction near a piece.

Map frame, m^2. The yardstick (``../shared/yardstick/eval_plan.py``) divides the cleanable area
a path sweeps (buffered by w/2, flat caps) by the *reachable* cleanable area (the cleanable
area eroded by the safety distance and grown by w/2). So what a path sweeps of the cleanable
area beyond the reachable one counts too: a lane that runs to a target's open-water edge sweeps
the band the safety distance takes off the reachable area. The planner's choice
(``candidates.choose``) and spurs (``spurs.add_spurs``) measure coverage the same way, so that
a covering the yardstick accepts is never passed over for one with more turns.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, eq=False)
class NearArea:
    """``reach``: the reachable area near a piece (the denominator); ``clean``: the cleanable
    area near it (what a sweep of it counts for). A plain geometry stands for both."""

    reach: object
    clean: object


def near_parts(near) -> tuple[object, object]:
    """(reach, clean) of a :class:`NearArea` or of a plain geometry (both the same)."""
    if isinstance(near, NearArea):
        return near.reach, near.clean
    return near, near


def swept_share(swept, near) -> float:
    """The yardstick's fraction: area of ``swept`` inside the cleanable part over the reachable
    part's area (1.0 when nothing is reachable); may exceed 1."""
    reach, clean = near_parts(near)
    if reach.is_empty or reach.area <= 0:
        return 1.0
    return float(swept.intersection(clean).area / reach.area)
