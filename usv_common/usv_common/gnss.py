"""GNSS fix qualities and what each means for position accuracy: one place for driver, sim, EKF.

NMEA GGA fix quality -> sensor_msgs/NavSatStatus status and a horizontal standard deviation used
when the receiver gives no better figure. RTK fixed and RTK float both map to STATUS_GBAS_FIX
(ground-based augmentation), as nmea_navsat_driver does; they stay distinguishable through the
covariance (2 cm against decimetres) and the driver's diagnostics. A consumer never infers RTK
fixed from the status alone: it reads the covariance.

Values are NavSatStatus constants (no rclpy or message import needed here).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum


class NavSatStatusCode(IntEnum):
    """sensor_msgs/NavSatStatus.status values."""

    NO_FIX = -1
    FIX = 0
    SBAS_FIX = 1
    GBAS_FIX = 2


class FixQuality(IntEnum):
    """NMEA 0183 GGA field 6."""

    INVALID = 0
    SINGLE = 1  # autonomous GNSS
    DGPS = 2
    PPS = 3
    RTK_FIXED = 4
    RTK_FLOAT = 5
    DEAD_RECKONING = 6
    MANUAL = 7
    SIMULATION = 8


@dataclass(frozen=True)
class FixModel:
    """How a fix quality is reported: NavSatStatus code and horizontal sigma (m) per unit HDOP.

    ``sigma_h = max(min_sigma, uere * hdop)``; vertical sigma is ``vertical_factor * sigma_h``.
    """

    status: NavSatStatusCode
    uere: float  # m, user-equivalent range error (horizontal sigma at HDOP 1)
    min_sigma: float  # m, floor of the horizontal sigma
    vertical_factor: float = 2.0


FIX_MODELS: dict[FixQuality, FixModel] = {
    FixQuality.RTK_FIXED: FixModel(NavSatStatusCode.GBAS_FIX, uere=0.02, min_sigma=0.02),
    FixQuality.RTK_FLOAT: FixModel(NavSatStatusCode.GBAS_FIX, uere=0.25, min_sigma=0.10),
    FixQuality.DGPS: FixModel(NavSatStatusCode.SBAS_FIX, uere=0.7, min_sigma=0.5),
    FixQuality.PPS: FixModel(NavSatStatusCode.FIX, uere=2.5, min_sigma=1.5),
    FixQuality.SINGLE: FixModel(NavSatStatusCode.FIX, uere=2.5, min_sigma=1.5),
}

#: Qualities that carry no usable position.
NO_POSITION = frozenset(
    {FixQuality.INVALID, FixQuality.DEAD_RECKONING, FixQuality.MANUAL, FixQuality.SIMULATION}
)


def horizontal_sigma(quality: FixQuality, hdop: float | None) -> float | None:
    """Horizontal 1-sigma (m) of a fix of ``quality`` at ``hdop``; None if it has no position.

    >>> horizontal_sigma(FixQuality.RTK_FIXED, 0.8)
    0.02
    >>> horizontal_sigma(FixQuality.INVALID, 1.0) is None
    True
    """
    model = FIX_MODELS.get(quality)
    if model is None:
        return None
    h = hdop if hdop is not None and hdop > 0.0 else 1.0
    return max(model.min_sigma, model.uere * h)


#: A horizontal sigma at or below this (m) is an RTK fixed solution.
RTK_FIXED_MAX_SIGMA = 0.05
