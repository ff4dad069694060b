"""The terms of the cooperative cost ``J_comb = w1 J_tr + w2 J_avd + w3 J_alt`` (thesis 6.3-6.16).

Each function builds a CasADi expression (SX, MX or DM inputs; DM gives a
number), so the same formula serves the Opti problem of
:mod:`chase.ocp.cooperative.problem` and numerical checks. Every term is *normalised*, made
dimensionless with a reference that says what a value of 1 means, so that
``w1 + w2 + w3 = 1`` (6.4) splits the priority as the weights say:

- ``J_tr``: the closed-form min-max worst case of (3.13)-(3.14) divided by
  ``2 (|r| + c)^2``, the worst case of a UAV whose second step is zero
  (``s = 0``): 1 means "no better than stopping at ``p_a1``". The reference
  depends only on the state, so the minimiser is the min-max tracker's.
- ``J_avd = J_uu + J_ut + k_spread J_spread`` (6.7):
  ``J_uu`` the avoidance acceleration ``k_a v_c^2 / (2 d_ij)`` of (6.10b), the
  deceleration that stops the closing speed ``v_c`` within the distance
  ``d_ij`` (times the safety factor ``k_a``), as a fraction of the available
  acceleration ``a_ref``, summed over teammates; ``J_ut`` 0 beyond
  ``d_warn`` from the target, 1 at ``d_min``, quadratic in between (and
  beyond); ``J_spread = (1 - cos(theta_i - theta_d_i)) / 2`` in ``[0, 1]``
  with ``theta_i`` the UAV's bearing from the target and ``theta_d_i`` the
  angular-spread goal (6.14c).
- ``J_alt``: (6.16) for one UAV, divided by ``h_band^2``: 1 is an altitude
  error of ``h_band`` (the half-width of the band ``z_d +- h_band`` of 6.3.3).
  The middle term is read as the flight-path-angle penalty
  ``(z_d - z)^2 / d^2`` (see :mod:`chase.ocp.altitude.problem`; as printed it rewards the
  altitude error).

Closing speed. (6.9d) defines ``v_c = v_r . s_ij`` with ``s_ij`` pointing
from ``j`` to ``i``: positive when the UAVs *separate*. We use the closing
speed ``-v_r . s_ij`` and keep only its positive part (a smooth
``max(0, .)``), so separating UAVs cost nothing.
"""
from __future__ import annotations

import math
from typing import Any

import casadi as ca

from chase.ocp.altitude.problem import D_FLOOR
from chase.ocp.minmax import two_step as ts


def smooth_pos(x: Any, eps: float) -> Any:
    """Smooth ``max(0, x)``: ``(x + sqrt(x^2 + eps^2)) / 2``, over-estimating by at most ``eps / 2``."""
    return 0.5 * (x + ca.sqrt(x**2 + eps**2))


def norm(a: Any, eps: float) -> Any:
    """``sqrt(|a|^2 + eps^2)``, differentiable at 0."""
    return ts.smooth_norm(a, eps, ca)


def next_state(p: Any, v: Any, u: Any, dt: float) -> tuple[Any, Any]:
    """Exact zero-order-hold prediction ``p + v dt + u dt^2 / 2``, ``v + u dt`` (m, m/s)."""
    return p + v * dt + 0.5 * u * dt**2, v + u * dt


def spread_angle(index: int, n_uav: int, phase: Any = 0.0) -> Any:
    """Angular-spread goal ``theta_d = phase + index 2 pi / N_u`` (6.14c, ``index = i - 1``), rad."""
    return phase + index * 2.0 * math.pi / n_uav


def tracking(r: Any, s: Any, c: Any, eps: float) -> Any:
    """Normalised min-max worst case ``J_tr = max_e J / (2 (|r| + c)^2)`` (3.13)-(3.14), (6.5).

    ``r = p_g - p_a1``, ``s = p_a2 - p_a1`` (m), ``c = v_gmax dt`` (m); the
    vectors are the channel the term acts on (the horizontal plane in 3D).
    """
    return ts.tracker_kim_worst(r, s, c, eps, ca) / tracking_scale(r, c, eps)


def tracking_scale(r: Any, c: Any, eps: float) -> Any:
    """``2 (|r| + c)^2`` (m^2), the worst case at ``s = 0``: the reference of :func:`tracking`."""
    return 2 * (norm(r, eps) + c) ** 2


def uav_uav(p: Any, v: Any, q: Any, w: Any, k_a: float, a_ref: float, eps: float) -> Any:
    """``J_uu = k_a v_c^2 / (2 d a_ref)`` (6.8)-(6.10b) for one teammate, dimensionless.

    Parameters
    ----------
    p, v : expression
        This UAV's predicted position (m) and velocity (m/s).
    q, w : expression
        The teammate's predicted (broadcast) position and velocity.
    k_a : float
        Avoidance gain of (6.10b) (thesis 6.6.1: 2).
    a_ref : float
        Available acceleration, m/s^2: ``J_uu = k_a`` when stopping the
        closing speed within the distance takes all of it.
    eps : float
        Smoothing of the norm (m) and of ``max(0, .)`` (m/s).
    """
    delta = p - q
    d = norm(delta, eps)
    closing = -ts.dot(v - w, delta) / d
    v_c = smooth_pos(closing, eps)
    return k_a * v_c**2 / (2 * d * a_ref)


def uav_target(p: Any, g: Any, d_min: float, d_warn: float, eps: float) -> Any:
    """``J_ut = (max(0, d_warn - d) / (d_warn - d_min))^2``: 0 beyond ``d_warn``, 1 at ``d = d_min``.

    ``p`` and ``g`` are the UAV's and the target's predicted positions, m.
    """
    d = norm(p - g, eps)
    return (smooth_pos(d_warn - d, eps) / (d_warn - d_min)) ** 2


def spread(p_xy: Any, g_xy: Any, theta_d: Any, eps: float) -> Any:
    """``J_spread = (1 - cos(theta - theta_d)) / 2`` with ``theta`` the bearing of ``p_xy`` from ``g_xy`` (6.14c).

    0 on the goal bearing, 1 opposite it; written with the unit vector
    ``e_d = (cos theta_d, sin theta_d)`` so no angle is computed.
    """
    delta = p_xy - g_xy
    e_d = ca.vertcat(ca.cos(theta_d), ca.sin(theta_d))
    return 0.5 * (1 - ts.dot(e_d, delta) / norm(delta, eps))


def altitude(z: Any, v_z: Any, z_d: Any, d: Any, h_band: float, lambda_a: float, lambda_v: float) -> Any:
    """``J_alt = [(z_d - z)^2 (1 + lambda_a / d^2) + lambda_v v_z^2] / h_band^2`` (6.16, one UAV).

    ``z, v_z`` the UAV's predicted altitude (m) and vertical speed (m/s),
    ``z_d`` the desired altitude (default ``z_target + 200 m``), ``d`` the
    UAV-target distance (m, floored smoothly at :data:`chase.ocp.altitude.problem.D_FLOOR`),
    ``lambda_a`` (m^2) and ``lambda_v`` (s^2) the weights of (6.16).
    """
    e2 = (z_d - z) ** 2
    return (e2 * (1 + lambda_a / (d**2 + D_FLOOR**2)) + lambda_v * v_z**2) / h_band**2
