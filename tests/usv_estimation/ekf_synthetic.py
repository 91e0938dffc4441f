"""Analytic trajectories with exact IMU and GPS samples, for the EKF tests (no simulator needed).

A Lissajous figure in map (x = A sin(w t), y = B sin(2 w t)) with the hull's yaw = course +
a slow crab oscillation (the boat is fully actuated), so sway is non-zero. The IMU sees the exact
body rate and specific force (gravity +z) plus white noise and constant biases; the GPS antenna
sits on a lever arm. All units SI; map = ENU at ``DATUM``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from usv_common.geodesy import LocalFrame
from usv_estimation.validation import COVARIANCE_TYPE_APPROXIMATED, GpsSample, ImuSample

DATUM = LocalFrame(37.459, 126.952)
G = 9.80665


@dataclass
class Truth:
    t: np.ndarray
    xy: np.ndarray  # (N, 2) base_link position, m
    yaw: np.ndarray  # (N,) rad
    v: np.ndarray  # (N, 2) map velocity, m/s


@dataclass
class Scenario:
    duration: float = 60.0
    imu_rate: float = 100.0
    gps_rate: float = 10.0
    amp: tuple[float, float] = (10.0, 5.0)
    omega: float = 0.05
    gyro_sigma: float = 0.002
    accel_sigma: float = 0.05
    yaw_sigma: float = math.radians(0.5)
    gps_sigma: float = 0.02
    gyro_bias: float = 0.003
    accel_bias: tuple[float, float] = (0.05, -0.03)
    attitude_bias: float = 0.0
    lever: tuple[float, float, float] = (0.2, 0.1, 0.3)
    imu_position: tuple[float, float] = (0.0, 0.0)
    seed: int = 0
    outages: list[tuple[float, float]] = field(default_factory=list)
    jumps: list[tuple[float, float, tuple[float, float]]] = field(default_factory=list)
    #: (start, end) s with no sample at all from either sensor (a stalled driver or bag).
    silences: list[tuple[float, float]] = field(default_factory=list)

    def motion(self, t: np.ndarray):
        """Position, velocity, acceleration (map), yaw, yaw rate, yaw accel at times t."""
        a, b = self.amp
        w = self.omega
        p = np.stack([a * np.sin(w * t), b * np.sin(2 * w * t)], axis=-1)
        v = np.stack([a * w * np.cos(w * t), 2 * b * w * np.cos(2 * w * t)], axis=-1)
        acc = np.stack([-a * w * w * np.sin(w * t), -4 * b * w * w * np.sin(2 * w * t)], axis=-1)
        course = np.unwrap(np.arctan2(v[:, 1], v[:, 0]))
        course_rate = (v[:, 0] * acc[:, 1] - v[:, 1] * acc[:, 0]) / np.sum(v * v, axis=1)
        crab_w = 0.3
        yaw = course + 0.2 * np.sin(crab_w * t)
        yaw_rate = course_rate + 0.2 * crab_w * np.cos(crab_w * t)
        return p, v, acc, yaw, yaw_rate


@dataclass
class Cruise(Scenario):
    """Constant speed (m/s) on a circle of ``radius`` m (inf: a straight line), from the origin
    heading ``course`` rad, the hull's yaw on the course; speed 0 is a boat at rest."""

    speed: float = 0.3
    radius: float = math.inf
    course: float = 0.6

    def motion(self, t: np.ndarray):
        t = np.asarray(t, dtype=float)
        k = 0.0 if math.isinf(self.radius) else 1.0 / self.radius  # curvature, 1/m
        rate = self.speed * k
        heading = self.course + rate * t
        v = self.speed * np.stack([np.cos(heading), np.sin(heading)], axis=-1)
        if k == 0.0:
            p = v * t[:, None]
        else:
            p = np.stack(
                [
                    (np.sin(heading) - math.sin(self.course)) / k,
                    (math.cos(self.course) - np.cos(heading)) / k,
                ],
                axis=-1,
            )
        acc = rate * np.stack([-v[:, 1], v[:, 0]], axis=-1)
        return p, v, acc, heading, np.full_like(t, rate)


def imu_samples(sc: Scenario, rng: np.random.Generator):
    t = np.arange(1, int(sc.duration * sc.imu_rate) + 1) / sc.imu_rate
    p, v, acc, yaw, rate = sc.motion(t)
    c, s = np.cos(yaw), np.sin(yaw)
    fb_x = c * acc[:, 0] + s * acc[:, 1]
    fb_y = -s * acc[:, 0] + c * acc[:, 1]
    rx, ry = sc.imu_position
    fb_x = fb_x - rate**2 * rx  # centripetal at an IMU off the centre (no yaw acceleration term)
    fb_y = fb_y - rate**2 * ry
    out = []
    gyro_cov = np.diag([sc.gyro_sigma**2] * 3).ravel()
    acc_cov = np.diag([sc.accel_sigma**2] * 3).ravel()
    ori_cov = np.diag([1e-4, 1e-4, sc.yaw_sigma**2]).ravel()
    n = len(t)
    gn = rng.normal(0, sc.gyro_sigma, n)
    an = rng.normal(0, sc.accel_sigma, (n, 3))
    yn = rng.normal(0, sc.yaw_sigma, n)
    for k in range(n):
        yq = yaw[k] + sc.attitude_bias + yn[k]
        q = np.array([0.0, 0.0, math.sin(yq / 2), math.cos(yq / 2)])
        out.append(
            ImuSample(
                stamp=float(t[k]),
                angular_velocity=np.array([0.0, 0.0, rate[k] + sc.gyro_bias + gn[k]]),
                linear_acceleration=np.array(
                    [
                        fb_x[k] + sc.accel_bias[0] + an[k, 0],
                        fb_y[k] + sc.accel_bias[1] + an[k, 1],
                        G + an[k, 2],
                    ]
                ),
                orientation=q,
                angular_velocity_covariance=gyro_cov,
                linear_acceleration_covariance=acc_cov,
                orientation_covariance=ori_cov,
            )
        )
    return out


def gps_samples(sc: Scenario, rng: np.random.Generator):
    t = np.arange(1, int(sc.duration * sc.gps_rate) + 1) / sc.gps_rate + 0.005
    p, v, acc, yaw, rate = sc.motion(t)
    lx, ly, _ = sc.lever
    c, s = np.cos(yaw), np.sin(yaw)
    ant = p + np.stack([c * lx - s * ly, s * lx + c * ly], axis=-1)
    ant = ant + rng.normal(0, sc.gps_sigma, ant.shape)
    cov = np.diag([sc.gps_sigma**2, sc.gps_sigma**2, (2 * sc.gps_sigma) ** 2]).ravel()
    out = []
    for k in range(len(t)):
        tk = float(t[k])
        status = 2
        xy = ant[k].copy()
        if any(a <= tk < b for a, b in sc.outages):
            status = -1
        for a, b, off in sc.jumps:
            if a <= tk < b:
                xy += np.asarray(off)
        lat, lon = DATUM.to_geodetic(xy[0], xy[1])
        out.append(
            GpsSample(tk, float(lat), float(lon), 10.0, status, cov, COVARIANCE_TYPE_APPROXIMATED)
        )
    return out


def stream(sc: Scenario):
    """Merged IMU and GPS samples in stamp order, as ("imu"|"gps", sample)."""
    rng = np.random.default_rng(sc.seed)
    events = [("imu", s) for s in imu_samples(sc, rng)] + [("gps", s) for s in gps_samples(sc, rng)]
    events.sort(key=lambda e: e[1].stamp)
    return [e for e in events if not any(a <= e[1].stamp < b for a, b in sc.silences)]


def truth_at(sc: Scenario, t: float):
    p, v, _acc, yaw, _r = sc.motion(np.array([t]))
    return p[0], float(yaw[0]), v[0]


def run(sc: Scenario, estimator):
    """Feed the whole stream. Returns (rows, outcomes): rows (N, 8) per IMU epoch = t, estimated
    x, y, true x, y, estimated yaw, true yaw, position sigma; outcomes (kind, stamp, Outcome)."""
    rows = []
    outcomes = []
    for kind, s in stream(sc):
        out = estimator.add_imu(s, s.stamp) if kind == "imu" else estimator.add_gps(s, s.stamp)
        outcomes.append((kind, s.stamp, out))
        if kind == "imu" and estimator.initialized:
            od = estimator.odometry()
            p, yaw, _v = truth_at(sc, od.stamp)
            cov = od.pose_covariance.reshape(6, 6)
            rows.append(
                (
                    od.stamp,
                    od.x,
                    od.y,
                    p[0],
                    p[1],
                    od.yaw,
                    yaw,
                    math.sqrt(max(cov[0, 0], cov[1, 1])),
                )
            )
    return np.array(rows), outcomes
