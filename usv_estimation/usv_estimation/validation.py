"""Sensor samples as plain data, and the checks that decide whether the EKF may use them.

The node turns each sensor_msgs/Imu and sensor_msgs/NavSatFix into an :class:`ImuSample` or a
:class:`GpsSample` (no ROS types here); :func:`check_imu` and :func:`check_gps` return ``None``
for a usable sample or a one-line reason for dropping it; :class:`StampGuard` drops samples
whose stamps go backwards, repeat, or lie too far in the future or past of the receiver's clock.

Conventions (REP-103/145, the stack's contracts): IMU axes are base_link (FLU), orientation is
ENU-referenced, ``linear_acceleration`` is the specific force (+9.81 m/s^2 on z when level); a
covariance whose element 0 is -1 means "not provided". NavSatFix position covariance is ENU
(m^2); ``altitude`` may be NaN ("no altitude", per the message definition), which is allowed
because the planar filter does not use it.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from usv_common.gnss import NavSatStatusCode

#: NavSatFix.position_covariance_type values.
COVARIANCE_TYPE_UNKNOWN = 0
COVARIANCE_TYPE_APPROXIMATED = 1
COVARIANCE_TYPE_DIAGONAL_KNOWN = 2
COVARIANCE_TYPE_KNOWN = 3

#: Beyond the full-scale range of the Pixhawk 6X IMUs (+-2000 deg/s, +-16 g... with margin):
#: a reading above these is a corrupted sample, not motion of a 17 kg boat.
MAX_ANGULAR_RATE = 40.0  # rad/s
MAX_SPECIFIC_FORCE = 200.0  # m/s^2
#: A quaternion whose norm is off by more than this is not a rotation (we normalise the rest).
QUATERNION_NORM_TOLERANCE = 0.05

_STATUS_CODES = frozenset(int(c) for c in NavSatStatusCode)


@dataclass(frozen=True, slots=True)
class ImuSample:
    """One IMU reading (REP-145).

    stamp : s (header stamp, sim or wall time)
    angular_velocity : (3,) rad/s, base_link axes (FLU)
    linear_acceleration : (3,) m/s^2 specific force, base_link axes (gravity included)
    orientation : (4,) quaternion (x, y, z, w), base_link in ENU, or None if not provided
    *_covariance : (9,) row-major 3x3; orientation in rad^2 about x, y, z (roll, pitch, yaw)
    """

    stamp: float
    angular_velocity: np.ndarray
    linear_acceleration: np.ndarray
    orientation: np.ndarray | None
    angular_velocity_covariance: np.ndarray
    linear_acceleration_covariance: np.ndarray
    orientation_covariance: np.ndarray


@dataclass(frozen=True, slots=True)
class GpsSample:
    """One NavSatFix.

    stamp : s; latitude, longitude : deg (WGS84); altitude : m (may be NaN)
    status : NavSatStatus.status (-1 no fix, 0 fix, 1 SBAS, 2 GBAS = RTK fixed or float)
    position_covariance : (9,) row-major 3x3 ENU, m^2; covariance_type : NavSatFix constant
    """

    stamp: float
    latitude: float
    longitude: float
    altitude: float
    status: int
    position_covariance: np.ndarray
    covariance_type: int


def _floats(values) -> list[float] | None:
    """``values`` as a list of Python floats (fast for small arrays), or None if not numeric."""
    try:
        return [float(v) for v in (values.tolist() if hasattr(values, "tolist") else values)]
    except (TypeError, ValueError):
        return None


def _finite(values: list[float]) -> bool:
    # A sum is finite iff every term is (short of overflow near 1e308, absurd here anyway).
    return math.isfinite(sum(values))


def covariance_fault(cov, name: str) -> str | None:
    """None if ``cov`` (9,) is a finite, symmetric, positive-definite 3x3; else the fault."""
    c = _floats(cov)
    if c is None or len(c) != 9:
        return f"{name} is not 9 numbers"
    if not _finite(c):
        return f"{name} is not finite"
    a, b, e, d, f, i = c[0], c[1], c[2], c[4], c[5], c[8]
    tol = 1e-9 * max(abs(a), abs(d), abs(i), 1e-300)
    if abs(b - c[3]) > tol or abs(e - c[6]) > tol or abs(f - c[7]) > tol:
        return f"{name} is not symmetric"
    # Sylvester's criterion: every leading principal minor > 0.
    m2 = a * d - b * b
    det = a * (d * i - f * f) - b * (b * i - f * e) + e * (b * f - d * e)
    if not (a > 0.0 and m2 > 0.0 and det > 0.0):
        return f"{name} is zero or not positive definite"
    return None


@functools.lru_cache(maxsize=64)
def _covariance_verdict(raw: bytes, name: str) -> str | None:
    return covariance_fault(np.frombuffer(raw), name)


def stream_covariance_fault(cov, name: str) -> str | None:
    """``covariance_fault``, remembered per distinct float64 array: a driver sends the same
    covariances with every sample (100 Hz), so each distinct one is checked once."""
    if isinstance(cov, np.ndarray) and cov.dtype == np.float64 and cov.shape == (9,):
        return _covariance_verdict(cov.tobytes(), name)
    return covariance_fault(cov, name)


def horizontal_covariance_fault(cov) -> str | None:
    """None if the east/north 2x2 block of a (9,) ENU covariance is finite and positive definite."""
    c = _floats(cov)
    if c is None or len(c) != 9:
        return "position_covariance is not 9 numbers"
    if not _finite([c[0], c[1], c[3], c[4]]):
        return "position_covariance is not finite"
    if abs(c[1] - c[3]) > 1e-9 * max(abs(c[0]), abs(c[4]), 1e-300):
        return "position_covariance is not symmetric"
    if not (c[0] > 0.0 and c[0] * c[4] - c[1] * c[1] > 0.0):
        return "position_covariance is zero or not positive definite"
    return None


def _vector3_fault(values, name: str, limit: float, unit: str) -> str | None:
    v = _floats(values)
    if v is None or len(v) != 3 or not _finite(v):
        return f"{name} is not a finite 3-vector"
    if max(abs(x) for x in v) > limit:
        return f"{name} {v} beyond {limit} {unit}"
    return None


def check_imu(sample: ImuSample) -> str | None:
    """None if the IMU sample is usable; else a one-line reason to drop it."""
    if not (math.isfinite(sample.stamp) and sample.stamp > 0.0):
        return f"stamp {sample.stamp} is unset or not finite"
    fault = _vector3_fault(
        sample.angular_velocity, "angular_velocity", MAX_ANGULAR_RATE, "rad/s"
    ) or _vector3_fault(
        sample.linear_acceleration, "linear_acceleration", MAX_SPECIFIC_FORCE, "m/s^2"
    )
    if fault:
        return fault
    for cov, name in (
        (sample.angular_velocity_covariance, "angular_velocity_covariance"),
        (sample.linear_acceleration_covariance, "linear_acceleration_covariance"),
    ):
        fault = stream_covariance_fault(cov, name)
        if fault:
            return fault
    if sample.orientation is not None:
        q = _floats(sample.orientation)
        if q is None or len(q) != 4 or not _finite(q):
            return "orientation is not a finite quaternion"
        norm = math.sqrt(sum(v * v for v in q))
        if abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
            return f"orientation quaternion has norm {norm:.3f}, not 1"
        fault = stream_covariance_fault(sample.orientation_covariance, "orientation_covariance")
        if fault:
            return fault
    return None


def check_gps(sample: GpsSample) -> str | None:
    """None if the fix is well-formed (a NO_FIX status is well-formed); else the reason."""
    if not (math.isfinite(sample.stamp) and sample.stamp > 0.0):
        return f"stamp {sample.stamp} is unset or not finite"
    if sample.status not in _STATUS_CODES:
        return f"unknown NavSatStatus status {sample.status}"
    if sample.status == NavSatStatusCode.NO_FIX:
        return None  # no position, nothing else to check: the filter predicts through it
    if not (math.isfinite(sample.latitude) and math.isfinite(sample.longitude)):
        return "latitude/longitude not finite"
    if not (-90.0 <= sample.latitude <= 90.0 and -180.0 <= sample.longitude <= 180.0):
        return f"latitude/longitude out of range ({sample.latitude}, {sample.longitude})"
    if math.isinf(sample.altitude):
        return "altitude is infinite"
    if sample.covariance_type == COVARIANCE_TYPE_UNKNOWN:
        return "position covariance type UNKNOWN: no accuracy to weigh the fix with"
    if sample.covariance_type not in (
        COVARIANCE_TYPE_APPROXIMATED,
        COVARIANCE_TYPE_DIAGONAL_KNOWN,
        COVARIANCE_TYPE_KNOWN,
    ):
        return f"unknown position_covariance_type {sample.covariance_type}"
    cov = _floats(sample.position_covariance)
    if (
        sample.covariance_type == COVARIANCE_TYPE_DIAGONAL_KNOWN
        and cov is not None
        and len(cov) == 9
    ):
        cov = [cov[0], 0.0, 0.0, 0.0, cov[4], 0.0, 0.0, 0.0, cov[8]]
    return horizontal_covariance_fault(cov)


def horizontal_covariance(sample: GpsSample) -> np.ndarray:
    """The east/north 2x2 covariance (m^2) of a checked fix (off-diagonals dropped if DIAGONAL)."""
    c = np.asarray(sample.position_covariance, dtype=float).reshape(3, 3)[:2, :2].copy()
    if sample.covariance_type == COVARIANCE_TYPE_DIAGONAL_KNOWN:
        c[0, 1] = c[1, 0] = 0.0
    return c


class StampGuard:
    """Per-stream timestamp check: strictly increasing, not in the future, not stale.

    ``now`` is the receiver's clock (sim time with ``use_sim_time``); a ``now`` of None or <= 0
    (no clock received yet) skips the future/stale checks, as a node at sim time 0 cannot judge.
    """

    def __init__(self, name: str, max_future_s: float, max_age_s: float) -> None:
        self.name = name
        self.max_future_s = max_future_s
        self.max_age_s = max_age_s
        self.last_stamp: float | None = None

    def check(self, stamp: float, now: float | None) -> str | None:
        """None and remember ``stamp`` if it is in order; else the reason (stamp not kept).

        Age is judged before order: a stale sample is usually also behind the last one, and
        "too old" is what the operator needs to read (a lagging driver or clock), not "out of
        order" (a reordering transport).
        """
        if now is not None and now > 0.0:
            # Days apart: one side is on sim time and the other on wall time.
            hint = " (use_sim_time mismatch?)" if abs(stamp - now) > 1e5 else ""
            if stamp > now + self.max_future_s:
                return f"{self.name} stamp {stamp:.6f} is {stamp - now:.3f} s in the future{hint}"
            if stamp < now - self.max_age_s:
                return (
                    f"{self.name} stamp {stamp:.6f} too old: {now - stamp:.3f} s behind the "
                    f"clock (max_age_s {self.max_age_s:g}){hint}"
                )
        if self.last_stamp is not None and stamp <= self.last_stamp:
            kind = "repeated" if stamp == self.last_stamp else "out of order"
            return f"{self.name} stamp {stamp:.6f} {kind} (last {self.last_stamp:.6f})"
        self.last_stamp = stamp
        return None

    def reset(self) -> None:
        self.last_stamp = None
