"""Cascaded PD control of the rigid-body quadrotor, thesis section 5.3.

An outer position loop turns position and velocity errors into a desired
acceleration (5.13), (5.18); the near-hover inversion (5.14)-(5.16) turns that
acceleration into a thrust and a desired roll and pitch; an inner attitude PD
loop (5.11) gives the body moments; the mixer of :mod:`chase.models.quadrotor`
gives the rotor forces. Plain numpy, one state at a time: this is the evader's
autopilot in simulation, not part of any optimisation.

Every evader behaviour outputs a desired acceleration (``chase.scenarios.evaders``), so
:meth:`QuadrotorController.from_acceleration` is the entry point for them, and
:meth:`QuadrotorController.__call__` the one for hover and trajectory tracking.
"""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from chase.models.params import CascadeGains
from chase.models.quadrotor import Quadrotor


def desired_attitude(acc_des: ArrayLike, yaw_des: float, mass: float, g: float,
                     tilt_max: float = 0.5 * np.pi) -> tuple[float, float, float]:
    """Thrust and desired roll and pitch that produce ``acc_des`` near hover.

    ``u1 = m (g + a_z)`` (5.14c corrected: the printed ``(u1 - g)/m`` is a typo
    for the ``(u1 - m g)/m`` of (5.9c); ``docs/deviations.md``, "Quadrotor"),
    and (5.16)::

        roll_des  = (a_x sin(yaw) - a_y cos(yaw)) / g
        pitch_des = (a_x cos(yaw) + a_y sin(yaw)) / g

    which inverts the linearised (5.9) with the sign of (5.3) (the printed
    (5.9b), (5.14b) have ``+ roll cos(yaw)`` where (5.3) gives ``-``).

    Parameters
    ----------
    acc_des : array_like, shape (3,)
        Desired world-frame acceleration, m/s^2.
    yaw_des : float
        Desired yaw, rad.
    mass, g : float
        kg and m/s^2.
    tilt_max : float
        Desired roll and pitch are clipped to ``+-tilt_max`` (rad).

    Returns
    -------
    roll_des, pitch_des, u1 : float
        rad, rad, N.
    """
    ax, ay, az = np.asarray(acc_des, dtype=float).tolist()
    s, c = math.sin(yaw_des), math.cos(yaw_des)
    roll = min(max((ax * s - ay * c) / g, -tilt_max), tilt_max)
    pitch = min(max((ax * c + ay * s) / g, -tilt_max), tilt_max)
    return roll, pitch, mass * (g + az)


def _wrap(angle: float) -> float:
    """Angle in ``[-pi, pi)`` so the yaw loop turns the short way."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


class QuadrotorController:
    """Hover, trajectory and acceleration-command PD autopilot, (5.11)-(5.18).

    Parameters
    ----------
    model : Quadrotor
        The vehicle; its mass, inertia and mixer are used.
    gains : CascadeGains, optional
        Loop gains; :class:`CascadeGains` defaults.
    """

    def __init__(self, model: Quadrotor, gains: CascadeGains | None = None) -> None:
        self.model = model
        self.gains = gains or CascadeGains()
        self._kp_pos, self._kd_pos = np.asarray(self.gains.kp_pos), np.asarray(self.gains.kd_pos)
        # The attitude loop runs at the plant's inner rate (ten calls per 0.1 s step), on plain floats: numpy's
        # machinery on 3-vectors and a CasADi call for the mixer took most of a quadrotor's step.
        self._inertia = tuple(float(i) for i in model.params.inertia)
        self._kp_att = tuple(float(k) for k in self.gains.kp_att)
        self._kd_att = tuple(float(k) for k in self.gains.kd_att)
        self._unallocate = np.linalg.inv(model.allocation)  # [u1, u2] -> rotor forces, as model.mix

    def __call__(self, x: ArrayLike, pos_des: ArrayLike, vel_des: ArrayLike = (0.0, 0.0, 0.0),
                 acc_des: ArrayLike = (0.0, 0.0, 0.0),
                 yaw_des: float = 0.0, yaw_rate_des: float = 0.0) -> np.ndarray:
        """Rotor forces (N, shape (4,)) that track a position reference.

        Desired acceleration (5.13) with feed-forward:
        ``a_des = a_tr + K_d (v_tr - v) + K_p e_p``, where ``e_p = x_tr - x``
        (``"full"``), or its part normal to the path, ``e_p - (e_p . t) t``
        with ``t = v_tr / |v_tr|`` (``"cross_track"``, (5.18a); the normal and
        binormal of (5.18a) span exactly the plane normal to ``t``). Hover
        (5.15) is the case ``vel_des = acc_des = 0``.
        """
        x = np.asarray(x, dtype=float)
        e_p = np.asarray(pos_des, dtype=float) - x[0:3]
        vel_des = np.asarray(vel_des, dtype=float)
        if self.gains.path_error == "cross_track":
            speed = np.linalg.norm(vel_des)
            if speed > 1e-6:
                tangent = vel_des / speed
                e_p = e_p - (e_p @ tangent) * tangent
        acc = np.asarray(acc_des, dtype=float) + self._kd_pos * (vel_des - x[3:6]) + self._kp_pos * e_p
        return self.from_acceleration(x, acc, yaw_des, yaw_rate_des)

    def from_acceleration(self, x: ArrayLike, acc_des: ArrayLike, yaw_des: float = 0.0,
                          yaw_rate_des: float = 0.0) -> np.ndarray:
        """Rotor forces (N, shape (4,)) that realise a desired acceleration (m/s^2).

        Thrust and desired attitude by :func:`desired_attitude`, then the
        attitude PD (5.11) with ``p_des = q_des = 0``, ``r_des = yaw_rate_des``
        (5.17), scaled by the inertia and with the gyroscopic term cancelled so
        that the gains are those of :class:`CascadeGains`:
        ``u2 = I (K_p e_angle + K_d e_rate) + w x (I w)``.
        With ``compensate_tilt`` the thrust is ``u1 / (cos(roll) cos(pitch))``,
        so its vertical part is the commanded one when tilted; the thesis'
        ``u1 = m (g + a_z)`` sags by ``m g (1 - cos(tilt))``, which the position
        loop then has to correct.
        """
        params = self.model.params
        roll_des, pitch_des, u1 = desired_attitude(acc_des, yaw_des, params.mass, params.g, self.gains.tilt_max)
        roll, pitch, yaw, p, q, r = np.asarray(x, dtype=float)[6:12].tolist()
        if self.gains.compensate_tilt:
            # Floored at the tilt limit so a tumbling vehicle is not sent full thrust.
            u1 = u1 / max(math.cos(roll) * math.cos(pitch), math.cos(self.gains.tilt_max) ** 2)
        (ix, iy, iz), kp, kd = self._inertia, self._kp_att, self._kd_att
        e_angle = (roll_des - roll, pitch_des - pitch, _wrap(yaw_des - yaw))
        e_rate = (-p, -q, yaw_rate_des - r)
        hx, hy, hz = ix * p, iy * q, iz * r  # I w
        u2 = (ix * (kp[0] * e_angle[0] + kd[0] * e_rate[0]) + (q * hz - r * hy),
              iy * (kp[1] * e_angle[1] + kd[1] * e_rate[1]) + (r * hx - p * hz),
              iz * (kp[2] * e_angle[2] + kd[2] * e_rate[2]) + (p * hy - q * hx))
        forces = self._unallocate @ np.array([u1, *u2])
        return np.clip(forces, 0.0, params.f_max)
