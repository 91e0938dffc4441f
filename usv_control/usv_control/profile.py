"""Speed schedule eta(s) along a reference path: the vector field's norm coefficient.

The thesis writes the field's norm as eta(x(t)) (eq. 3.5), a function of position; here it is a
function of the arc length s of the nearest point. It equals the cruise speed on straight legs
and slows down where the path bends, so that the fully actuated hull can follow corners
without overshooting into the next lane:

* on an arc of radius r: eta <= sqrt(a_lat r) (centripetal acceleration bound);
* at a sharp joint (a corner too tight to fillet) with deflection phi: the velocity jump
  2 eta sin(phi / 2) is at most ``max_velocity_jump``; a reversal is taken almost at rest;
* at the end of the path: eta <= ``end_speed``, then the boat holds position;
* never below ``min_speed`` (a floor that keeps the boat moving against a headwind);
* between those, |d(eta^2)/ds| <= 2 a_long (speed changes at bounded acceleration), which
  also makes eta continuous, so its derivative along the motion (feedforward) stays bounded.
"""

from __future__ import annotations

import bisect
import math

import numpy as np

from usv_control.path import ARC, ReferencePath


class SpeedProfile:
    """eta(s) (m/s) and d eta / ds (1/s) on a grid of arc lengths, interpolated linearly."""

    def __init__(
        self,
        path: ReferencePath,
        cruise_speed: float,
        lateral_accel: float,
        longitudinal_accel: float,
        end_speed: float,
        max_velocity_jump: float,
        min_speed: float = 0.0,
        spacing: float = 0.05,
    ) -> None:
        for name, value in (
            ("cruise_speed", cruise_speed),
            ("lateral_accel", lateral_accel),
            ("longitudinal_accel", longitudinal_accel),
            ("max_velocity_jump", max_velocity_jump),
        ):
            if not value > 0.0:
                raise ValueError(f"{name} must be > 0, got {value}")
        floor = min(max(min_speed, 1e-3), cruise_speed)
        end_speed = min(max(end_speed, 1e-3), cruise_speed)
        # (interval start, interval end, speed bound) of every constraint.
        limits: list[tuple[float, float, float]] = [(path.length, path.length, end_speed)]
        for k in range(len(path.kind)):
            s0, length = float(path.s0[k]), float(path.element_length[k])
            if path.kind[k] == ARC:
                v = math.sqrt(lateral_accel * float(path.radius[k]))
                limits.append((s0, s0 + length, v))
            if k + 1 < len(path.kind):
                _, _, tx0, ty0, _ = path._eval(k, length)
                _, _, tx1, ty1, _ = path._eval(k + 1, 0.0)
                phi = abs(math.atan2(tx0 * ty1 - ty0 * tx1, tx0 * tx1 + ty0 * ty1))
                if phi > 1e-6:
                    v = max_velocity_jump / (2.0 * math.sin(0.5 * phi))
                    limits.append((s0 + length, s0 + length, v))
        knots = [np.arange(0.0, path.length, spacing), [path.length]]
        knots += [np.array([lo, hi]) for lo, hi, _ in limits]
        s = np.unique(np.clip(np.concatenate(knots), 0.0, path.length))
        v2 = np.full(s.shape, cruise_speed**2)
        two_a = 2.0 * longitudinal_accel
        for lo, hi, v in limits:
            v = min(max(v, floor), cruise_speed)
            reach = (cruise_speed**2 - v * v) / two_a
            i0, i1 = np.searchsorted(s, [lo - reach, hi + reach], side="left")
            i1 = min(i1 + 1, len(s))
            seg = s[i0:i1]
            dist = np.maximum(0.0, np.maximum(lo - seg, seg - hi))
            np.minimum(v2[i0:i1], v * v + two_a * dist, out=v2[i0:i1])
        self.s = s
        self.speed = np.sqrt(v2)
        slope = np.diff(self.speed) / np.maximum(np.diff(s), 1e-12)
        self._slope = np.concatenate((slope, [0.0]))
        self._s_list = s.tolist()
        self._v_list = self.speed.tolist()
        self._slope_list = self._slope.tolist()
        self.cruise_speed = cruise_speed
        self.end_speed = end_speed

    def __call__(self, s: float) -> tuple[float, float]:
        """(eta (m/s), d eta / ds (1/s)) at arc length ``s`` (m)."""
        i = bisect.bisect_right(self._s_list, s) - 1
        if i < 0:
            return self._v_list[0], 0.0
        if i >= len(self._s_list) - 1:
            return self._v_list[-1], 0.0
        slope = self._slope_list[i]
        return self._v_list[i] + slope * (s - self._s_list[i]), slope
