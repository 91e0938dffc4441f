"""Pixhawk (aerospace NED / FRD) -> ROS (REP-103 ENU / FLU) conversion of IMU data. Pure.

PX4 and ArduPilot report attitude as the rotation from the NED earth frame to the FRD body
frame (ATTITUDE_QUATERNION q1..q4 = w, x, y, z), and rates and specific force in FRD. ROS wants
the orientation of base_link-aligned axes (FLU) in ENU, rates and specific force in FLU, and
the specific force including gravity (+9.81 m/s^2 on z when level, REP-145).

    q_ENU_FLU = q_ENU_NED * q_NED_FRD * q_FRD_FLU

q_ENU_NED: 180 deg about (1, 1, 0)/sqrt 2 (swaps x/y, flips z); q_FRD_FLU: 180 deg about x.
A vector in FRD maps to FLU by (x, -y, -z). Quaternions here are (x, y, z, w) like
geometry_msgs; MAVLink's order is given explicitly where it enters.
"""

from __future__ import annotations

import math

import numpy as np

GRAVITY = 9.80665  # m/s^2, standard gravity (MAVLink SCALED_IMU milli-g scale)

_S = math.sqrt(0.5)
Q_ENU_NED = np.array([_S, _S, 0.0, 0.0])  # (x, y, z, w)
Q_FRD_FLU = np.array([1.0, 0.0, 0.0, 0.0])
_FRD_TO_FLU = np.array([1.0, -1.0, -1.0])


def quaternion_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a * b of (x, y, z, w) quaternions."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ]
    )


def ned_frd_to_enu_flu(w: float, x: float, y: float, z: float) -> np.ndarray:
    """Orientation (x, y, z, w) of FLU in ENU from MAVLink's q_NED_FRD given as (w, x, y, z).

    Raises ValueError for a non-finite or (near) zero quaternion. The result is unit length
    with w >= 0.
    """
    q = np.array([x, y, z, w], dtype=float)
    norm = float(np.linalg.norm(q))
    if not np.all(np.isfinite(q)) or norm < 1e-6:
        raise ValueError(f"invalid attitude quaternion (w, x, y, z) = ({w}, {x}, {y}, {z})")
    out = quaternion_multiply(quaternion_multiply(Q_ENU_NED, q / norm), Q_FRD_FLU)
    out /= np.linalg.norm(out)
    return -out if out[3] < 0.0 else out


def frd_to_flu(vector: np.ndarray) -> np.ndarray:
    """A body vector (rate rad/s, specific force m/s^2, ...) from FRD to FLU axes."""
    v = np.asarray(vector, dtype=float)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ValueError(f"expected a finite 3-vector, got {v.tolist()}")
    return v * _FRD_TO_FLU


def scaled_imu_to_si(
    acc_mg: tuple[int, int, int], gyro_mrad_s: tuple[int, int, int]
) -> tuple[np.ndarray, np.ndarray]:
    """SCALED_IMU units (milli-g, milli-rad/s) -> (specific force m/s^2, rate rad/s), FRD."""
    return (
        np.asarray(acc_mg, dtype=float) * (GRAVITY * 1e-3),
        np.asarray(gyro_mrad_s, dtype=float) * 1e-3,
    )
