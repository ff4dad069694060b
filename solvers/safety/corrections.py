"""Explicit collision-avoidance corrections of thesis 6.3.2, as a safety layer (pure numpy).

UAV-UAV velocity correction (6.9)-(6.11). For UAVs ``i`` and ``j`` with
separation ``d_ij = x_i - x_j``, unit vector ``s_ij = d_ij / |d_ij|`` (from
``j`` to ``i``) and relative velocity ``v_r = v_i - v_j``:

``v_c = max(0, -v_r . s_ij)``    closing speed (6.9d, sign corrected)
``t_c = |d_ij| / v_c``            time to collision (6.10a)
``u_avd = k_a v_c^2 / (2 |d_ij|)``  avoidance acceleration (6.10b)
``v_avd = u_avd t_c = k_a v_c / 2``  correction speed (6.10c)
``v_i <- v_i + v_avd s_ij``         (6.11), summed over ``j``

As printed, (6.9d) ``v_c = v_r . s_ij`` is the *opening* speed, and (6.11)
subtracts ``v_avd s_ij``: for separating UAVs that pulls them together, and
for closing ones it pushes apart only because two sign errors cancel. Here
``v_c`` is the closing speed and only closing pairs are corrected. With
``k_a = 1`` a pair in which both UAVs apply the correction stops closing
exactly; the thesis' ``k_a = 2`` reverses the closing speed.

UAV-target PID correction (6.12)-(6.15), in the horizontal plane as printed.
With ``d = x_i - x_q``, ``s = d/|d|``, the range error ``d_e = |d| - d_0``
(6.15b), its integral ``I`` (6.15c) and the range rate ``v_c = (v_i - v_q) . s``:

``u = k_s (s_d - s) - (k_p d_e + k_i I + k_d v_c) s``

where ``s_d = (cos theta_d, sin theta_d)`` is the desired bearing of
(6.14c). Departures from the print, each because the printed form does not
do what the text says: (6.14a)-(6.14b) build ``s_d`` from the *difference*
of two absolute bearings, which is not a direction in any frame, so the
angular-spread goal ``theta_d`` of (6.14c) is used; (6.15d-e) push along
``+s`` (away from the target) when the UAV is too *far*, so the radial terms
here act toward ``d_0``; their integral term ``k_i I`` is a scalar added to
both axes, here it acts along ``s``; and their gain named ``k_d`` multiplies
the range error, so it is ``k_p`` here, with ``k_d`` on the range rate (the
``s . v_r`` of 6.12) and ``k_s`` the thesis' ``k_p`` on the bearing error.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from chase.models import _validate as val

# Separations below this (m) have no direction and are left uncorrected.
_EPS = 1e-9


def closing_geometry(positions: ArrayLike, velocities: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pairwise distance ``|d_ij|`` (m), unit vector ``s_ij`` and closing speed ``-v_r . s_ij`` (m/s), (6.9).

    Parameters
    ----------
    positions, velocities : array_like
        ``(N, dim)``: the thesis uses the horizontal components (``dim = 2``).

    Returns
    -------
    tuple of numpy.ndarray
        ``dist (N, N)``, ``s (N, N, dim)`` (zero on the diagonal and for
        coincident UAVs) and ``closing (N, N)`` (positive when closing).
    """
    x, v = np.asarray(positions, dtype=float), np.asarray(velocities, dtype=float)
    if x.ndim != 2 or v.shape != x.shape:
        raise ValueError(f"positions, velocities: must both have shape (N, dim), got {x.shape}, {v.shape}")
    d = x[:, None, :] - x[None, :, :]
    dist = np.linalg.norm(d, axis=2)
    safe = np.where(dist > _EPS, dist, 1.0)
    s = np.where(dist[..., None] > _EPS, d / safe[..., None], 0.0)
    closing = -np.einsum("ijk,ijk->ij", v[:, None, :] - v[None, :, :], s)
    return dist, s, closing


def avoidance_correction(positions: ArrayLike, velocities: ArrayLike, k_a: float = 2.0) -> np.ndarray:
    """Velocities corrected by (6.10)-(6.11) for every closing pair, ``(N, dim)`` m/s.

    ``v_i + sum_j (k_a v_c,ij / 2) s_ij`` over the pairs with positive closing
    speed ``v_c,ij``; separating or coincident pairs are left alone.
    """
    val.nonnegative("k_a", k_a)
    _, s, closing = closing_geometry(positions, velocities)
    v_avd = 0.5 * k_a * np.maximum(closing, 0.0)
    return np.asarray(velocities, dtype=float) + np.einsum("ij,ijk->ik", v_avd, s)


def avoidance_acceleration(positions: ArrayLike, velocities: ArrayLike, k_a: float = 2.0) -> np.ndarray:
    """``u_avd,ij = k_a v_c^2 / (2 |d_ij|)`` (6.10b) for every pair, ``(N, N)`` m/s^2 (0 if not closing)."""
    val.nonnegative("k_a", k_a)
    dist, _, closing = closing_geometry(positions, velocities)
    v_c = np.maximum(closing, 0.0)
    return np.where(dist > _EPS, k_a * v_c**2 / (2.0 * np.where(dist > _EPS, dist, 1.0)), 0.0)


@dataclass(frozen=True)
class TargetPIDGains:
    """Gains of the UAV-target correction; the thesis prints none.

    Attributes
    ----------
    d_0 : float
        Optimal UAV-target distance ``d_it_o``, m.
    k_s : float
        Bearing-error gain, m/s^2 (the thesis' ``k_p``).
    k_p : float
        Range-error gain, 1/s^2 (the thesis' ``k_d``).
    k_i : float
        Integral gain, 1/s^3.
    k_d : float
        Range-rate gain, 1/s.
    """

    d_0: float = 50.0  # m
    k_s: float = 1.0  # m/s^2
    k_p: float = 0.02  # 1/s^2
    k_i: float = 0.0  # 1/s^3
    k_d: float = 0.3  # 1/s

    def __post_init__(self) -> None:
        val.positive("d_0", self.d_0)
        for name in ("k_s", "k_p", "k_i", "k_d"):
            val.nonnegative(name, getattr(self, name))


def target_pid(uav_pos: ArrayLike, uav_vel: ArrayLike, target_pos: ArrayLike, target_vel: ArrayLike,
               theta_d: float, integral: float, dt: float, gains: TargetPIDGains) -> tuple[np.ndarray, float]:
    """The UAV-target correction (6.13)-(6.15, corrected) in the horizontal plane.

    Parameters
    ----------
    uav_pos, uav_vel, target_pos, target_vel : array_like
        Length 2 or 3 (only ``x, y`` are used), m and m/s.
    theta_d : float
        Desired bearing of the UAV from the target (6.14c), rad.
    integral : float
        ``I``, the integral of the range error so far (6.15c), m s.
    dt : float
        Step, s.
    gains : TargetPIDGains

    Returns
    -------
    tuple of (numpy.ndarray, float)
        The horizontal correction acceleration ``(2,)`` (m/s^2) and the updated
        integral. A UAV exactly above the target has no bearing: zero correction.
    """
    d = np.asarray(uav_pos, dtype=float)[:2] - np.asarray(target_pos, dtype=float)[:2]
    v_r = np.asarray(uav_vel, dtype=float)[:2] - np.asarray(target_vel, dtype=float)[:2]
    dist = float(np.linalg.norm(d))
    d_e = dist - gains.d_0
    integral = float(integral) + d_e * val.positive("dt", dt)
    if dist <= _EPS:
        return np.zeros(2), integral
    s = d / dist
    s_d = np.array([np.cos(theta_d), np.sin(theta_d)])
    radial = gains.k_p * d_e + gains.k_i * integral + gains.k_d * float(v_r @ s)
    return gains.k_s * (s_d - s) - radial * s, integral
