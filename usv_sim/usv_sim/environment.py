"""The lake around the hull: water current, wind with gusts, short waves and bounded Gaussian
disturbances (thesis 5.1).

Everything here is a plain function of sim time or a seeded random process; nothing imports
rclpy. Vectors in ``map`` (ENU) unless said otherwise.

Gusts (``GustProcess``): the wind speed and the direction it blows toward each wander about
their means as independent first-order Gauss-Markov processes (Ornstein-Uhlenbeck), the
simplest turbulence model with a stated spectrum::

    dg = -g / T dt + sigma sqrt(2 / T) dW,      S_g(omega) = 2 sigma^2 T / (1 + (omega T)^2)

(two-sided, (m/s)^2 / (rad/s) for the speed). ``sigma`` is the gust standard deviation and
``T`` the correlation time; near the surface of a small lake T ~ L / U with an integral length
L of a few tens of metres (Davenport and Harris spectra have the same -2 high-frequency slope
once the boat is much smaller than L). Sampled exactly (``g' = phi g + sigma sqrt(1 - phi^2) n``,
``phi = exp(-h / T)``) every ``gust_sample_period`` and held in between.

Short waves (``ShortWaves``): wind chop on a lake has periods of 0.5-2 s. Their first-order
force on the hull is periodic: the sum of ``len(wave_frequencies)`` sinusoids (Hz) with seeded
phases, acting along the direction the waves travel (the mean wind's), projected into
base_link by the hull's heading, plus a yaw moment of the same frequencies with its own phases.
Each component has amplitude ``amplitude / n``, so the sum never exceeds the stated amplitude.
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
        default=270.0,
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
    gust_speed_std: float = field(
        default=0.0, metadata={"doc": "standard deviation of the gusts' wind speed, m/s (0 = off)"}
    )
    gust_time_constant: float = field(
        default=8.0, metadata={"doc": "correlation time of the gust speed (Gauss-Markov), s"}
    )
    gust_direction_std: float = field(
        default=0.0, metadata={"doc": "standard deviation of the wind direction, rad (0 = off)"}
    )
    gust_direction_time_constant: float = field(
        default=20.0, metadata={"doc": "correlation time of the wind direction, s"}
    )
    gust_sample_period: float = field(
        default=0.1, metadata={"doc": "gusts are sampled and held this long, s (multiple of dt)"}
    )
    wave_force_amplitude: float = field(
        default=0.0,
        metadata={"doc": "peak wave force along the wave direction (base_link projection), N"},
    )
    wave_moment_amplitude: float = field(default=0.0, metadata={"doc": "peak wave yaw moment, N m"})
    wave_frequencies: tuple[float, ...] = field(
        default=(0.6, 1.0, 1.6),
        metadata={"doc": "frequencies of the wave components, Hz (each in [0.5, 2])"},
    )

    def __post_init__(self) -> None:
        for name, n in (
            ("current_velocity", 2),
            ("current_variation", 2),
            ("disturbance_std", 3),
            ("disturbance_bound", 3),
        ):
            object.__setattr__(self, name, _floats(name, getattr(self, name), n))
        freqs = tuple(float(f) for f in np.asarray(self.wave_frequencies, dtype=float).reshape(-1))
        if not freqs or not all(0.5 <= f <= 2.0 for f in freqs):
            raise ValueError(f"wave_frequencies must be 1+ values in [0.5, 2] Hz, got {freqs}")
        object.__setattr__(self, "wave_frequencies", freqs)
        for name in (
            "gust_speed_std", "gust_time_constant", "gust_direction_std",
            "gust_direction_time_constant", "gust_sample_period", "wave_force_amplitude",
            "wave_moment_amplitude",
        ):  # fmt: skip
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {value}")
            object.__setattr__(self, name, value)
        for name in ("gust_time_constant", "gust_direction_time_constant", "gust_sample_period"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"{name} must be > 0 s, got {getattr(self, name)}")
        if self.gust_direction_std > math.pi / 2:
            raise ValueError(
                f"gust_direction_std must be <= pi/2 rad, got {self.gust_direction_std}"
            )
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
        toward = self.wind_toward
        return (self.wind_speed * math.cos(toward), self.wind_speed * math.sin(toward))

    @property
    def wind_toward(self) -> float:
        """Map angle (rad from +x east, CCW) the mean wind blows toward (from wind_from_deg)."""
        return math.radians(270.0 - self.wind_from_deg)

    @property
    def has_gusts(self) -> bool:
        return self.gust_speed_std > 0.0 or self.gust_direction_std > 0.0

    @property
    def has_waves(self) -> bool:
        return self.wave_force_amplitude > 0.0 or self.wave_moment_amplitude > 0.0


class GustProcess:
    """Wind speed and direction as two first-order Gauss-Markov processes about their means.

    ``sample(h)`` advances both by ``h`` seconds (exact discretisation) and returns the wind in
    map (m/s). The speed never goes below zero (a gust cannot reverse the wind; the clip bites
    only for sigma comparable with the mean).
    """

    def __init__(self, env: EnvironmentConfig, rng: np.random.Generator) -> None:
        self.env = env
        self._rng = rng
        # Start in the stationary distribution, not at the mean.
        self.speed_deviation = env.gust_speed_std * float(rng.normal())
        self.direction_deviation = env.gust_direction_std * float(rng.normal())

    @staticmethod
    def _advance(g: float, sigma: float, tau: float, h: float, n: float) -> float:
        phi = math.exp(-h / tau)
        return phi * g + sigma * math.sqrt(1.0 - phi * phi) * n

    def sample(self, h: float) -> tuple[float, float]:
        """Advance by ``h`` s; wind (east, north) m/s in map."""
        e = self.env
        n1, n2 = self._rng.normal(size=2).tolist()
        self.speed_deviation = self._advance(
            self.speed_deviation, e.gust_speed_std, e.gust_time_constant, h, n1
        )
        self.direction_deviation = self._advance(
            self.direction_deviation, e.gust_direction_std, e.gust_direction_time_constant, h, n2
        )
        return self.wind()

    def wind(self) -> tuple[float, float]:
        """Current wind (east, north) in map, m/s."""
        speed = max(0.0, self.env.wind_speed + self.speed_deviation)
        heading = self.env.wind_toward + self.direction_deviation
        return speed * math.cos(heading), speed * math.sin(heading)


class ShortWaves:
    """Periodic wave force and yaw moment (see the module docstring); phases from ``rng``."""

    def __init__(self, env: EnvironmentConfig, rng: np.random.Generator) -> None:
        n = len(env.wave_frequencies)
        self.omega = tuple(2.0 * math.pi * f for f in env.wave_frequencies)  # rad/s
        self.force_phase = tuple(rng.uniform(0.0, 2.0 * math.pi, n).tolist())
        self.moment_phase = tuple(rng.uniform(0.0, 2.0 * math.pi, n).tolist())
        self.force_amplitude = env.wave_force_amplitude / n  # N per component
        self.moment_amplitude = env.wave_moment_amplitude / n  # N m per component
        self.direction = env.wind_toward  # rad in map: waves travel with the mean wind

    def body_force(self, time: float, yaw: float) -> tuple[float, float, float]:
        """(surge N, sway N, yaw N m) in base_link at sim time ``time`` (s), heading ``yaw``."""
        force = sum(
            math.sin(w * time + p) for w, p in zip(self.omega, self.force_phase, strict=True)
        )
        moment = sum(
            math.sin(w * time + p) for w, p in zip(self.omega, self.moment_phase, strict=True)
        )
        force *= self.force_amplitude
        beta = self.direction - yaw  # wave direction seen from the hull
        return force * math.cos(beta), force * math.sin(beta), moment * self.moment_amplitude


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
