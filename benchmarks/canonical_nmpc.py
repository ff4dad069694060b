"""The canonical NMPC problem of the benchmarks (``benchmarks/README.md``), standalone (casadi and numpy only).

3D point-mass UAV ``x = [p, v]``, ``u`` = acceleration, exact zero-order hold,
``dt = 0.1 s``, ``N = 20``; ``-5 <= u_i <= 5``; ``|v| <= 20`` at stages 1..N; cost

    sum_{k<N} (|p_k - r_k|^2 + 0.1 |u_k|^2) dt + 10 |p_N - r_N|^2

with ``r_k`` the constant-velocity prediction of a target on
``[60 cos(0.1 t), 60 sin(0.1 t), 30]``; the UAV starts at ``p = [100, -50, 0]``,
``v = [0, 10, 0]``; 300 closed-loop steps, the plant the same exact ZOH.

Two ways to solve it at every step, both with IPOPT:

- ``naive``: the Opti problem built from scratch and solved cold each step;
- ``built once``: one Opti with parameters for ``x0`` and the prediction,
  compiled with ``opti.to_function`` and warm started from the previous
  solution shifted by one stage (primal and dual).

Run ``python benchmarks/canonical_nmpc.py [--steps 300]``; it prints the median,
90th percentile and maximum step time, the closed-loop cost and the largest
control difference between the two. ``chase bench`` runs the same problem with
every backend of the toolkit.
"""
from __future__ import annotations

import argparse
import time

import casadi as ca
import numpy as np

DT, N, U_MAX, V_MAX, W_POS, W_U, W_FINAL = 0.1, 20, 5.0, 20.0, 1.0, 0.1, 10.0
X0 = np.array([100.0, -50.0, 0.0, 0.0, 10.0, 0.0])
F = np.block([[np.eye(3), DT * np.eye(3)], [np.zeros((3, 3)), np.eye(3)]])
G = np.vstack([0.5 * DT**2 * np.eye(3), DT * np.eye(3)])
IPOPT = {"print_level": 0, "sb": "yes", "tol": 1e-8}


def target(t: float) -> tuple[np.ndarray, np.ndarray]:
    """Target position (m) and velocity (m/s) at time ``t``."""
    return (np.array([60 * np.cos(0.1 * t), 60 * np.sin(0.1 * t), 30.0]),
            np.array([-6 * np.sin(0.1 * t), 6 * np.cos(0.1 * t), 0.0]))


def prediction(t: float) -> np.ndarray:
    """``r_0..r_N`` as a 3 x (N + 1) array: the constant-velocity prediction from ``t``."""
    pos, vel = target(t)
    return pos[:, None] + vel[:, None] * DT * np.arange(N + 1)[None, :]


def build(opti: ca.Opti, x0, R) -> tuple[ca.MX, ca.MX]:
    """Variables, constraints and cost of the canonical problem on ``opti``; returns ``(X, U)``."""
    X, U = opti.variable(6, N + 1), opti.variable(3, N)
    opti.subject_to(X[:, 0] == x0)
    cost = 0
    for k in range(N):
        opti.subject_to(X[:, k + 1] == ca.mtimes(F, X[:, k]) + ca.mtimes(G, U[:, k]))
        opti.subject_to(opti.bounded(-U_MAX, U[:, k], U_MAX))
        opti.subject_to(ca.sumsqr(X[3:, k + 1]) <= V_MAX**2)
        cost += (W_POS * ca.sumsqr(X[:3, k] - R[:, k]) + W_U * ca.sumsqr(U[:, k])) * DT
    opti.minimize(cost + W_FINAL * ca.sumsqr(X[:3, N] - R[:, N]))
    return X, U


def naive_step(x0: np.ndarray, t: float) -> np.ndarray:
    opti = ca.Opti()
    X, U = build(opti, x0, prediction(t))
    opti.solver("ipopt", {"print_time": False, "error_on_fail": False}, IPOPT)
    return np.asarray(opti.solve().value(U[:, 0])).ravel()


class BuiltOnce:
    """The problem compiled once to a Function of ``(x0, R, X guess, U guess, lam_g guess)``."""

    def __init__(self) -> None:
        opti = ca.Opti()
        x0, R = opti.parameter(6), opti.parameter(3, N + 1)
        X, U = build(opti, x0, R)
        opti.solver("ipopt", {"print_time": False, "error_on_fail": False},
                    {**IPOPT, "warm_start_init_point": "yes", "warm_start_bound_push": 1e-9,
                     "warm_start_mult_bound_push": 1e-9, "warm_start_slack_bound_push": 1e-9,
                     "mu_strategy": "adaptive"})
        lam = opti.lam_g
        self.solve_fn = opti.to_function("canonical", [x0, R, X, U, lam], [X, U, lam])
        self.guess: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self.ng = lam.numel()

    def step(self, x: np.ndarray, t: float) -> np.ndarray:
        if self.guess is None:
            Xg = np.column_stack([np.linalg.matrix_power(F, k) @ x for k in range(N + 1)])
            Ug, lam = np.zeros((3, N)), np.zeros(self.ng)
        else:  # shift by one stage; the constraint rows of stage k take stage k + 1's duals
            Xp, Up, lam_p = self.guess
            Xg = np.column_stack([x, Xp[:, 2:], F @ Xp[:, -1] + G @ Up[:, -1]])
            Ug = np.column_stack([Up[:, 1:], Up[:, -1]])
            stages = lam_p[6:].reshape(N, -1)  # rows: x_0 (6), then per stage dynamics, box, speed
            lam = np.concatenate([lam_p[:6], stages[1:].ravel(), stages[-1]])
        X, U, lam_g = (np.asarray(v) for v in self.solve_fn(x, prediction(t), Xg, Ug, lam))
        self.guess = (X, U, lam_g.ravel())
        return U[:, 0].copy()


def closed_loop(step, steps: int) -> tuple[np.ndarray, np.ndarray, float]:
    """Per-step times (s), applied controls and the closed-loop cost."""
    x, times, U, cost = X0.copy(), [], [], 0.0
    for k in range(steps):
        start = time.perf_counter()
        u = step(x, k * DT)
        times.append(time.perf_counter() - start)
        cost += (W_POS * np.sum((x[:3] - target(k * DT)[0]) ** 2) + W_U * np.sum(u**2)) * DT
        U.append(u)
        x = F @ x + G @ u
    return np.array(times), np.array(U), cost


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=300, help="closed-loop steps (default 300)")
    steps = parser.parse_args().steps
    results = {"naive": closed_loop(naive_step, steps), "built once": closed_loop(BuiltOnce().step, steps)}
    print(f"{'variant':<12} {'median ms':>10} {'p90 ms':>8} {'max ms':>8} {'cost':>12}")
    for name, (times, _, cost) in results.items():
        t = 1e3 * times
        print(f"{name:<12} {np.median(t):10.3f} {np.percentile(t, 90):8.3f} {t.max():8.2f} {cost:12.6g}")
    print(f"max |u_naive - u_built_once| = {np.abs(results['naive'][1] - results['built once'][1]).max():.2e}")


if __name__ == "__main__":
    main()
