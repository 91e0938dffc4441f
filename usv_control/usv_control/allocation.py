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
        if self.null is not None:
            nv = self.null
            movable = np.abs(nv) > 1e-12
            self._movable = movable
            nm = nv[movable]
            lo, hi = self.lower[movable], self.upper[movable]
            # lambda >= la + sigma * lb (lower bounds), lambda <= ua + sigma * ub (upper bounds),
            # with lb, ub multiplying f0 (filled per call).
            self._la = np.where(nm > 0, lo / nm, hi / nm)
            self._ua = np.where(nm > 0, hi / nm, lo / nm)
            self._inv_n = 1.0 / nm
            self._fixed = ~movable
            self._any_fixed = bool(np.any(self._fixed))  # constants of the matrix and limits,
            self._tol = _TOL * float(self.upper.max())  # not recomputed per call

    def allocate(self, wrench: np.ndarray) -> AllocationResult:
        """Forces (N) delivering ``wrench`` [Fx N, Fy N, Mz N m] (base_link), or as much of it
        as the limits allow in the same direction. A non-finite demand gives zero forces."""
        try:
            tau = np.asarray(wrench, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            tau = np.full(1, np.nan)
        if tau.shape != (3,) or not np.all(np.isfinite(tau)):
            return AllocationResult(self._zero.copy(), np.zeros(3), False, 0.0, False)
        f0 = self.pinv @ tau
        if self.null is None:
            sigma = self._scale_without_null(f0)
            forces = sigma * f0
        else:
            sigma, lam = self._scale_with_null(f0)
            forces = sigma * f0 + lam * self.null
        np.clip(forces, self.lower, self.upper, out=forces)  # rounding only
        return AllocationResult(
            forces=forces,
            delivered=self.matrix @ forces,
            saturated=sigma < 1.0 - 1e-12,
            scale=sigma,
        )

    def _scale_without_null(self, f0: np.ndarray) -> float:
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(f0 > 0, self.upper / f0, np.where(f0 < 0, self.lower / f0, np.inf))
        return float(min(1.0, ratio.min()))

    def _scale_with_null(self, f0: np.ndarray) -> tuple[float, float]:
        fm = f0[self._movable]
        lb = -fm * self._inv_n  # same slope for the lower and upper bound of one thruster
        # Pair (lower k, upper j) is feasible while la_k + sigma lb_k <= ua_j + sigma lb_j.
        coef = lb[:, None] - lb[None, :]
        rhs = self._ua[None, :] - self._la[:, None]
        sigma = 1.0
        tol = self._tol
        crossing = coef > 1e-15
        if np.any(crossing):
            sigma = min(sigma, float(np.min((rhs[crossing] + tol) / coef[crossing])))
        if self._any_fixed:
            sigma = min(sigma, self._scale_without_null(np.where(self._fixed, f0, 0.0)))
        sigma = max(0.0, sigma)
        low = float(np.max(self._la + sigma * lb))
        high = float(np.min(self._ua + sigma * lb))
        lam = min(max(0.0, low), high) if low <= high else 0.5 * (low + high)
        return sigma, lam
