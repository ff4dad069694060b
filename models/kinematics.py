"""Heading-frame kinematics shared by the fixed-wing UAV and the ground target.

All functions take CasADi expressions (SX, MX or DM) for a velocity ``v`` and a
world-frame acceleration ``u`` of dimension 2 or 3 (East-North-Up) and return
expressions, so they serve as Opti constraints and, through the model's named
Functions, as numerical diagnostics. The body frame is the heading frame of
thesis Fig. 3.1 restricted to the horizontal plane: ``x^B`` along the planar
velocity, ``y^B`` to its left, ``z^B`` up.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

# Keeps the heading frame defined when the planar speed vanishes (a stopped
# ground target); far below any speed the models reach in flight.
SPEED_EPS = 1e-9


def as_column(v):
    """A numeric velocity as ``casadi.DM`` (numpy arrays do not mix with MX); symbols unchanged."""
    return ca.DM(np.asarray(v, dtype=float)) if isinstance(v, (list, tuple, np.ndarray)) else v


def planar_speed(v):
    """``|v_xy|``, the quantity of the speed band (3.9a)."""
    return ca.sqrt(v[0] ** 2 + v[1] ** 2 + SPEED_EPS**2)


def heading(v):
    """Heading (course) angle ``phi = atan2(v_y, v_x)`` (thesis 3.2.1)."""
    return ca.atan2(v[1], v[0])


def flight_path_angle(v):
    """Flight-path angle ``sigma = atan2(v_z, |v_xy|)`` (thesis 3.1b-d, corrected: ``docs/deviations.md``)."""
    return ca.atan2(v[2], planar_speed(v))


def body_accel(v, u):
    """Tangential and normal acceleration in the heading frame, (3.9b-c).

    ``a_t = u_x cos(phi) + u_y sin(phi)``, ``a_n = -u_x sin(phi) + u_y cos(phi)``,
    with ``cos(phi), sin(phi)`` taken from ``v`` directly (no ``atan2``).
    Returns ``vertcat(a_t, a_n)`` or ``vertcat(a_t, a_n, u_z)`` in 3D.
    """
    s = planar_speed(v)
    c, sn = v[0] / s, v[1] / s
    a_t = u[0] * c + u[1] * sn
    a_n = -u[0] * sn + u[1] * c
    return ca.vertcat(a_t, a_n, u[2]) if u.shape[0] == 3 else ca.vertcat(a_t, a_n)


def curvature(v, u):
    """Signed planar path curvature ``(v_x u_y - v_y u_x) / |v_xy|^3``, (3.9e)."""
    return (v[0] * u[1] - v[1] * u[0]) / planar_speed(v) ** 3


def turn_rate(v, u):
    """Signed turn rate ``a_n / |v_xy|`` (rad/s), the quantity of (3.10b)."""
    return body_accel(v, u)[1] / planar_speed(v)


def effective_turn_radius(v, r_min, bank_max, g):
    """``r_eff(v) = max(r_min, |v|^2 / (g tan(bank_max)))``, (3.10a) with (3.11).

    A coordinated turn at bank ``gamma`` has ``a_n = g tan(gamma)``, so the
    curvature limit ``1 / r_eff`` keeps the bank angle within ``bank_max``.
    """
    speed2 = ca.sumsqr(v)
    return ca.fmax(r_min, speed2 / (g * ca.tan(bank_max)))


def bank_angle(v, u, g):
    """Bank angle of the coordinated turn that produces ``a_n``: ``atan(a_n / g)``."""
    return ca.atan(body_accel(v, u)[1] / g)
