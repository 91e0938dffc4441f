"""The system-identification manoeuvre: open-loop thruster steps that excite every axis.

A list of ``Step`` (name, duration s, forces N per thruster in usv_common.vehicle order: T1
rear-left, T2 front-left, T3 front-right, T4 rear-right). With the thesis layout the patterns
below give pure motions (B = thruster matrix)::

    surge  s (1, 1, 1, 1)     Fx = 4 s cos(a)           Fy = Mz = 0
    sway   s (1, -1, 1, -1)   Fy = 4 s sin(a)           Fx = Mz = 0
    yaw    s (-1, -1, 1, 1)   Mz = 4 s T_z              Fx = Fy = 0

Each axis is driven at two or three levels (the drag's linear and quadratic parts), then left
to coast (drag against inertia, free of thruster gains and dead bands); each thruster is run
alone (its own gain), and a seeded random staircase ends the sequence (rich excitation of the
couplings). That is SHORT_SEQUENCE, 240 s: the hull travels up to ~25 m from the start. The
shipped one, LONG_SEQUENCE (1,172 s), adds long steady holds per axis and runs the hull ~60 m
out and back: on the boat, run it in open water at least 100 m across on a calm day, under RC
supervision (README, "System identification").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Step:
    """One step of the sequence: ``forces`` (N, vehicle order) held for ``duration`` s."""

    name: str
    duration: float
    forces: tuple[float, float, float, float]


def _pattern(name: str, duration: float, scale: float, signs: tuple[int, ...]) -> Step:
    return Step(name, duration, tuple(float(scale * s) for s in signs))  # type: ignore[arg-type]


SURGE, SWAY, YAW = (1, 1, 1, 1), (1, -1, 1, -1), (-1, -1, 1, 1)
IDLE = (0.0, 0.0, 0.0, 0.0)


def _random_staircase(seed: int, count: int, duration: float) -> list[Step]:
    rng = np.random.default_rng(seed)
    forces = rng.uniform(-3.0, 5.0, (count, 4)).round(2)
    return [Step(f"random {i + 1}", duration, tuple(map(float, f))) for i, f in enumerate(forces)]


#: The first sequence (240 s): each axis at two or three levels with coasts, each thruster
#: alone, a seeded random staircase.
SHORT_SEQUENCE: tuple[Step, ...] = (
    Step("settle", 3.0, IDLE),
    _pattern("surge slow", 10.0, 0.6, SURGE),
    _pattern("surge cruise", 10.0, 2.0, SURGE),
    _pattern("surge fast", 8.0, 5.0, SURGE),
    Step("coast (surge)", 8.0, IDLE),
    _pattern("surge reverse", 8.0, -2.5, SURGE),
    Step("coast (reverse)", 6.0, IDLE),
    _pattern("sway port slow", 8.0, 1.5, SWAY),
    _pattern("sway port", 8.0, 4.0, SWAY),
    Step("coast (sway)", 5.0, IDLE),
    _pattern("sway starboard", 8.0, -4.0, SWAY),
    Step("coast (sway back)", 5.0, IDLE),
    _pattern("yaw left slow", 8.0, 0.8, YAW),
    _pattern("yaw left", 8.0, 2.5, YAW),
    Step("coast (yaw)", 5.0, IDLE),
    _pattern("yaw right", 8.0, -2.0, YAW),
    Step("coast (yaw back)", 5.0, IDLE),
    Step("T1 alone", 6.0, (5.0, 0.0, 0.0, 0.0)),
    Step("coast (T1)", 4.0, IDLE),
    Step("T2 alone", 6.0, (0.0, 5.0, 0.0, 0.0)),
    Step("coast (T2)", 4.0, IDLE),
    Step("T3 alone", 6.0, (0.0, 0.0, 5.0, 0.0)),
    Step("coast (T3)", 4.0, IDLE),
    Step("T4 alone", 6.0, (0.0, 0.0, 0.0, 5.0)),
    Step("coast (T4)", 4.0, IDLE),
    Step("surge and turn", 8.0, (4.0, 4.0, 1.0, 1.0)),
    Step("surge and sway", 8.0, (4.0, 1.0, 4.0, 1.0)),
    *_random_staircase(21, 15, 2.0),
    Step("stop", 5.0, IDLE),
)


def _holds(axis: str, signs: tuple[int, ...], high: float, low: float) -> tuple[Step, ...]:
    """Long steady holds of one axis: ``high`` then ``low`` N per thruster, each way, with
    coasts. At steady speed thrust equals drag, so the holds' means pin the drag law with the
    lake's chop and the odometry's error averaged over 20-30 s; ``low`` is near 0.4 of the top
    speed, where the linear term is best told from the quadratic one."""
    steps: tuple[Step, ...] = ()
    for sign, way in ((1, "+"), (-1, "-")):
        steps += (
            _pattern(f"{axis} {way} hold high", 20.0, sign * high, signs),
            _pattern(f"{axis} {way} hold low", 30.0, sign * low, signs),
            Step(f"coast ({axis} {way} hold)", 10.0, IDLE),
        )
    return steps


#: The short sequence, then steady holds (3 x surge, 3 x sway, 2 x yaw; 16 min in all): the
#: chop (a random 0.4 N) sets how well a linear drag can be fitted, and only time at speed
#: averages it out (README, "System identification").
LONG_SEQUENCE: tuple[Step, ...] = (
    *SHORT_SEQUENCE[:-1],
    *3 * _holds("surge", SURGE, 6.0, 1.5),
    *3 * _holds("sway", SWAY, 6.0, 1.2),
    *2 * _holds("yaw", YAW, 3.0, 0.4),
    Step("stop", 5.0, IDLE),
)

#: The sequences by name (the manoeuvre node's ``sequence``, bench_identify's --manoeuvre).
SEQUENCES: dict[str, tuple[Step, ...]] = {"short": SHORT_SEQUENCE, "long": LONG_SEQUENCE}
DEFAULT_SEQUENCE = "long"  # better than "short" over tuning seeds 0-19 (README, session 10)
#: The sequence scripts/mission.sh --identify runs (and the README lists for the boat).
IDENTIFICATION_SEQUENCE: tuple[Step, ...] = SEQUENCES[DEFAULT_SEQUENCE]


def sequence_duration(sequence: tuple[Step, ...] = IDENTIFICATION_SEQUENCE) -> float:
    """Total time of a sequence (s)."""
    return float(sum(s.duration for s in sequence))


class ManoeuvrePlayer:
    """The forces of a sequence at a time since its start (zero before and after)."""

    def __init__(self, sequence: tuple[Step, ...] = IDENTIFICATION_SEQUENCE) -> None:
        if not sequence:
            raise ValueError("the manoeuvre sequence is empty")
        for s in sequence:
            if not (s.duration > 0.0 and len(s.forces) == 4):
                raise ValueError(f"step {s.name!r}: duration must be > 0 s and forces 4 values")
        self.sequence = sequence
        self.ends = np.cumsum([s.duration for s in sequence])
        self.duration = float(self.ends[-1])

    def step_at(self, elapsed: float) -> Step | None:
        """The step running ``elapsed`` s after the start, None outside the sequence."""
        if not 0.0 <= elapsed < self.duration:
            return None
        return self.sequence[int(np.searchsorted(self.ends, elapsed, side="right"))]

    def forces_at(self, elapsed: float) -> tuple[float, float, float, float]:
        """Thruster forces (N) at ``elapsed`` s after the start."""
        step = self.step_at(elapsed)
        return step.forces if step is not None else IDLE
