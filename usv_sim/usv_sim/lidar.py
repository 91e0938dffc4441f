"""A 2-D lidar: the ranges a horizontal scan would return, vectorised over beams (no ROS here).

The thesis' boat carries a Velodyne Puck; flattened to one plane (``pointcloud_to_laserscan``)
it is a 360 deg scan. Here: beams at ``angle_increment_deg`` steps from ``-pi`` in ``base_link``
(the sensor at the hull's origin; x forward, angles counter-clockwise, REP-103), each the
nearest of the shore, the islands and every obstacle circle it meets (so nearer returns occlude
farther ones), with Gaussian range noise, and dropouts. Conventions of sensor_msgs/LaserScan
(REP-117): a beam with nothing within ``range_max`` is ``+inf``; a dropout is ``NaN``; ranges
below ``range_min`` are not measured (``-inf``: too close to tell, still no number to trust).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from usv_common.water import WaterMap, cast_circles, cast_segments


@dataclass(frozen=True)
class LidarConfig:
    """The simulator's ``lidar.*`` parameters."""

    enabled: bool = field(default=True, metadata={"doc": "publish scan (sensor_msgs/LaserScan)"})
    rate_hz: float = field(default=10.0, metadata={"doc": "scan rate, Hz (sim time)"})
    range_min: float = field(default=0.3, metadata={"doc": "nearest measurable range, m"})
    range_max: float = field(default=30.0, metadata={"doc": "farthest return, m"})
    angle_increment_deg: float = field(default=0.5, metadata={"doc": "beam spacing, deg"})
    range_noise_std: float = field(default=0.03, metadata={"doc": "range noise std, m"})
    dropout_probability: float = field(
        default=0.02, metadata={"doc": "chance that a beam returns nothing (NaN), 0-1"}
    )

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rate_hz) and self.rate_hz > 0.0):
            raise ValueError(f"lidar.rate_hz must be > 0, got {self.rate_hz}")
        if not 0.0 <= self.range_min < self.range_max <= 1000.0:
            raise ValueError("lidar ranges need 0 <= range_min < range_max <= 1000 m")
        if not 0.05 <= self.angle_increment_deg <= 10.0 or (360.0 / self.angle_increment_deg) % 1:
            raise ValueError("lidar.angle_increment_deg must be 0.05-10 and divide 360")
        if not (self.range_noise_std >= 0.0 and 0.0 <= self.dropout_probability < 1.0):
            raise ValueError("lidar.range_noise_std >= 0 and dropout_probability in [0, 1)")

    @property
    def beams(self) -> int:
        return int(round(360.0 / self.angle_increment_deg))

    @property
    def angle_increment(self) -> float:
        return math.radians(self.angle_increment_deg)

    @property
    def angle_min(self) -> float:
        return -math.pi


class LidarModel:
    """Scans of a WaterMap and obstacle circles from a pose; seeded noise and dropouts."""

    def __init__(self, config: LidarConfig, water: WaterMap | None, seed: int = 0) -> None:
        self.config = config
        self.water = water
        self.body_angles = config.angle_min + config.angle_increment * np.arange(config.beams)
        self._rng = np.random.default_rng(seed)

    def true_ranges(
        self, x: float, y: float, yaw: float, centers: np.ndarray, radii: np.ndarray
    ) -> np.ndarray:
        """(beams,) exact distance (m) to the nearest surface per beam; inf beyond range_max."""
        cfg = self.config
        angles = yaw + self.body_angles
        directions = np.column_stack([np.cos(angles), np.sin(angles)])
        origin = np.array([x, y], float)
        ranges = cast_circles(origin, directions, centers, radii)
        if self.water is not None:
            ranges = np.minimum(
                ranges, cast_segments(origin, directions, self.water.land_segments, cfg.range_max)
            )
        ranges[ranges > cfg.range_max] = np.inf
        return ranges

    def scan(
        self, x: float, y: float, yaw: float, centers: np.ndarray, radii: np.ndarray
    ) -> np.ndarray:
        """(beams,) float32 ranges as the sensor reports them (noise, dropouts, REP-117)."""
        cfg = self.config
        ranges = self.true_ranges(x, y, yaw, centers, radii)
        hit = np.isfinite(ranges)
        if cfg.range_noise_std > 0.0:
            ranges[hit] += self._rng.normal(0.0, cfg.range_noise_std, int(hit.sum()))
        ranges[hit & (ranges < cfg.range_min)] = -np.inf
        ranges[hit & (ranges > cfg.range_max)] = np.inf
        if cfg.dropout_probability > 0.0:
            ranges[self._rng.random(ranges.size) < cfg.dropout_probability] = np.nan
        return ranges.astype(np.float32)
