"""Thruster force (N) -> ESC pulse width (microseconds): the per-thruster calibration curve.

A Blue Robotics Basic ESC reads a 1100-1900 us servo pulse, 1500 us = stop. Around neutral it has
a deadband (about +-25 us) where the motor does not turn, so the smallest nonzero force must map
to a pulse just outside it, not into it. Propellers push less in reverse than forward, so each
direction has its own curve.

A curve direction is a calibration table of (force, pulse) points measured on a thrust stand:
forces strictly increasing from 0 N, pulses strictly moving away from neutral. The first point
(0 N, the deadband edge) is where the motor starts to push. Between points the pulse is linear
in force; a zero force (``|f| <= zero_force``) is exactly neutral.

Forces are first clamped to the vehicle's thrust limits (usv_common.vehicle): a clamp is reported,
never silent. Pure module: no rclpy.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from usv_common.interp import interp
from usv_common.vehicle import DEFAULT_VEHICLE, VehicleModel

PULSE_NEUTRAL_US = 1500
PULSE_MIN_US = 1100
PULSE_MAX_US = 1900


@dataclass(frozen=True)
class CurveTable:
    """One direction of a thruster curve: force magnitudes (N, increasing from 0) -> pulses (us).

    ``pulse`` moves away from neutral monotonically (increasing for forward, decreasing for
    reverse); ``pulse[0]`` is the deadband edge.
    """

    force: tuple[float, ...]
    pulse: tuple[float, ...]

    def __post_init__(self) -> None:
        f = np.asarray(self.force, dtype=float)
        p = np.asarray(self.pulse, dtype=float)
        if f.ndim != 1 or f.size < 2 or f.size != p.size:
            raise ValueError(
                f"curve needs >= 2 (force, pulse) points of equal count, got {f.size} and {p.size}"
            )
        if not (np.all(np.isfinite(f)) and np.all(np.isfinite(p))):
            raise ValueError("curve points must be finite")
        if f[0] != 0.0 or np.any(np.diff(f) <= 0.0):
            raise ValueError(
                f"curve forces must start at 0 N and strictly increase, got {f.tolist()}"
            )
        offset = p - PULSE_NEUTRAL_US
        if not (np.all(offset > 0) or np.all(offset < 0)):
            raise ValueError(f"curve pulses must all lie on one side of neutral, got {p.tolist()}")
        if np.any(np.diff(np.abs(offset)) <= 0.0):
            raise ValueError(f"curve pulses must move strictly away from neutral, got {p.tolist()}")
        if p.min() < PULSE_MIN_US or p.max() > PULSE_MAX_US:
            raise ValueError(f"curve pulses must lie in [{PULSE_MIN_US}, {PULSE_MAX_US}] us")

    @property
    def max_force(self) -> float:
        """Largest force of the table (N)."""
        return float(self.force[-1])

    @property
    def is_forward(self) -> bool:
        return self.pulse[0] > PULSE_NEUTRAL_US

    def pulse_at(self, magnitude: float) -> float:
        """Pulse (us) of a force magnitude (N) in [0, max_force]."""
        return interp(magnitude, self.force, self.pulse)

    def force_at(self, pulse: float) -> float:
        """Force magnitude (N) of a pulse on this table's side; 0 inside the deadband."""
        offset = abs(pulse - PULSE_NEUTRAL_US)
        offsets = np.abs(np.asarray(self.pulse) - PULSE_NEUTRAL_US)
        return float(np.interp(offset, offsets, self.force, left=0.0))


def sqrt_law_table(
    max_force: float, deadband_us: float, end_pulse_us: float, points: int = 9
) -> CurveTable:
    """A table from the propeller law thrust ~ rpm^2 ~ (pulse - deadband edge)^2.

    A stand-in for a thrust-stand calibration: ``force = max_force * s^2`` where ``s`` runs from
    0 at the deadband edge to 1 at ``end_pulse_us``.
    """
    sign = 1.0 if end_pulse_us > PULSE_NEUTRAL_US else -1.0
    edge = PULSE_NEUTRAL_US + sign * deadband_us
    s = np.linspace(0.0, 1.0, points)
    return CurveTable(
        tuple(float(v) for v in max_force * s**2),
        tuple(float(round(v, 3)) for v in edge + (end_pulse_us - edge) * s),
    )


@dataclass(frozen=True)
class ThrusterCurve:
    """Force (N) <-> pulse (us) of one thruster: a forward and a reverse table.

    ``inverted``: the ESC/motor is wired or propped so that pulses above neutral push backwards;
    the pulse is mirrored about neutral after the tables.
    """

    forward: CurveTable
    reverse: CurveTable
    inverted: bool = False
    zero_force: float = 1e-3  # N: at or below this magnitude the thruster is stopped (neutral)

    def __post_init__(self) -> None:
        if not self.forward.is_forward:
            raise ValueError("forward curve pulses must lie above neutral (1500 us)")
        if self.reverse.is_forward:
            raise ValueError("reverse curve pulses must lie below neutral (1500 us)")
        if not self.zero_force >= 0.0:
            raise ValueError(f"zero_force must be >= 0 N, got {self.zero_force}")

    def pulse(self, force: float) -> int:
        """Pulse (us, integer) of a force (N) already within the table ranges."""
        if abs(force) <= self.zero_force:
            return PULSE_NEUTRAL_US
        table = self.forward if force > 0.0 else self.reverse
        offset = table.pulse_at(min(abs(force), table.max_force)) - PULSE_NEUTRAL_US
        # Nearest microsecond, but never rounded back into the deadband.
        edge = math.ceil(abs(table.pulse[0] - PULSE_NEUTRAL_US) - 1e-9)
        magnitude = max(round(abs(offset)), edge)
        sign = 1 if (offset > 0) != self.inverted else -1
        return PULSE_NEUTRAL_US + sign * magnitude

    def force(self, pulse: float) -> float:
        """Force (N) the thruster makes at a pulse (us): the inverse curve (0 in the deadband)."""
        if self.inverted:
            pulse = 2 * PULSE_NEUTRAL_US - pulse
        if pulse > PULSE_NEUTRAL_US:
            return self.forward.force_at(pulse)
        if pulse < PULSE_NEUTRAL_US:
            return -self.reverse.force_at(pulse)
        return 0.0


@dataclass(frozen=True)
class PwmFrame:
    """Pulses of every thruster (us) and which commanded forces were clamped."""

    pulse_us: tuple[int, ...]
    clamped: tuple[bool, ...]


class CommandError(ValueError):
    """A thruster command that cannot be mapped (wrong length, not finite)."""


class PwmMapper:
    """Maps a force vector (N, usv_common.vehicle thruster order) to pulses, clamping to limits.

    The limits are the vehicle's (``max_forward_thrust``, ``max_reverse_thrust``), narrowed to a
    curve's table range if the table ends earlier.
    """

    def __init__(self, curves: Sequence[ThrusterCurve], vehicle: VehicleModel = DEFAULT_VEHICLE):
        if len(curves) != vehicle.thruster_count:
            raise ValueError(
                f"need one curve per thruster ({vehicle.thruster_count}), got {len(curves)}"
            )
        self.curves = tuple(curves)
        self.upper = np.array(
            [min(vehicle.max_forward_thrust, c.forward.max_force) for c in curves]
        )
        self.lower = -np.array(
            [min(vehicle.max_reverse_thrust, c.reverse.max_force) for c in curves]
        )
        self._lower, self._upper = tuple(self.lower.tolist()), tuple(self.upper.tolist())

    @property
    def neutral(self) -> PwmFrame:
        n = len(self.curves)
        return PwmFrame((PULSE_NEUTRAL_US,) * n, (False,) * n)

    def map(self, force: Sequence[float]) -> PwmFrame:
        """Pulses of ``force`` (N per thruster). Raises CommandError on a malformed command."""
        # Plain floats: at every command numpy's per-call cost was most of the mapping's.
        f = np.asarray(force, dtype=float)
        if f.shape != (len(self.curves),):
            raise CommandError(f"expected {len(self.curves)} thruster forces, got {f.size}")
        values = f.tolist()
        if not all(math.isfinite(v) for v in values):
            raise CommandError(f"thruster forces must be finite, got {values}")
        limited = [
            min(max(v, lo), hi) for v, lo, hi in zip(values, self._lower, self._upper, strict=True)
        ]
        clamped = tuple(a != b for a, b in zip(limited, values, strict=True))
        pulses = tuple(c.pulse(v) for c, v in zip(self.curves, limited, strict=True))
        return PwmFrame(pulses, clamped)
