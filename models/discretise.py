"""Discretisations of continuous dynamics, each returned as a ``casadi.Function``.

Every discrete model maps ``(x, u, dt, *extra) -> x_next`` with named inputs and
outputs, so the same object serves inside ``casadi.Opti`` (symbolic ``dt`` or a
number) and in simulation (numbers in, ``casadi.DM`` out).

- :func:`euler` is explicit Euler, thesis eq. (3.5); on the double integrator it
  reproduces the matrices ``F_a, G_a`` of eq. (3.6) exactly.
- :func:`zoh` is the exact zero-order-hold discretisation of the double
  integrator: ``p+ = p + v dt + u dt^2 / 2``, ``v+ = v + u dt``.
- :func:`rk4` is classical Runge-Kutta with ``n_sub`` equal sub-steps, for the
  nonlinear models (quadrotor, projectile).
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from chase.models._validate import positive


def double_integrator_matrices(dim: int) -> tuple[np.ndarray, np.ndarray]:
    """Continuous-time ``A, B`` of the double integrator, thesis eq. (3.2a).

    Parameters
    ----------
    dim : int
        Spatial dimension, 2 or 3; the state is ``[p(dim), v(dim)]``.
    """
    if dim not in (2, 3):
        raise ValueError(f"dim: must be 2 or 3, got {dim!r}")
    eye, zero = np.eye(dim), np.zeros((dim, dim))
    return np.block([[zero, eye], [zero, zero]]), np.vstack([zero, eye])


def euler_matrices(dim: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``F_a, G_a`` of thesis eq. (3.6): ``F = [[I, dt I], [0, I]]``, ``G = [[0], [dt I]]``."""
    dt = positive("dt", dt)
    a, b = double_integrator_matrices(dim)
    return np.eye(2 * dim) + dt * a, dt * b


def zoh_matrices(dim: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold ``F, G`` of the double integrator (``G`` has ``dt^2/2`` on position)."""
    dt = positive("dt", dt)
    eye, zero = np.eye(dim), np.zeros((dim, dim))
    return np.block([[eye, dt * eye], [zero, eye]]), np.vstack([0.5 * dt**2 * eye, dt * eye])


def double_integrator(dim: int, name: str = "double_integrator") -> ca.Function:
    """``xdot = A x + B u`` of thesis eq. (3.2a) as ``Function(name, [x, u], [xdot])``."""
    a, b = double_integrator_matrices(dim)
    x, u = ca.SX.sym("x", 2 * dim), ca.SX.sym("u", dim)
    return ca.Function(name, [x, u], [ca.mtimes(a, x) + ca.mtimes(b, u)], ["x", "u"], ["xdot"])


def _signature(f: ca.Function) -> tuple[list[ca.SX], list[str]]:
    """Fresh symbols for ``f``'s inputs after ``x, u`` (parameters such as wind)."""
    extra = [ca.SX.sym(f.name_in(i), f.sparsity_in(i)) for i in range(2, f.n_in())]
    return extra, [f.name_in(i) for i in range(2, f.n_in())]


def euler(f: ca.Function, name: str | None = None) -> ca.Function:
    """Explicit Euler ``x+ = x + dt f(x, u, ...)``, thesis eq. (3.5).

    Parameters
    ----------
    f : casadi.Function
        Continuous dynamics with inputs ``x, u`` and optionally further parameters.
    """
    x, u, dt = ca.SX.sym("x", f.sparsity_in(0)), ca.SX.sym("u", f.sparsity_in(1)), ca.SX.sym("dt")
    extra, names = _signature(f)
    x_next = x + dt * f(x, u, *extra)
    return ca.Function(name or f"{f.name()}_euler", [x, u, dt, *extra], [x_next],
                       ["x", "u", "dt", *names], ["x_next"])


def zoh(dim: int, name: str = "double_integrator_zoh") -> ca.Function:
    """Exact zero-order hold of the double integrator as ``Function(name, [x, u, dt], [x_next])``."""
    x, u, dt = ca.SX.sym("x", 2 * dim), ca.SX.sym("u", dim), ca.SX.sym("dt")
    p, v = x[:dim], x[dim:]
    x_next = ca.vertcat(p + v * dt + 0.5 * dt**2 * u, v + dt * u)
    return ca.Function(name, [x, u, dt], [x_next], ["x", "u", "dt"], ["x_next"])


def rk4(f: ca.Function, n_sub: int = 4, name: str | None = None) -> ca.Function:
    """Classical RK4 over ``dt`` split into ``n_sub`` equal sub-steps, ``u`` held constant.

    Parameters
    ----------
    f : casadi.Function
        Continuous dynamics with inputs ``x, u`` and optionally further parameters,
        which are held constant over the step like ``u``.
    n_sub : int
        Number of sub-steps (>= 1).
    """
    if not isinstance(n_sub, (int, np.integer)) or n_sub < 1:
        raise ValueError(f"n_sub: must be an integer >= 1, got {n_sub!r}")
    x, u, dt = ca.SX.sym("x", f.sparsity_in(0)), ca.SX.sym("u", f.sparsity_in(1)), ca.SX.sym("dt")
    extra, names = _signature(f)
    h = dt / n_sub
    xk = x
    for _ in range(int(n_sub)):
        k1 = f(xk, u, *extra)
        k2 = f(xk + 0.5 * h * k1, u, *extra)
        k3 = f(xk + 0.5 * h * k2, u, *extra)
        k4 = f(xk + h * k3, u, *extra)
        xk = xk + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function(name or f"{f.name()}_rk4", [x, u, dt, *extra], [xk],
                       ["x", "u", "dt", *names], ["x_next"])
