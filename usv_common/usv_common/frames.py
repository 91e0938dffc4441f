"""Frame ids (REP-103/105) and planar angle conversions.

``map`` is East-North-Up at the mission datum (x east, y north, metres); yaw is measured from +x,
counter-clockwise, in radians. ``base_link`` is forward-left-up at the hull's centre of mass.
"""

from __future__ import annotations

import math

import numpy as np

MAP = "map"
BASE_LINK = "base_link"
IMU_LINK = "imu_link"
GPS_LINK = "gps_link"


def wrap_angle(angle: float | np.ndarray) -> float | np.ndarray:
    """Wrap an angle (rad) to [-pi, pi).

    >>> round(wrap_angle(3 * math.pi / 2), 6) == round(-math.pi / 2, 6)
    True
    """
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def yaw_to_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) of a pure rotation by ``yaw`` (rad) about +z."""
    half = 0.5 * yaw
    return (0.0, 0.0, math.sin(half), math.cos(half))


def quaternion_to_yaw(x: float, y: float, z: float, w: float) -> float:
    """Yaw (rad, about +z, in [-pi, pi]) of a quaternion (x, y, z, w); roll and pitch ignored."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def body_to_map(yaw: float, forward: float, left: float) -> tuple[float, float]:
    """R(yaw) v: a base_link vector (forward, left) as a map vector (east, north), for a hull at
    ``yaw`` (rad). The one body-to-map rotation; plain floats, as the control, estimation and
    simulation loops call it per sample.

    >>> [round(v, 9) for v in body_to_map(math.pi / 2, 1.0, 0.0)]  # facing north
    [0.0, 1.0]
    """
    c, s = math.cos(yaw), math.sin(yaw)
    return c * forward - s * left, s * forward + c * left


def map_to_body(yaw: float, east: float, north: float) -> tuple[float, float]:
    """R(yaw)^T v: a map vector (east, north) as a base_link vector (forward, left).

    >>> [round(v, 9) for v in map_to_body(math.pi / 2, 0.0, 1.0)]  # north is ahead
    [1.0, 0.0]
    """
    c, s = math.cos(yaw), math.sin(yaw)
    return c * east + s * north, -s * east + c * north


def rpy_to_quaternion(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) of the intrinsic Z-Y-X rotation yaw, pitch, roll (rad)."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    )


def quaternion_to_rpy(x: float, y: float, z: float, w: float) -> tuple[float, float, float]:
    """(roll, pitch, yaw) (rad, intrinsic Z-Y-X) of a quaternion (x, y, z, w), normalised first.

    >>> [round(v, 6) for v in quaternion_to_rpy(*rpy_to_quaternion(0.1, -0.2, 3.0))]
    [0.1, -0.2, 3.0]
    """
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw
