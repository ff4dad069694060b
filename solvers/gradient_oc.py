"""Gradient optimal control of chapter 7 (thesis 7.3.2, Algorithm 6).

The NMPC's cost, eq. (7.10)/(7.11), by single shooting over the control plan
``U`` (N x 3): the states are the exact ZOH rollout from ``x0``, so
``J(U) = tracking_cost(P(U), U)`` with CasADi reverse-mode AD for the gradient
(both Functions built once). Algorithm 6 is gradient descent
``U+ = U - alpha grad J`` (7.13) stopped on ``|dJ| < eps``; here it is

- projected onto the input box ``u_min <= u_k <= u_max`` (7.8e), ``P = clip``;
- with a Barzilai-Borwein trial step and the textbook Armijo backtracking test
  for projected gradients, ``J(P(U - a g)) <= J(U) - (c / a) |P(U - a g) - U|^2``
  (the printed algorithm has a fixed step);
- with the speed limit ``|v_k| <= v_max`` as a quadratic penalty
  ``mu sum_k max(0, |v_k|^2 / v_max^2 - 1)^2`` (Algorithm 6 has no state
  constraints), so the plan may exceed ``v_max`` slightly;
- stopped when the relative cost change ``|dJ| / (1 + |J|) < eps``, or the
  projected-gradient step ``|P(U - g) - U|_inf < pg_tol``, or after ``max_iter``.

Two ways to drive it, as the thesis' "optimal control" of 7.6.2 may be read:
:meth:`GradientOC.solve` optimises at every call, warm started from the
previous plan shifted by one stage (the same receding-horizon loop as the
NMPC); :meth:`GradientOC.step_open_loop` plans once
per engagement and replays the plan, replanning only when asked (a target
switch) or when the plan is used up.
"""
from __future__ import annotations

import logging
import time

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from chase.models._validate import vector
from chase.models.discretise import zoh
from chase.ocp.horizon.cost import tracking_cost
from chase.ocp.horizon.tracking import TrackingWeights, target_trajectory, weights_array
from chase.ocp.nlp.solution import Solution
from chase.solvers.params import GradientOCParams

log = logging.getLogger(__name__)

_STEP_MIN = 1e-16  # below this the Armijo backtracking has failed (rounding, not progress)


class GradientOC:
    """Projected gradient descent on the single-shooting tracking cost, built once.

    Parameters
    ----------
    params : GradientOCParams
        Horizon, limits, weights and descent options.
    """

    def __init__(self, params: GradientOCParams | None = None) -> None:
        self.params = p = params or GradientOCParams()
        N = p.N
        U, x0 = ca.SX.sym("U", 3, N), ca.SX.sym("x0", 6)
        R, w, v_max = ca.SX.sym("R", 3, N + 1), ca.SX.sym("w", 3), ca.SX.sym("v_max")
        step = zoh(3)
        states = [x0]
        for k in range(N):
            states.append(step(states[-1], U[:, k], p.dt))
        X = ca.horzcat(*states)
        J = tracking_cost(N, p.dt)(X[:3, :], U, R, w)
        excess = ca.fmax(0, ca.sum1(X[3:, 1:] ** 2) / v_max**2 - 1)
        objective = J + p.speed_penalty * ca.sumsqr(excess)
        args, names = [U, x0, R, w, v_max], ["U", "x0", "R", "w", "v_max"]
        self._objective = ca.Function("gradient_oc_objective", args, [objective], names, ["f"])
        self._gradient = ca.Function("gradient_oc_gradient", args, [objective, ca.gradient(objective, U)],
                                     names, ["f", "grad"])
        self._plan_outputs = ca.Function("gradient_oc_plan", args, [X, J], names, ["X", "J"])
        self._previous: np.ndarray | None = None
        # The open-loop plan, its control and state plans and the stage last returned.
        self._open_loop: tuple[Solution, np.ndarray, np.ndarray, int] | None = None

    def reset(self) -> None:
        """Forget the previous plan (the next receding-horizon solve starts from coasting)."""
        self._previous = None
        self._open_loop = None

    def _descend(self, U: np.ndarray, args: list[np.ndarray | float], lo: np.ndarray,
                 hi: np.ndarray) -> tuple[np.ndarray, int, str]:
        """Projected gradient descent with BB trial steps and Armijo backtracking from ``U`` (3 x N)."""
        p = self.params
        f_dm, g_dm = self._gradient(U, *args)
        f, g = float(f_dm), g_dm.full()
        a = min(p.step_max, 1.0 / max(1.0, np.abs(g).max()))
        for it in range(1, p.max_iter + 1):
            if np.abs(np.clip(U - g, lo, hi) - U).max() < p.pg_tol:
                return U, it - 1, "converged_projected_gradient"
            U_new = np.clip(U - a * g, lo, hi)
            while float(self._objective(U_new, *args)) > f - p.armijo_c / a * float(np.sum((U_new - U) ** 2)):
                a *= p.armijo_beta
                if a < _STEP_MIN:
                    return U, it, "line_search_failed"
                U_new = np.clip(U - a * g, lo, hi)
            f_dm, g_dm = self._gradient(U_new, *args)
            f_new, g_new = float(f_dm), g_dm.full()
            converged = abs(f - f_new) < p.eps * (1.0 + abs(f))
            s, y = (U_new - U).ravel(), (g_new - g).ravel()
            sy = float(s @ y)
            a = min(p.step_max, float(s @ s) / sy) if sy > 0 else p.step_max
            U, f, g = U_new, f_new, g_new
            if converged:
                return U, it, "converged_cost_change"
        return U, p.max_iter, "max_iter"

    def _optimise(self, x0: ArrayLike, target: ArrayLike | tuple[ArrayLike, ArrayLike],
                  weights: TrackingWeights | ArrayLike | None,
                  U0: np.ndarray | None) -> tuple[Solution, np.ndarray, np.ndarray]:
        """Optimise from ``U0`` (3 x N; coasting if ``None``): the solution, its ``U (N, 3)`` and ``X (N + 1, 6)``."""
        start = time.perf_counter()
        p = self.params
        x0 = vector("x0", x0, 6)
        R = target_trajectory(target, p.N, p.dt)
        args: list[np.ndarray | float] = [x0, R.T, weights_array(weights, p.weights), p.v_max]
        lo, hi = np.array(p.u_min)[:, None], np.array(p.u_max)[:, None]
        U = np.zeros((3, p.N)) if U0 is None else U0
        U, iterations, status = self._descend(np.clip(U, lo, hi), args, lo, hi)
        X_dm, J_dm = self._plan_outputs(U, *args)
        X, J = X_dm.full(), float(J_dm)
        success = status.startswith("converged") and bool(np.all(np.isfinite(U)))
        if not success:
            log.info("gradient OC stopped without converging: %s after %d iterations", status, iterations)
        speed = np.linalg.norm(X[3:, 1:], axis=0)
        extra = {"objective": float(self._objective(U, *args)),
                 "max_speed_excess": float(max(0.0, speed.max() - p.v_max))}
        U_plan, X_plan = U.T.copy(), X.T.copy()
        sol = Solution(u=U[:, 0].copy(), cost=float(J), success=success, status=status, iterations=iterations,
                       solve_time=time.perf_counter() - start, U=U_plan, X=X_plan, extra=extra)
        return sol, U_plan, X_plan

    def solve(self, x0: ArrayLike, target: ArrayLike | tuple[ArrayLike, ArrayLike],
              weights: TrackingWeights | ArrayLike | None = None) -> Solution:
        """Receding horizon: optimise the plan now, warm started from the previous plan shifted.

        Parameters
        ----------
        x0 : array_like, shape (6,)
            UAV state ``[p (m), v (m/s)]``.
        target : array_like (N + 1, 3) or tuple (target_pos, target_vel)
            Predicted target positions, or position and velocity (constant-velocity prediction).
        weights : TrackingWeights or 3-vector, optional
            ``[w_pos, w_u, w_final]`` for this solve; the params' if omitted.

        Returns
        -------
        Solution
            ``cost`` is eq. (7.10) without the speed penalty; ``extra`` holds
            the penalised ``objective`` and the ``max_speed_excess`` (m/s).
            ``success`` means a stopping test was met before ``max_iter``.
        """
        U0 = None if self._previous is None else np.hstack([self._previous[:, 1:], self._previous[:, -1:]])
        sol, U, _ = self._optimise(x0, target, weights, U0)
        self._previous = U.T.copy() if np.all(np.isfinite(U)) else None
        return sol

    def step_open_loop(self, x0: ArrayLike, target: ArrayLike | tuple[ArrayLike, ArrayLike],
                       weights: TrackingWeights | ArrayLike | None = None, *, replan: bool = False) -> Solution:
        """Open loop per engagement: plan once, then replay the plan one stage per call.

        A new plan (from coasting) is made on the first call, when ``replan``
        is true (e.g. at a target switch) and when the plan is used up; other
        calls return the next stage of the stored plan with ``iterations = 0``
        and ``extra["stage"]`` its index. ``x0`` and ``target`` are only read
        when planning.
        """
        start = time.perf_counter()
        if replan or self._open_loop is None or self._open_loop[3] + 1 >= self.params.N:
            plan, U, X = self._optimise(x0, target, weights, None)
            self._open_loop = (plan, U, X, 0)
            return plan.replace(extra={**plan.extra, "stage": 0})
        plan, U, X, k = self._open_loop
        k += 1
        self._open_loop = (plan, U, X, k)
        return plan.replace(u=U[k].copy(), U=U[k:].copy(), X=X[k:].copy(), iterations=0,
                            solve_time=time.perf_counter() - start, extra={**plan.extra, "stage": k})
