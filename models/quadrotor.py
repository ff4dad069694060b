"""Rigid-body quadrotor of thesis section 5.2, as named CasADi Functions.

State (12): ``[x, y, z, vx, vy, vz, roll, pitch, yaw, p, q, r]`` -- world-frame
position (m, East-North-Up) and velocity (m/s), Z-X-Y Euler angles (rad) and
body angular rates (rad/s). Control (4): rotor forces ``F1..F4`` (N), rotor 1
on ``+x_B``, 2 on ``+y_B``, 3 on ``-x_B``, 4 on ``-y_B``; rotors 1 and 3 spin
so that their drag moment points along ``+z_B``.

The dynamics clip each rotor force to ``[0, F_max]`` before forming thrust and
moments (rotor saturation), so any input, also an infeasible one from a
controller, is flown as the real vehicle would. The clip is the identity
inside the box; optimal-control problems should therefore impose
``u_min <= F <= u_max`` as constraints, where the clip never acts, and start
their guesses strictly inside the box, where its derivative is defined.
"""
from __future__ import annotations

from typing import TypeVar

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from chase.models._validate import vector
from chase.models.discretise import rk4
from chase.models.params import QuadrotorParams

STATE_NAMES = ("x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw", "p", "q", "r")
CONTROL_NAMES = ("F1", "F2", "F3", "F4")

# Symbolic (SX, MX) or numeric (DM), as Opti and simulation use them: one kind per call, as CasADi
# does not mix SX and MX in one expression.
Expr = TypeVar("Expr", ca.SX, ca.MX, ca.DM)


def rotation_matrix(roll: Expr, pitch: Expr, yaw: Expr) -> Expr:
    """Body-to-world rotation ``R = R_z(yaw) R_x(roll) R_y(pitch)``, (5.3)."""
    cf, sf = ca.cos(roll), ca.sin(roll)
    ct, st = ca.cos(pitch), ca.sin(pitch)
    cp, sp = ca.cos(yaw), ca.sin(yaw)
    return ca.vertcat(
        ca.horzcat(cp * ct - sf * sp * st, -cf * sp, cp * st + ct * sf * sp),
        ca.horzcat(ct * sp + cp * sf * st, cf * cp, sp * st - cp * ct * sf),
        ca.horzcat(-cf * st, sf, cf * ct),
    )


def euler_rates(roll: Expr, pitch: Expr, omega: Expr) -> Expr:
    """Euler-angle rates from body rates, the inverse of (5.2).

    (5.2) is ``omega = W(roll, pitch) [roll', pitch', yaw']`` with
    ``det W = cos(roll)``; its inverse is written out so the expression stays
    small. Singular at ``roll = +-pi/2`` (gimbal lock of the Z-X-Y sequence).
    """
    cf, sf = ca.cos(roll), ca.sin(roll)
    ct, st = ca.cos(pitch), ca.sin(pitch)
    p, q, r = omega[0], omega[1], omega[2]
    return ca.vertcat(
        ct * p + st * r,
        (sf * st * p + cf * q - sf * ct * r) / cf,
        (-st * p + ct * r) / cf,
    )


def allocation_matrix(params: QuadrotorParams) -> np.ndarray:
    """``[u1; u2] = A F``: total thrust (5.6) and body moments (5.7b), shape (4, 4)."""
    arm, delta = params.arm, params.drag_ratio
    return np.array([
        [1.0, 1.0, 1.0, 1.0],
        [0.0, arm, 0.0, -arm],
        [-arm, 0.0, arm, 0.0],
        [delta, -delta, delta, -delta],
    ])


class Quadrotor:
    """The rigid-body quadrotor of thesis section 5.2: named Functions, names and bounds.

    Parameters
    ----------
    params : QuadrotorParams, optional
        Physical parameters; by default the 0.18 kg frame of ``QuadrotorParams``.
    n_sub : int
        RK4 sub-steps of :attr:`rk4`.

    Attributes
    ----------
    dynamics : casadi.Function
        ``quadrotor(x[12], F[4]) -> xdot[12]``, (5.2)-(5.7) with rotor clipping.
    rk4 : casadi.Function
        ``(x, u, dt) -> x_next``, RK4 with ``n_sub`` sub-steps of ``dynamics``.
    mix : casadi.Function
        ``mix(u1, u2[3]) -> F[4]``: thrust (N) and moments (N m) to rotor
        forces, ``F = A^-1 [u1; u2]`` clipped to ``[0, F_max]``.
    unmix : casadi.Function
        ``unmix(F[4]) -> (u1, u2[3])``: ``[u1; u2] = A F``, (5.6)-(5.7b).
    allocation : numpy.ndarray
        ``A`` of :func:`allocation_matrix`.
    state_names, control_names : tuple of str
    x_min, x_max, u_min, u_max : numpy.ndarray
        Bounds; roll is kept inside ``[-pi/2, pi/2]``, where (5.2) is invertible
        in the interior, and each rotor force in ``[0, F_max]``.

    Notes
    -----
    Translational dynamics (5.5): ``m a = -m g e_z + R (sum F_i) e_z``.
    Rotational dynamics (5.7), with the inertia in the gyroscopic term that the
    thesis drops: ``I w' = tau - w x (I w)``,
    ``tau = [L (F2 - F4), L (F3 - F1), delta (F1 - F2 + F3 - F4)]``.
    """

    nx, nu = len(STATE_NAMES), len(CONTROL_NAMES)
    state_names, control_names = STATE_NAMES, CONTROL_NAMES

    def __init__(self, params: QuadrotorParams | None = None, n_sub: int = 4) -> None:
        self.params = params = params or QuadrotorParams()
        alloc = allocation_matrix(params)
        inertia = ca.DM(np.diag(params.inertia))
        inertia_inv = ca.DM(np.diag(1.0 / np.asarray(params.inertia)))

        x, forces = ca.SX.sym("x", self.nx), ca.SX.sym("F", self.nu)
        vel, roll, pitch, yaw, omega = x[3:6], x[6], x[7], x[8], x[9:12]
        wrench = ca.mtimes(ca.DM(alloc), ca.fmin(ca.fmax(forces, 0.0), params.f_max))
        thrust, moments = wrench[0], wrench[1:4]
        acc = rotation_matrix(roll, pitch, yaw)[:, 2] * thrust / params.mass - ca.vertcat(0.0, 0.0, params.g)
        omega_dot = ca.mtimes(inertia_inv, moments - ca.cross(omega, ca.mtimes(inertia, omega)))
        xdot = ca.vertcat(vel, acc, euler_rates(roll, pitch, omega), omega_dot)
        self.dynamics = ca.Function("quadrotor", [x, forces], [xdot], ["x", "F"], ["xdot"])
        self.rk4 = rk4(self.dynamics, n_sub, name="quadrotor_rk4")

        u1, u2 = ca.SX.sym("u1"), ca.SX.sym("u2", 3)
        f_mix = ca.mtimes(ca.DM(np.linalg.inv(alloc)), ca.vertcat(u1, u2))
        self.mix = ca.Function("mix", [u1, u2], [ca.fmin(ca.fmax(f_mix, 0.0), params.f_max)],
                               ["u1", "u2"], ["F"])
        w_out = ca.mtimes(ca.DM(alloc), forces)
        self.unmix = ca.Function("unmix", [forces], [w_out[0], w_out[1:4]], ["F"], ["u1", "u2"])

        self.allocation = alloc
        self.x_max = np.full(self.nx, np.inf)
        self.x_max[6] = 0.5 * np.pi
        self.x_min = -self.x_max
        self.u_min = np.zeros(self.nu)
        self.u_max = np.full(self.nu, params.f_max)
        for array in (self.allocation, self.x_min, self.x_max, self.u_min, self.u_max):
            array.flags.writeable = False

    def hover_state(self, position: ArrayLike = (0.0, 0.0, 0.0), yaw: float = 0.0) -> np.ndarray:
        """State at rest at ``position`` (m) with heading ``yaw`` (rad)."""
        x = np.zeros(self.nx)
        x[0:3] = vector("position", position, 3)
        x[8] = yaw
        return x

    def hover_input(self) -> np.ndarray:
        """Rotor forces of the hover equilibrium, ``F_i = m g / 4`` (5.8)."""
        return np.full(self.nu, self.params.hover_force)
