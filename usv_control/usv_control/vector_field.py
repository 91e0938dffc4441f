"""Path-converging vector field (Rezende et al. 2022; thesis eq. 3.1-3.6), with its time rate.

With s the nearest path point to the position x, D = x - s, T the unit tangent at s:

    G = (2 / pi) atan(k_f |D|),   H = sqrt(1 - G^2),   Psi = eta (-G D / |D| + H T)   (3.3-3.5)

and the desired yaw psi_d = atan2(Psi_y, Psi_x) (3.6). Since G^2 + H^2 = 1 and, at an interior
nearest point, D is normal to T, |Psi| = eta: eta is the commanded speed.

The thesis' norm eta(x(t)) may vary with position. Here the traversal part has the scheduled
speed eta_t(s) (slow in corners, see ``profile``) while the convergent part keeps the cruise
norm eta_c: Psi = -eta_c G D/|D| + eta_t H T. Both parts keep their roles (the first points at
the path, the second along it), and slowing down for a corner never weakens the pull back to
the path: with a proportional-only velocity loop a 5 m/s wind leaves a velocity error of about
0.1 m/s, more than a corner's traversal speed, and a field scaled down as a whole would let the
wind push the boat away from the path there.

The velocity-tracking controller needs dPsi/dt (feedforward M dPsi/dt) and dpsi_d/dt. They are
computed analytically along the measured motion, not by differencing Psi: at an interior nearest
point, with the signed offset e = D . N (N the left normal) and curvature kappa,

    de/dt = v . N,   ds/dt = v . T / (1 - kappa e),   dT/dt = kappa s' N,   dN/dt = -kappa s' T,

and Psi = eta (h(e) T - g(e) N) with g(e) = (2/pi) atan(k_f e) (odd, so smooth across the path)
and h = sqrt(1 - g^2). At a sharp corner or an end of the path (the nearest point is a fixed
point P), D / |D| rotates as the boat moves: d(D/|D|)/dt = (v - (u . v) u) / |D|.

All vectors are in ``map`` (ENU, m, m/s); angles in rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from usv_control.path import Projection

_TWO_OVER_PI = 2.0 / math.pi


@dataclass(frozen=True)
class FieldSample:
    """The field at one position: desired velocity, its rate, desired yaw and yaw rate.

    velocity : Psi (2,), m/s, map.
    rate : dPsi/dt (2,), m/s^2, map, along the measured motion.
    yaw : psi_d (rad, map, from +x counter-clockwise).
    yaw_rate : dpsi_d/dt (rad/s).
    convergence : G, the weight of the convergent component (0 on the path, -> 1 far away).
    """

    velocity: np.ndarray
    rate: np.ndarray
    yaw: float
    yaw_rate: float
    convergence: float


def weights(distance: float | np.ndarray, k_f: float) -> tuple:
    """(G, H) of eq. 3.3-3.4 for a distance |D| (m) to the path and a convergence gain k_f (1/m).

    G -> 0 and H -> 1 on the path (the field runs along it); G -> 1 and H -> 0 far from it
    (the field points straight at it).
    """
    g = _TWO_OVER_PI * np.arctan(k_f * np.abs(distance))
    h = np.sqrt(np.maximum(0.0, 1.0 - g * g))
    if np.ndim(g) == 0:
        return float(g), float(h)
    return g, h


def _yaw_and_rate(psi_x: float, psi_y: float, dpsi_x: float, dpsi_y: float) -> tuple[float, float]:
    n2 = psi_x * psi_x + psi_y * psi_y
    if n2 < 1e-12:
        return 0.0, 0.0
    return math.atan2(psi_y, psi_x), (psi_x * dpsi_y - psi_y * dpsi_x) / n2


def path_field(
    proj: Projection,
    position: np.ndarray,
    velocity: np.ndarray,
    eta: float,
    deta_ds: float,
    k_f: float,
    eta_convergence: float | None = None,
) -> FieldSample:
    """Psi and its rate at ``position`` (m, map) moving at ``velocity`` (m/s, map).

    ``proj`` is the nearest path point (see ``ReferencePath.project``); ``eta`` the traversal
    norm there (m/s) and ``deta_ds`` its slope along the path (1/s); ``k_f`` the convergence
    gain (1/m); ``eta_convergence`` the convergent part's norm (m/s; None: ``eta``, the thesis'
    single norm).
    """
    eta_c = eta if eta_convergence is None else eta_convergence
    tx, ty = float(proj.tangent[0]), float(proj.tangent[1])
    vx, vy = float(velocity[0]), float(velocity[1])
    if proj.interior or proj.distance < 1e-9:
        nx, ny = -ty, tx
        e = proj.offset
        kappa = proj.curvature
        ke = k_f * e
        g = _TWO_OVER_PI * math.atan(ke)
        dg_de = _TWO_OVER_PI * k_f / (1.0 + ke * ke)
        h = math.sqrt(max(1e-18, 1.0 - g * g))
        e_dot = vx * nx + vy * ny
        s_dot = (vx * tx + vy * ty) / max(0.1, 1.0 - kappa * e)
        g_dot = dg_de * e_dot
        h_dot = -g * g_dot / h
        w = kappa * s_dot  # rotation rate of the Frenet frame (rad/s)
        eta_dot = deta_ds * s_dot
        eta_c_dot = eta_dot if eta_convergence is None else 0.0  # one norm, or a fixed one
        # Psi = eta_t h T - eta_c g N;  dT/dt = w N,  dN/dt = -w T
        psi_x = eta * h * tx - eta_c * g * nx
        psi_y = eta * h * ty - eta_c * g * ny
        dpsi_x = (
            eta_dot * h * tx
            + eta * (h_dot * tx + h * w * nx)
            - eta_c_dot * g * nx
            - eta_c * (g_dot * nx - g * w * tx)
        )
        dpsi_y = (
            eta_dot * h * ty
            + eta * (h_dot * ty + h * w * ny)
            - eta_c_dot * g * ny
            - eta_c * (g_dot * ny - g * w * ty)
        )
        conv = abs(g)
    else:
        dx, dy = float(position[0] - proj.point[0]), float(position[1] - proj.point[1])
        d = math.hypot(dx, dy)
        ux, uy = dx / d, dy / d
        kd = k_f * d
        big_g = _TWO_OVER_PI * math.atan(kd)
        big_h = math.sqrt(max(1e-18, 1.0 - big_g * big_g))
        d_dot = ux * vx + uy * vy
        g_dot = _TWO_OVER_PI * k_f / (1.0 + kd * kd) * d_dot
        h_dot = -big_g * g_dot / big_h
        dux, duy = (vx - d_dot * ux) / d, (vy - d_dot * uy) / d
        # The nearest point is fixed (s does not move): eta_t and T are constant.
        psi_x = -eta_c * big_g * ux + eta * big_h * tx
        psi_y = -eta_c * big_g * uy + eta * big_h * ty
        dpsi_x = -eta_c * (g_dot * ux + big_g * dux) + eta * h_dot * tx
        dpsi_y = -eta_c * (g_dot * uy + big_g * duy) + eta * h_dot * ty
        conv = big_g
    yaw, yaw_rate = _yaw_and_rate(psi_x, psi_y, dpsi_x, dpsi_y)
    return FieldSample(
        velocity=np.array([psi_x, psi_y]),
        rate=np.array([dpsi_x, dpsi_y]),
        yaw=yaw,
        yaw_rate=yaw_rate,
        convergence=conv,
    )


def hold_field(
    position: np.ndarray,
    target: np.ndarray,
    velocity: np.ndarray,
    eta: float,
    k_f: float,
    heading: float,
) -> FieldSample:
    """Station-keeping field: the convergent part alone, towards ``target`` (m, map).

    Psi = -eta G(|D|) D / |D| with D = x - target, written as -eta phi(|D|) D with
    phi(d) = G(d) / d (smooth at d = 0, where it equals (2 / pi) k_f), so it is linear near the
    target and never exceeds eta. The desired yaw is the fixed ``heading`` (rad).
    """
    dx, dy = float(position[0] - target[0]), float(position[1] - target[1])
    vx, vy = float(velocity[0]), float(velocity[1])
    d = math.hypot(dx, dy)
    kd = k_f * d
    g_prime = _TWO_OVER_PI * k_f / (1.0 + kd * kd)
    if d < 1e-9:
        phi = _TWO_OVER_PI * k_f
        rate_x, rate_y = -eta * phi * vx, -eta * phi * vy
        conv = 0.0
    else:
        conv = _TWO_OVER_PI * math.atan(kd)
        phi = conv / d
        ux, uy = dx / d, dy / d
        radial = (g_prime - phi) * (ux * vx + uy * vy)
        rate_x = -eta * (phi * vx + radial * ux)
        rate_y = -eta * (phi * vy + radial * uy)
    return FieldSample(
        velocity=np.array([-eta * phi * dx, -eta * phi * dy]),
        rate=np.array([rate_x, rate_y]),
        yaw=heading,
        yaw_rate=0.0,
        convergence=conv,
    )
