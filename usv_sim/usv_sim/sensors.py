"""IMU and RTK GPS models: HullState -> samples with the conventions of sensor_msgs (no ROS types).

IMU (imu_link, axes = base_link FLU, at the centre of mass; REP-145): angular velocity (rad/s),
specific force including gravity (+9.81 m/s^2 on z when level), orientation as the Pixhawk's
attitude estimate reports it (ENU-referenced quaternion x, y, z, w). Errors: white noise per
sample plus a bias drawn at start-up that random-walks; the attitude carries white noise per
axis plus a constant heading offset (magnetometer error). Roll and pitch are zero (3-DOF hull).

GPS (gps_link, the antenna at the lever arm ``(antenna_x, antenna_y)`` in base_link): WGS84
fix of the ANTENNA (map -> geodetic through usv_common.geodesy), altitude = antenna height
above the datum plane. Modes: RTK fixed (2 cm), RTK float (decimetres), no fix; the horizontal
sigma and NavSatStatus code come from usv_common.gnss. Errors are a first-order Gauss-Markov
process per axis with the mode's sigma as stationary standard deviation (correlation time 0 =
white), because RTK float wanders rather than jitters. During a scheduled outage (or in
no-fix mode) a sample has STATUS_NO_FIX, NaN position and COVARIANCE_TYPE_UNKNOWN.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from usv_common.frames import body_to_map, rpy_to_quaternion
from usv_common.geodesy import LocalFrame
from usv_common.gnss import FIX_MODELS, FixQuality, NavSatStatusCode, horizontal_sigma
from usv_sim.dynamics import HullState

#: Standard gravity (m/s^2); the accelerometer reads +GRAVITY on z when level (REP-145).
GRAVITY = 9.80665

#: IMU noise rows drawn per numpy call.
NOISE_BLOCK = 1024

#: sensor_msgs/NavSatFix covariance_type values.
COVARIANCE_TYPE_UNKNOWN = 0
COVARIANCE_TYPE_DIAGONAL_KNOWN = 2

GPS_MODES = ("fixed", "float", "none")


def _intervals(name: str, flat) -> tuple[tuple[float, float], ...]:
    """A flat list ``[start1, end1, start2, end2, ...]`` (s) -> validated (start, end) pairs."""
    values = [float(v) for v in flat]
    if len(values) % 2:
        raise ValueError(f"{name} must list [start, end] pairs (even length), got {len(values)}")
    pairs = tuple((values[i], values[i + 1]) for i in range(0, len(values), 2))
    for start, end in pairs:
        if not (math.isfinite(start) and math.isfinite(end) and 0.0 <= start < end):
            raise ValueError(f"{name}: interval [{start}, {end}] must have 0 <= start < end")
    return pairs


def _in_any(t: float, intervals: tuple[tuple[float, float], ...]) -> bool:
    return any(start <= t < end for start, end in intervals)


def _check_nonnegative(obj, names: tuple[str, ...]) -> None:
    for name in names:
        value = float(getattr(obj, name))
        if not (math.isfinite(value) and value >= 0.0):
            raise ValueError(f"{name} must be finite and >= 0, got {value}")
        object.__setattr__(obj, name, value)


@dataclass(frozen=True)
class ImuConfig:
    """Pixhawk 6X IMU as the stack sees it (rates after the autopilot's filtering)."""

    rate_hz: float = field(default=100.0, metadata={"doc": "output rate, Hz (dt multiple)"})
    oversample: int = field(
        default=1,
        metadata={
            "doc": "internal samples per output, averaged: gyro and accel are the means over "
            "the output period (an integrating IMU), the attitude the newest; 1 = instantaneous"
        },
    )
    gyro_noise_std: float = field(default=0.002, metadata={"doc": "gyro white noise, rad/s"})
    gyro_bias_std: float = field(
        default=0.001, metadata={"doc": "std of the start-up gyro bias per axis, rad/s"}
    )
    gyro_bias_walk: float = field(
        default=1.0e-4, metadata={"doc": "gyro bias random walk, rad/s per sqrt(s)"}
    )
    accel_noise_std: float = field(default=0.05, metadata={"doc": "accel white noise, m/s^2"})
    accel_bias_std: float = field(
        default=0.02, metadata={"doc": "std of the start-up accel bias per axis, m/s^2"}
    )
    accel_bias_walk: float = field(
        default=1.0e-3, metadata={"doc": "accel bias random walk, m/s^2 per sqrt(s)"}
    )
    roll_pitch_noise_std: float = field(
        default=0.005, metadata={"doc": "attitude noise on roll and pitch, rad"}
    )
    yaw_noise_std: float = field(default=0.01, metadata={"doc": "attitude noise on yaw, rad"})
    heading_bias_std: float = field(
        default=0.0,
        metadata={"doc": "std of a constant heading offset drawn at start (mag error), rad"},
    )

    def __post_init__(self) -> None:
        _check_nonnegative(
            self,
            (
                "gyro_noise_std", "gyro_bias_std", "gyro_bias_walk", "accel_noise_std",
                "accel_bias_std", "accel_bias_walk", "roll_pitch_noise_std", "yaw_noise_std",
                "heading_bias_std",
            ),
        )  # fmt: skip
        if not (math.isfinite(self.rate_hz) and self.rate_hz > 0.0):
            raise ValueError(f"imu rate_hz must be > 0, got {self.rate_hz}")
        if isinstance(self.oversample, bool) or int(self.oversample) != self.oversample:
            raise ValueError(f"imu oversample must be an integer >= 1, got {self.oversample}")
        if self.oversample < 1:
            raise ValueError(f"imu oversample must be >= 1, got {self.oversample}")
        object.__setattr__(self, "oversample", int(self.oversample))

    @property
    def internal_rate_hz(self) -> float:
        """Rate of the internal samples, Hz (rate_hz x oversample)."""
        return self.rate_hz * self.oversample


@dataclass(frozen=True)
class ImuSample:
    """One IMU message's content (sensor_msgs/Imu conventions, frame imu_link).

    stamp: sim time (s); angular_velocity (3 floats) rad/s; linear_acceleration (3 floats)
    m/s^2 (specific force, gravity included); orientation (4,) quaternion x, y, z, w (ENU);
    covariances (9,) row-major 3x3.
    """

    stamp: float
    angular_velocity: tuple[float, float, float]
    linear_acceleration: tuple[float, float, float]
    orientation: tuple[float, float, float, float]
    orientation_covariance: np.ndarray
    angular_velocity_covariance: np.ndarray
    linear_acceleration_covariance: np.ndarray


class ImuModel:
    """Turns the hull's motion into IMU samples with noise and bias (seeded)."""

    def __init__(self, config: ImuConfig = ImuConfig(), seed: int = 0) -> None:
        self.config = config
        self._rng = np.random.default_rng(np.random.SeedSequence(seed))
        c = config
        self._gyro_b = (self._rng.normal(0.0, 1.0, 3) * c.gyro_bias_std).tolist()
        self._accel_b = (self._rng.normal(0.0, 1.0, 3) * c.accel_bias_std).tolist()
        self.heading_bias = float(self._rng.normal(0.0, 1.0) * c.heading_bias_std)
        walk = math.sqrt(1.0 / c.internal_rate_hz)  # random walk per sample: sigma sqrt(dt)
        self._gyro_walk = c.gyro_bias_walk * walk
        self._accel_walk = c.accel_bias_walk * walk
        self._block: list[list[float]] = []
        self._block_row = 0
        self._sum: list[float] = [0.0] * 6  # gyro, accel of the internal samples so far
        self._summed = 0
        # Reported covariances: the total error a consumer should expect (noise and bias); the
        # mean of n samples has 1/n of one sample's white-noise variance.
        n = c.oversample
        self.orientation_covariance = np.diag(
            [c.roll_pitch_noise_std**2, c.roll_pitch_noise_std**2,
             c.yaw_noise_std**2 + c.heading_bias_std**2]
        ).reshape(-1)  # fmt: skip
        self.angular_velocity_covariance = np.diag(
            [c.gyro_noise_std**2 / n + c.gyro_bias_std**2] * 3
        ).reshape(-1)
        self.linear_acceleration_covariance = np.diag(
            [c.accel_noise_std**2 / n + c.accel_bias_std**2] * 3
        ).reshape(-1)

    def _normals(self) -> list[float]:
        """15 standard normal draws (bias walks 6, noise 9), taken from blocks drawn at once."""
        if self._block_row >= len(self._block):
            self._block = self._rng.normal(0.0, 1.0, (NOISE_BLOCK, 15)).tolist()
            self._block_row = 0
        row = self._block[self._block_row]
        self._block_row += 1
        return row

    def measure(
        self, stamp: float, state: HullState, acceleration: tuple[float, float, float]
    ) -> ImuSample:
        """Sample at sim time ``stamp`` (s) of ``state`` with body ``acceleration`` =
        (a_x, a_y m/s^2 in base_link, r_dot rad/s^2) from HullSimulator.body_acceleration.

        Plain float arithmetic (100 samples per sim second: numpy's per-call cost would
        dominate the simulator's step).
        """
        c = self.config
        n = self._normals()
        gw, aw = self._gyro_walk, self._accel_walk
        gb = self._gyro_b
        ab = self._accel_b
        gb[0] += n[0] * gw
        gb[1] += n[1] * gw
        gb[2] += n[2] * gw
        ab[0] += n[3] * aw
        ab[1] += n[4] * aw
        ab[2] += n[5] * aw
        gs, as_ = c.gyro_noise_std, c.accel_noise_std
        gyro = (gb[0] + n[6] * gs, gb[1] + n[7] * gs, state.r + gb[2] + n[8] * gs)
        accel = (
            acceleration[0] + ab[0] + n[9] * as_,
            acceleration[1] + ab[1] + n[10] * as_,
            GRAVITY + ab[2] + n[11] * as_,
        )
        roll = n[12] * c.roll_pitch_noise_std
        pitch = n[13] * c.roll_pitch_noise_std
        yaw = state.yaw + self.heading_bias + n[14] * c.yaw_noise_std
        return ImuSample(
            stamp,
            gyro,
            accel,
            rpy_to_quaternion(roll, pitch, yaw),
            self.orientation_covariance,
            self.angular_velocity_covariance,
            self.linear_acceleration_covariance,
        )

    def sample(
        self, stamp: float, state: HullState, acceleration: tuple[float, float, float]
    ) -> ImuSample | None:
        """One internal sample (``measure``, at ``config.internal_rate_hz``); returns the
        output sample when this one completes an output period (every ``oversample``-th call:
        the means of gyro and accel, the newest attitude, stamped ``stamp``), else None."""
        s = self.measure(stamp, state, acceleration)
        n = self.config.oversample
        if n == 1:
            return s
        acc = self._sum
        w, a = s.angular_velocity, s.linear_acceleration
        acc[0] += w[0]
        acc[1] += w[1]
        acc[2] += w[2]
        acc[3] += a[0]
        acc[4] += a[1]
        acc[5] += a[2]
        self._summed += 1
        if self._summed < n:
            return None
        self._sum, self._summed = [0.0] * 6, 0
        return ImuSample(
            stamp,
            (acc[0] / n, acc[1] / n, acc[2] / n),
            (acc[3] / n, acc[4] / n, acc[5] / n),
            s.orientation,
            s.orientation_covariance,
            s.angular_velocity_covariance,
            s.linear_acceleration_covariance,
        )

    @property
    def gyro_bias(self) -> np.ndarray:
        """Current gyro bias (3,) rad/s."""
        return np.array(self._gyro_b)

    @property
    def accel_bias(self) -> np.ndarray:
        """Current accelerometer bias (3,) m/s^2."""
        return np.array(self._accel_b)


@dataclass(frozen=True)
class GpsConfig:
    """RTK GPS receiver (thesis Table 4.2: Synerech SMC 2000) and its antenna on the hull."""

    rate_hz: float = field(default=10.0, metadata={"doc": "fix rate, Hz (dt multiple)"})
    mode: str = field(default="fixed", metadata={"doc": "fixed | float | none (RTK solution)"})
    hdop: float = field(default=1.0, metadata={"doc": "horizontal dilution of precision, -"})
    float_intervals: list[float] = field(
        default_factory=list,
        metadata={"doc": "sim-time intervals of RTK float, flat [start, end, ...], s"},
    )
    outages: list[float] = field(
        default_factory=list,
        metadata={"doc": "sim-time intervals with no fix, flat [start, end, ...], s"},
    )
    antenna_x: float = field(default=0.0, metadata={"doc": "antenna lever arm x, base_link, m"})
    antenna_y: float = field(default=0.0, metadata={"doc": "antenna lever arm y, base_link, m"})
    antenna_height: float = field(
        default=0.3, metadata={"doc": "antenna height above the water (datum plane), m"}
    )
    fixed_correlation_time: float = field(
        default=0.0, metadata={"doc": "Gauss-Markov time of RTK fixed errors, s (0 = white)"}
    )
    float_correlation_time: float = field(
        default=10.0, metadata={"doc": "Gauss-Markov time of RTK float errors, s (0 = white)"}
    )

    def __post_init__(self) -> None:
        if self.mode not in GPS_MODES:
            raise ValueError(f"gps mode must be one of {GPS_MODES}, got {self.mode!r}")
        if not (math.isfinite(self.rate_hz) and self.rate_hz > 0.0):
            raise ValueError(f"gps rate_hz must be > 0, got {self.rate_hz}")
        if not (math.isfinite(self.hdop) and self.hdop > 0.0):
            raise ValueError(f"gps hdop must be > 0, got {self.hdop}")
        _check_nonnegative(self, ("fixed_correlation_time", "float_correlation_time"))
        for name in ("antenna_x", "antenna_y", "antenna_height"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"gps {name} must be finite")
        object.__setattr__(self, "outages", _intervals("outages", self.outages))
        object.__setattr__(
            self, "float_intervals", _intervals("float_intervals", self.float_intervals)
        )

    def quality_at(self, t: float) -> FixQuality:
        """Fix quality at sim time ``t`` (s): outage > float interval > mode."""
        if self.mode == "none" or _in_any(t, self.outages):  # type: ignore[arg-type]
            return FixQuality.INVALID
        if self.mode == "float" or _in_any(t, self.float_intervals):  # type: ignore[arg-type]
            return FixQuality.RTK_FLOAT
        return FixQuality.RTK_FIXED


@dataclass(frozen=True)
class GpsSample:
    """One NavSatFix's content (frame gps_link).

    stamp: sim time (s); latitude, longitude (deg, WGS84; NaN without fix); altitude (m above
    the datum plane; NaN without fix); status: NavSatStatus code; quality: NMEA fix quality;
    covariance (9,) m^2, ENU, row-major; covariance_type: NavSatFix constant.
    """

    stamp: float
    latitude: float
    longitude: float
    altitude: float
    status: NavSatStatusCode
    quality: FixQuality
    covariance: np.ndarray
    covariance_type: int

    @property
    def has_fix(self) -> bool:
        return self.status != NavSatStatusCode.NO_FIX


class GpsModel:
    """Turns the hull's pose into RTK fixes of the antenna (seeded)."""

    def __init__(self, config: GpsConfig, frame: LocalFrame, seed: int = 0) -> None:
        self.config = config
        self.frame = frame
        self._rng = np.random.default_rng(np.random.SeedSequence(seed))
        self._period = 1.0 / config.rate_hz
        # Unit-variance error processes (east, north, up), one per RTK solution.
        self._unit = {
            FixQuality.RTK_FIXED: self._rng.normal(0.0, 1.0, 3),
            FixQuality.RTK_FLOAT: self._rng.normal(0.0, 1.0, 3),
        }
        self._decay = {
            FixQuality.RTK_FIXED: self._decay_of(config.fixed_correlation_time),
            FixQuality.RTK_FLOAT: self._decay_of(config.float_correlation_time),
        }

    def _decay_of(self, correlation_time: float) -> float:
        return math.exp(-self._period / correlation_time) if correlation_time > 0.0 else 0.0

    def antenna_position(self, state: HullState) -> tuple[float, float]:
        """Antenna position in map (m): base_link origin plus R(yaw) times the lever arm."""
        ox, oy = body_to_map(state.yaw, self.config.antenna_x, self.config.antenna_y)
        return state.x + ox, state.y + oy

    def sigmas(self, quality: FixQuality) -> tuple[float, float]:
        """(horizontal, vertical) 1-sigma (m) reported and simulated for ``quality``."""
        sigma_h = horizontal_sigma(quality, self.config.hdop)
        if sigma_h is None:
            return math.nan, math.nan
        return sigma_h, FIX_MODELS[quality].vertical_factor * sigma_h

    def measure(self, stamp: float, state: HullState) -> GpsSample:
        """Fix at sim time ``stamp`` (s) of the antenna of a hull at ``state``."""
        for quality, unit in self._unit.items():  # both evolve, so a mode switch is seamless
            a = self._decay[quality]
            self._unit[quality] = a * unit + math.sqrt(1.0 - a * a) * self._rng.normal(0.0, 1.0, 3)
        quality = self.config.quality_at(stamp)
        if quality is FixQuality.INVALID:
            return GpsSample(
                stamp, math.nan, math.nan, math.nan, NavSatStatusCode.NO_FIX, quality,
                np.zeros(9), COVARIANCE_TYPE_UNKNOWN,
            )  # fmt: skip
        sigma_h, sigma_v = self.sigmas(quality)
        e = self._unit[quality]
        ex, ey = self.antenna_position(state)
        lat, lon = self.frame.to_geodetic(ex + sigma_h * e[0], ey + sigma_h * e[1])
        covariance = np.diag([sigma_h**2, sigma_h**2, sigma_v**2]).reshape(-1)
        return GpsSample(
            stamp,
            float(lat),
            float(lon),
            self.config.antenna_height + sigma_v * float(e[2]),
            FIX_MODELS[quality].status,
            quality,
            covariance,
            COVARIANCE_TYPE_DIAGONAL_KNOWN,
        )
