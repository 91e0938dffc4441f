"""The lake around the hull: water current, wind and bounded Gaussian disturbances (thesis 5.1).

Everything here is a plain function of sim time or a seeded random process; nothing imports
rclpy. Vectors in ``map`` (ENU) unless said otherwise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

#: Air density at 20 deg C, sea level (kg/m^3), for the wind force.
AIR_DENSITY = 1.204


def _floats(name: str, value, length: int) -> tuple[float, ...]:
    """``value`` as a tuple of ``length`` finite floats, or ValueError naming ``name``."""
    try:
        out = tuple(float(v) for v in np.asarray(value, dtype=float).reshape(-1))
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {length} numbers, got {value!r}") from None
    if len(out) != length:
        raise ValueError(f"{name} must have {length} elements, got {len(out)}")
    if not all(math.isfinite(v) for v in out):
        raise ValueError(f"{name} must be finite, got {out}")
    return out


@dataclass(frozen=True)
class EnvironmentConfig:
    """Current, wind and disturbance acting on the hull.

    The disturbance follows thesis eq. 5.1-5.2: generalised forces ``delta = (delta_x, delta_y,
    delta_psi)`` added in base_link (eq. 5.1 adds them to the body-frame inputs u_x, u_y), each
    drawn from a Gaussian of standard deviation ``disturbance_std`` truncated to
    ``+-disturbance_bound`` and held for ``disturbance_period`` seconds (sample and hold: a force
    redrawn every 0.01 s step would be white noise the hull's inertia filters to nothing).
    """

    current_velocity: tuple[float, float] = field(
        default=(0.0, 0.0), metadata={"doc": "mean water current in map (east, north), m/s"}
    )
    current_variation: tuple[float, float] = field(
        default=(0.0, 0.0),
        metadata={"doc": "amplitude of the slow sinusoidal current variation (east, north), m/s"},
    )
    current_period: float = field(
        default=300.0, metadata={"doc": "period of the current variation, s (>= 10)"}
    )
    wind_speed: float = field(default=0.0, metadata={"doc": "wind speed over the lake, m/s"})
    wind_from_deg: float = field(
        default=0.0,
        metadata={
            "doc": "compass direction the wind blows FROM, deg clockwise from north, as a "
            "weather report gives it (270 = a west wind, blowing toward +x, east)"
        },
    )
    disturbance_std: tuple[float, float, float] = field(
        default=(0.0, 0.0, 0.0),
        metadata={"doc": "std of the Gaussian disturbance (surge N, sway N, yaw N m), base_link"},
    )
    disturbance_bound: tuple[float, float, float] = field(
        default=(0.0, 0.0, 0.0),
        metadata={"doc": "bound of the disturbance (surge N, sway N, yaw N m); >= std/2 if std>0"},
    )
    disturbance_period: float = field(
        default=0.2, metadata={"doc": "hold time of one disturbance draw, s (multiple of dt)"}
    )

    def __post_init__(self) -> None:
        for name, n in (
            ("current_velocity", 2),
            ("current_variation", 2),
            ("disturbance_std", 3),
            ("disturbance_bound", 3),
        ):
            object.__setattr__(self, name, _floats(name, getattr(self, name), n))
        for name in ("current_period", "wind_speed", "wind_from_deg", "disturbance_period"):
            value = float(getattr(self, name))
            if not math.isfinite(value):
                raise ValueError(f"{name} must be finite, got {value}")
            object.__setattr__(self, name, value)
        if self.wind_speed < 0.0:
            raise ValueError(f"wind_speed must be >= 0 m/s, got {self.wind_speed}")
        if self.current_period < 10.0:
            raise ValueError(
                f"current_period must be >= 10 s (a slowly varying current), got "
                f"{self.current_period}"
            )
        if self.disturbance_period <= 0.0:
            raise ValueError(f"disturbance_period must be > 0 s, got {self.disturbance_period}")
        for axis, (std, bound) in enumerate(
            zip(self.disturbance_std, self.disturbance_bound, strict=True)
        ):
            if std < 0.0 or bound < 0.0:
                raise ValueError(f"disturbance std and bound must be >= 0 (axis {axis})")
            if std > 0.0 and bound < 0.5 * std:
                raise ValueError(
                    f"disturbance_bound[{axis}] = {bound} must be >= half its std {std}"
                )

    def current_at(self, time: float) -> tuple[float, float]:
        """Water velocity in map (m/s) at sim time ``time`` (s)."""
        phase = math.sin(2.0 * math.pi * time / self.current_period)
        return (
            self.current_velocity[0] + self.current_variation[0] * phase,
            self.current_velocity[1] + self.current_variation[1] * phase,
        )

    @property
    def wind_velocity(self) -> tuple[float, float]:
        """Air velocity in map (m/s): ``wind_speed`` from ``wind_from_deg``.

        >>> west_wind = EnvironmentConfig(wind_speed=5.0, wind_from_deg=270.0)
        >>> [round(v, 9) for v in west_wind.wind_velocity]  # blows toward +x, east
        [5.0, 0.0]
        """
        toward = math.radians(270.0 - self.wind_from_deg)  # map angle, from +x (east) CCW
        return (self.wind_speed * math.cos(toward), self.wind_speed * math.sin(toward))


class BoundedGaussian:
    """Independent per-axis Gaussian draws truncated to ``[-bound, bound]`` (rejection sampling).

    The truncation keeps the density's shape inside the bound (clipping would pile mass on the
    bound). An axis with std 0 is always 0.
    """

    def __init__(self, std, bound, rng: np.random.Generator) -> None:
        self.std = np.asarray(std, dtype=float)
        self.bound = np.asarray(bound, dtype=float)
        if self.std.shape != self.bound.shape:
            raise ValueError("std and bound must have the same shape")
        self._rng = rng

    def sample(self) -> np.ndarray:
        """One draw (same shape as std)."""
        out = self._rng.normal(0.0, 1.0, self.std.shape) * self.std
        for _ in range(50):  # acceptance >= 38 % per try (bound >= std / 2)
            bad = np.abs(out) > self.bound
            if not bad.any():
                return out
            out[bad] = self._rng.normal(0.0, 1.0, int(bad.sum())) * self.std[bad]
        return np.clip(out, -self.bound, self.bound)  # probability < 1e-10


def truncated_normal_std(std: float, bound: float) -> float:
    """Standard deviation (same unit) of N(0, std^2) truncated to [-bound, bound]."""
    if std == 0.0:
        return 0.0
    a = bound / std
    pdf = math.exp(-0.5 * a * a) / math.sqrt(2.0 * math.pi)
    mass = math.erf(a / math.sqrt(2.0))
    return std * math.sqrt(1.0 - 2.0 * a * pdf / mass)
