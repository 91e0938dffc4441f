"""Gains and tuning of the path follower, in one dataclass (also the node's parameters).

Defaults are the shipped tuning, the values of config/follower.yaml (a test keeps the two
equal): the thesis' simulation gains (Table 5.1a) with an integral term, yaw damping and the
hull-drag feedforward. The thesis' two sets are written once, as the parameter files that
layer them over these defaults: config/gains_sim.yaml (Table 5.1a) and
config/gains_experiment.yaml (Table 5.1b).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields


def _doc(text: str, range: tuple[float, float], live: bool = False) -> dict:
    """Field metadata for ``usv_common.ros.params.declare_config``: description, inclusive
    bounds (declared in the parameter descriptor) and whether the value may change while the
    boat follows a path (every gain but corner_radius, which shapes the path when it loads)."""
    return {"doc": text, "range": range, "live": live}


@dataclass
class FollowerGains:
    """Vector field, velocity tracking and path-shaping parameters (SI units)."""

    # Vector field (eq. 3.3-3.5)
    eta: float = field(
        default=0.5,
        metadata=_doc(
            "cruise speed: norm of the field on straight legs, m/s", range=(0.01, 3.0), live=True
        ),
    )
    k_f: float = field(
        default=8.0,
        metadata=_doc(
            "convergence gain of G = 2/pi atan(k_f |D|), 1/m", range=(0.0, 100.0), live=True
        ),
    )
    # Velocity tracking (eq. 3.9): force per velocity error, in map, rotated to base_link
    k_p: float = field(
        default=20.0,
        metadata=_doc(
            "proportional gain on the velocity error, N/(m/s)", range=(0.0, 1000.0), live=True
        ),
    )
    k_i: float = field(
        default=2.0,
        metadata=_doc(
            "integral gain on the velocity error (removes wind's offset), N/m",
            range=(0.0, 1000.0),
            live=True,
        ),
    )
    k_d: float = field(
        default=0.0,
        metadata=_doc(
            "derivative gain on the velocity error, N/(m/s^2)", range=(0.0, 1000.0), live=True
        ),
    )
    # Yaw tracking (eq. 3.10)
    k_p_psi: float = field(
        default=5.0, metadata=_doc("proportional yaw gain, N m/rad", range=(0.0, 500.0), live=True)
    )
    k_i_psi: float = field(
        default=0.0, metadata=_doc("integral yaw gain, N m/(rad s)", range=(0.0, 500.0), live=True)
    )
    k_d_psi: float = field(
        default=1.0,
        metadata=_doc(
            "derivative yaw gain on (dpsi_d/dt - r), N m s/rad (damps the yaw loop)",
            range=(0.0, 500.0),
            live=True,
        ),
    )
    # Feedforward
    drag_feedforward: float = field(
        default=1.0,
        metadata=_doc(
            "fraction (0..1) of the vehicle model's hull drag at the desired velocity "
            "added as feedforward (0 = thesis controller)",
            range=(0.0, 1.0),
            live=True,
        ),
    )
    feedforward_filter: float = field(
        default=0.1,
        metadata=_doc(
            "time constant of the filter differentiating dpsi_d/dt, s",
            range=(0.001, 10.0),
            live=True,
        ),
    )
    # Anti-windup
    integral_force_limit: float = field(
        default=6.0,
        metadata=_doc("bound of |k_i * integral of e_v|, N", range=(0.0, 100.0), live=True),
    )
    integral_torque_limit: float = field(
        default=2.0,
        metadata=_doc("bound of |k_i_psi * integral of e_psi|, N m", range=(0.0, 100.0), live=True),
    )
    # Path shaping and speed schedule
    corner_radius: float = field(
        default=0.25,
        metadata=_doc(
            "radius of the arcs that round the plan's corners, m (0 = sharp)", range=(0.0, 10.0)
        ),
    )
    lateral_accel: float = field(
        default=0.3,
        metadata=_doc(
            "centripetal acceleration bound on arcs: eta <= sqrt(a r), m/s^2",
            range=(0.01, 5.0),
            live=True,
        ),
    )
    longitudinal_accel: float = field(
        default=0.3,
        metadata=_doc(
            "rate of change of the scheduled speed along the path, m/s^2",
            range=(0.01, 5.0),
            live=True,
        ),
    )
    max_velocity_jump: float = field(
        default=0.05,
        metadata=_doc(
            "velocity step allowed at a corner left sharp, m/s", range=(0.001, 2.0), live=True
        ),
    )
    min_speed: float = field(
        default=0.1,
        metadata=_doc(
            "floor of the scheduled speed, m/s: above the velocity error a "
            "proportional-only loop leaves in wind, so the boat never stalls",
            range=(0.001, 2.0),
            live=True,
        ),
    )
    end_speed: float = field(
        default=0.1,
        metadata=_doc("scheduled speed at the end of the path, m/s", range=(0.001, 2.0), live=True),
    )
    arrival_radius: float = field(
        default=0.3,
        metadata=_doc(
            "distance to the path's end at which the boat holds there, m",
            range=(0.01, 10.0),
            live=True,
        ),
    )
    search_back: float = field(
        default=0.5,
        metadata=_doc(
            "nearest-point search window behind the progress, m of arc",
            range=(0.0, 10.0),
            live=True,
        ),
    )
    search_ahead: float = field(
        default=1.0,
        metadata=_doc(
            "nearest-point search window ahead of the progress, m of arc; keep it "
            "below the lane spacing so the search cannot reach the next lane",
            range=(0.01, 10.0),
            live=True,
        ),
    )
    max_dt: float = field(
        default=0.5,
        metadata=_doc(
            "a longer gap between updates restarts integrators and filters, s",
            range=(0.01, 10.0),
            live=True,
        ),
    )

    progress_timeout: float = field(
        default=30.0,
        metadata=_doc(
            "s following the path with less than progress_distance of progress (a leg too "
            "short to turn on, a waypoint the boat circles) before the follower advances "
            "search_ahead along the path past it; 0 = never",
            range=(0.0, 3600.0),
            live=True,
        ),
    )
    progress_distance: float = field(
        default=0.5,
        metadata=_doc(
            "progress along the path that restarts the progress_timeout clock, m",
            range=(0.01, 100.0),
            live=True,
        ),
    )

    def __post_init__(self) -> None:
        for f in fields(FollowerGains):  # not a subclass's extra fields
            value = getattr(self, f.name)
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise ValueError(f"{f.name} must be a finite number, got {value!r}")
        positive = (
            "eta",
            "k_f",
            "lateral_accel",
            "longitudinal_accel",
            "max_velocity_jump",
            "min_speed",
            "end_speed",
            "arrival_radius",
            "search_ahead",
            "max_dt",
            "feedforward_filter",
            "progress_distance",
        )
        for name in positive:
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        nonneg = (
            "k_p",
            "k_i",
            "k_d",
            "k_p_psi",
            "k_i_psi",
            "k_d_psi",
            "corner_radius",
            "search_back",
            "integral_force_limit",
            "integral_torque_limit",
            "progress_timeout",
        )
        for name in nonneg:
            if getattr(self, name) < 0.0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if not 0.0 <= self.drag_feedforward <= 1.0:
            raise ValueError(f"drag_feedforward must be in [0, 1], got {self.drag_feedforward}")
        if self.min_speed > self.eta:
            raise ValueError(f"min_speed ({self.min_speed}) must not exceed eta ({self.eta})")
        if self.end_speed > self.eta:
            raise ValueError(f"end_speed ({self.end_speed}) must not exceed eta ({self.eta})")
