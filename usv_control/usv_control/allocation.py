"""Thrust allocation: body wrench [Fx, Fy, Mz] -> forces of the four tilted thrusters (4.2.3).

B (3 x 4) is ``usv_common.vehicle.VehicleModel.thruster_matrix``, derived from each thruster's
position and direction (the simulator uses the same). The thesis uses f = B^+ tau (eq. 4.1).
Real thrusters saturate, with different forward and reverse limits, so:

1. f0 = B^+ tau, the minimum-norm solution. With 4 thrusters and 3 DOF, B has a 1-D null space
   n: every f = f0 + lambda n delivers the same wrench. If some lambda puts every force inside
   [-max_reverse, +max_forward], take the one nearest 0 (smallest forces that deliver tau).
2. Otherwise deliver sigma tau with the largest sigma in [0, 1] for which some lambda is
   feasible: the wrench keeps its direction and is scaled down as little as possible. Each
   thruster bounds lambda from below or above by a line in sigma; the feasible set is empty
   exactly when a lower bound crosses an upper bound, so sigma_max is the smallest crossing
   (closed form over the 4 x 4 bound pairs, no LP).

The result says what was delivered (B f) and whether the demand was saturated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from usv_common.vehicle import DEFAULT_VEHICLE, VehicleModel

#: Relative tolerance (of the thrust limits) for feasibility, covering rounding only.
_TOL = 1e-12


@dataclass(frozen=True)
class AllocationResult:
    """forces (n,) N per thruster (vehicle order); delivered (3,) = B @ forces [N, N, N m];
    saturated: the demanded wrench could not be delivered in full; scale: delivered fraction
    sigma of the demand (1 when not saturated); valid: False when the demand was not finite
    (then every force is zero)."""

    forces: np.ndarray
    delivered: np.ndarray
    saturated: bool
    scale: float = 1.0
    valid: bool = True


class ThrustAllocator:
    """Allocates body wrenches to thrusters within their forward and reverse limits."""

    def __init__(self, vehicle: VehicleModel = DEFAULT_VEHICLE) -> None:
        self.vehicle = vehicle
        self.matrix = vehicle.thruster_matrix
        self.pinv = np.linalg.pinv(self.matrix)
        self.lower = vehicle.thrust_lower
        self.upper = vehicle.thrust_upper
        n = self.matrix.shape[1]
        _, sv, vt = np.linalg.svd(self.matrix)
        rank = int(np.sum(sv > 1e-9 * sv[0]))
        if n - rank > 1:
            raise ValueError(
                f"allocation supports a null space of dimension <= 1, got {n - rank} "
                f"({n} thrusters, rank {rank})"
            )
        self.null = vt[-1] if n - rank == 1 else None
        self._zero = np.zeros(n)
        # Per call the work is on 3- and 4-vectors: plain floats (a numpy call costs more than
        # its arithmetic at this size; the allocation runs in the follower and the allocator
        # at every control cycle). Constants of the matrix and limits, kept as float lists.
        self._pinv_rows = self.pinv.tolist()
        self._matrix_rows = self.matrix.tolist()
        self._lo, self._hi = self.lower.tolist(), self.upper.tolist()
        self._tol = _TOL * float(self.upper.max())
        self._null = self.null.tolist() if self.null is not None else None
        if self._null is not None:
            movable = [abs(v) > 1e-12 for v in self._null]
            # Movable thruster k: lambda >= la_k + sigma lb_k and lambda <= ua_k + sigma lb_k,
            # with lb_k = -f0_k / n_k (filled per call).
            self._movable = [k for k, m in enumerate(movable) if m]
            self._fixed = [k for k, m in enumerate(movable) if not m]
            nm = [self._null[k] for k in self._movable]
            lo = [self._lo[k] for k in self._movable]
            hi = [self._hi[k] for k in self._movable]
            self._la = [
                lo_k / n if n > 0 else hi_k / n for n, lo_k, hi_k in zip(nm, lo, hi, strict=True)
            ]
            self._ua = [
                hi_k / n if n > 0 else lo_k / n for n, lo_k, hi_k in zip(nm, lo, hi, strict=True)
            ]
            self._inv_n = [1.0 / n for n in nm]

    def allocate(self, wrench: np.ndarray) -> AllocationResult:
        """Forces (N) delivering ``wrench`` [Fx N, Fy N, Mz N m] (base_link), or as much of it
        as the limits allow in the same direction. A non-finite demand gives zero forces."""
        try:
            tau = np.asarray(wrench, dtype=float).reshape(-1).tolist()
        except (TypeError, ValueError):
            tau = []
        if len(tau) != 3 or not all(map(math.isfinite, tau)):
            return AllocationResult(self._zero.copy(), np.zeros(3), False, 0.0, False)
        t0, t1, t2 = tau
        f0 = [p0 * t0 + p1 * t1 + p2 * t2 for p0, p1, p2 in self._pinv_rows]
        if self._null is None:
            sigma = _scale_without_null(f0, self._lo, self._hi, range(len(f0)))
            forces = [sigma * f for f in f0]
        else:
            sigma, lam = self._scale_with_null(f0)
            forces = [sigma * f + lam * n for f, n in zip(f0, self._null, strict=True)]
        # clip: rounding only
        forces = [
            lo if f < lo else hi if f > hi else f
            for f, lo, hi in zip(forces, self._lo, self._hi, strict=True)
        ]
        delivered = [
            sum(b * f for b, f in zip(row, forces, strict=True)) for row in self._matrix_rows
        ]
        return AllocationResult(
            forces=np.array(forces),
            delivered=np.array(delivered),
            saturated=sigma < 1.0 - 1e-12,
            scale=sigma,
        )

    def _scale_with_null(self, f0: list[float]) -> tuple[float, float]:
        lb = [-f0[k] * inv for k, inv in zip(self._movable, self._inv_n, strict=True)]
        la, ua, tol = self._la, self._ua, self._tol
        # Pair (lower k, upper j) is feasible while la_k + sigma lb_k <= ua_j + sigma lb_j:
        # it bounds sigma where lb_k - lb_j > 0.
        sigma = 1.0
        for k, lb_k in enumerate(lb):
            for j, lb_j in enumerate(lb):
                coef = lb_k - lb_j
                if coef > 1e-15:
                    sigma = min(sigma, (ua[j] - la[k] + tol) / coef)
        if self._fixed:
            sigma = min(sigma, _scale_without_null(f0, self._lo, self._hi, self._fixed))
        sigma = max(0.0, sigma)
        low = max(a + sigma * b for a, b in zip(la, lb, strict=True))
        high = min(u + sigma * b for u, b in zip(ua, lb, strict=True))
        lam = min(max(0.0, low), high) if low <= high else 0.5 * (low + high)
        return sigma, lam


def _scale_without_null(f0: list[float], lower: list[float], upper: list[float], indices) -> float:
    """The largest sigma <= 1 with sigma f0_i within [lower_i, upper_i] for i in ``indices``."""
    sigma = 1.0
    for i in indices:
        f = f0[i]
        if f > 0.0:
            sigma = min(sigma, upper[i] / f)
        elif f < 0.0:
            sigma = min(sigma, lower[i] / f)
    return sigma
