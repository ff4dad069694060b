"""The tracking cost of chapter 7, eq. (7.10), as one CasADi Function shared by the NMPC and gradient OC."""
from __future__ import annotations

import casadi as ca

from chase.models._validate import positive


def tracking_cost(N: int, dt: float) -> ca.Function:
    """Cost of eq. (7.10) as ``Function("tracking_cost", [P, U, R, w], [J])``.

    Inputs are ``P`` (3 x N+1 UAV positions, m), ``U`` (3 x N controls, m/s^2),
    ``R`` (3 x N+1 predicted target positions, m) and ``w = [w_pos, w_u, w_final]``.
    Built once per horizon and used symbolically (inside Opti, in the
    single-shooting gradient) and numerically alike.
    """
    P, U, R = ca.SX.sym("P", 3, N + 1), ca.SX.sym("U", 3, N), ca.SX.sym("R", 3, N + 1)
    w = ca.SX.sym("w", 3)
    e = P - R
    stage = w[0] * ca.sumsqr(e[:, :N]) + w[1] * ca.sumsqr(U)
    J = stage * positive("dt", dt) + w[2] * ca.sumsqr(e[:, N])
    return ca.Function("tracking_cost", [P, U, R, w], [J], ["P", "U", "R", "w"], ["J"])
