"""Gradient optimal control of chapter 7 (thesis 7.3.2, Algorithm 6), on the NMPC's constrained problem.

The NMPC's problem (:mod:`chase.ocp.horizon.nmpc`): the cost (7.10) over the control plan ``U``
(N x 3) by single shooting (the states are the exact ZOH rollout from ``x0``), the input box
(7.8e) ``u_min <= u_k <= u_max`` and the speed limit ``|v_k| <= v_max`` at stages ``1..N``, written
``c_k(U) = (|v_k|^2 - v_max^2) / (2 v_max) <= 0`` (m/s; ``c_k`` is ``|v_k| - v_max`` to first
order, and at least that above the limit). Algorithm 6 is gradient descent ``U+ = U - alpha grad J``
(7.13) with a fixed step, stopped on ``|dJ| < eps``, with no state constraint. Here:

- the speed limit is exact, by the augmented Lagrangian (method of multipliers)
  ``L_A(U; lam, rho) = J(U) + (1 / 2 rho) sum_k (max(0, lam_k + rho c_k)^2 - lam_k^2)``,
  minimised over the box for fixed ``lam`` (to a tolerance that tightens with the violation),
  then ``lam <- max(0, lam + rho c)``; ``rho`` grows by ``penalty_growth`` when an outer
  iteration did not cut the violation to a quarter;
- each subproblem is solved by gradient steps projected onto the box, ``P = clip``, with
  Armijo's backtracking line search on ``P(U + t d)`` (Algorithm 6 has a fixed step): ``d`` is
  the negative gradient on the free entries, conjugated by Polak-Ribiere+ while the set of
  entries held at a bound does not change, restarted to steepest descent when it does (plain
  projected steepest descent with Barzilai-Borwein steps needed thousands of steps on the
  canonical problem, whose optimum holds 52 of its 60 controls at the box and 6 speed limits
  active, ``docs/deviations.md``); ``L_A`` and its gradient come from one CasADi Function with
  reverse-mode AD, built once;
- it stops at a first-order (KKT) point of the constrained problem: the projected-gradient step
  of the Lagrangian ``|P(U - grad_U L(U, lam)) - U|_inf <= pg_tol`` (with ``lam`` the updated
  multipliers, ``grad_U L`` equals ``grad_U L_A`` of the subproblem just solved) and the speed
  limit's violation and complementarity ``max_k |max(c_k, -lam_k / rho)| <= feas_tol`` (m/s),
  so the plan exceeds ``v_max`` by at most ``feas_tol``; not within ``max_iter`` gradient steps
  (or ``max_outer`` multiplier updates) it reports ``success=False``.

Two ways to drive it, as the thesis' "optimal control" of 7.6.2 may be read:
:meth:`GradientOC.solve` optimises at every call, warm started from the previous plan and
multipliers shifted by one stage (the same receding-horizon loop as the NMPC);
:meth:`GradientOC.step_open_loop` plans once per engagement and replays the plan, replanning
only when asked (a target switch) or when the plan is used up.
"""
from __future__ import annotations

import logging
import time
from typing import Any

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

_STEP_MIN = 1e-10  # smallest spectral step (a safeguard of the Barzilai-Borwein quotient)
_SECANT_RTOL = 0.01  # the secant step replaces the trial step when they differ by more than this fraction
_TINY = 1e-15  # relative step below which the line search has failed (rounding, not progress)
_QUARTER = 0.25  # an outer iteration must cut the violation to this fraction, or rho grows
# Each subproblem is solved to pg <= max(pg_tol, min(0.1, 0.1 x the previous violation in m/s)), inexactly
# while the multipliers are far off: solving every one to pg_tol took half as many steps again on the
# canonical loop and on the tests' 20 constrained states.
_INNER_TOL_CAP, _INNER_TOL_FACTOR = 0.1, 0.1


class GradientOC:
    """Augmented-Lagrangian projected gradient method on the NMPC's tracking problem, built once.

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
        lam, rho = ca.SX.sym("lam", N), ca.SX.sym("rho")
        step = zoh(3)
        states = [x0]
        for k in range(N):
            states.append(step(states[-1], U[:, k], p.dt))
        X = ca.horzcat(*states)
        J = tracking_cost(N, p.dt)(X[:3, :], U, R, w)
        c = ((ca.sum1(X[3:, 1:] ** 2) - v_max**2) / (2 * v_max)).T  # (N,), m/s
        merit = J + (ca.sumsqr(ca.fmax(0, lam + rho * c)) - ca.sumsqr(lam)) / (2 * rho)
        # One parameter vector, converted to a DM once per outer iteration: a CasADi call's cost
        # here is mostly the conversion of its numpy arguments.
        P = ca.vertcat(x0, ca.vec(R), w, v_max, lam, rho)
        self._merit = ca.Function("gradient_oc_merit", [U, P], [merit, ca.gradient(merit, U)], ["U", "P"],
                                  ["L_A", "grad"])
        self._plan_outputs = ca.Function("gradient_oc_plan", [U, P], [X, J, c], ["U", "P"], ["X", "J", "c"])
        self._previous: tuple[np.ndarray, np.ndarray] | None = None  # plan (3, N) and multipliers (N,)
        # The open-loop plan, its control and state plans and the stage last returned.
        self._open_loop: tuple[Solution, np.ndarray, np.ndarray, int] | None = None

    def reset(self) -> None:
        """Forget the previous plan (the next receding-horizon solve starts from coasting, no multipliers)."""
        self._previous = None
        self._open_loop = None

    def _subproblem(self, U: np.ndarray, P: ca.DM, lo: np.ndarray, hi: np.ndarray, budget: int,
                    a: float, tol: float) -> tuple[np.ndarray, np.ndarray, int, int, float, str]:
        """Minimise ``L_A`` over the box from ``U`` (3 x N) by projected conjugate-gradient steps.

        The direction is the negative gradient on the free entries (those not held at a bound
        by a gradient pushing outward), bent by the Polak-Ribiere+ conjugacy term while the
        free set stays the same, and restarted to steepest descent when it changes or is no
        descent; the step is ``P(U + t d)``. The trial ``t`` is the spectral step ``a`` after a
        restart, else the previous step scaled by the ratio of slopes; while ``U + t d`` stays
        in the box it is replaced once by the minimiser of the secant quadratic along ``d``
        (exact where ``L_A`` is quadratic), then cut by ``armijo_beta`` until Armijo's test
        holds.

        Returns the iterate, its gradient of ``L_A``, the steps taken, the merit evaluations, the
        last spectral step and ``"converged"`` (``pg <= tol``), ``"max_iter"`` (``budget``
        steps) or ``"line_search_failed"``.
        """
        p = self.params
        f_dm, g_dm = self._merit(U, P)
        f, g = float(f_dm), g_dm.full()
        evaluations = 1
        previous: tuple[np.ndarray, np.ndarray, np.ndarray, float, float] | None = None  # d, g_F, binding, t, slope
        for it in range(budget + 1):
            if np.abs(np.clip(U - g, lo, hi) - U).max() <= tol:
                return U, g, it, evaluations, a, "converged"
            if it == budget:
                break
            binding = ((U <= lo) & (g > 0)) | ((U >= hi) & (g < 0))
            g_free = np.where(binding, 0.0, g)
            d, t = -g_free, a
            if previous is not None and np.array_equal(binding, previous[2]):
                d_prev, g_prev, _, t_prev, slope_prev = previous
                beta = max(0.0, float(np.sum(g_free * (g_free - g_prev))) / float(np.sum(g_prev * g_prev)))
                d = -g_free + beta * d_prev
                if float(np.sum(g * d)) < 0:
                    t = t_prev * slope_prev / float(np.sum(g * d))
                else:
                    d = -g_free
            slope = float(np.sum(g * d))  # < 0 while pg > 0
            t, secant = min(t, p.step_max), True
            while True:
                U_t = np.clip(U + t * d, lo, hi)
                f_dm, g_dm = self._merit(U_t, P)
                evaluations += 1
                f_t, g_t = float(f_dm), g_dm.full()
                if secant and np.array_equal(U_t, U + t * d):
                    secant = False
                    curvature = float(np.sum((g_t - g) * d)) / t
                    if curvature > 0 and abs(-slope / curvature - t) > _SECANT_RTOL * t:
                        t = min(-slope / curvature, p.step_max)
                        continue
                step = U_t - U
                decrease = float(np.sum(g * step))
                # Armijo's test, or its twin on the slope: L_A is convex in U (a convex quadratic J,
                # convex c_k), so phi(1) <= phi(0) + phi'(1) and phi'(1) <= c phi'(0) along the step
                # imply phi(1) <= phi(0) + c phi'(0) exactly; near the optimum the difference of f
                # (about |step|^2 / a) is below the rounding of |f|, the slope is not.
                if f_t <= f + p.armijo_c * decrease or float(np.sum(g_t * step)) <= p.armijo_c * decrease:
                    break
                t *= p.armijo_beta
                if t * np.abs(d).max() <= _TINY * (1.0 + np.abs(U).max()):
                    return U, g, it, evaluations, a, "line_search_failed"
            s, y = U_t - U, g_t - g
            sy = float(np.sum(s * y))
            a = min(p.step_max, max(_STEP_MIN, float(np.sum(s * s)) / sy)) if sy > 0 else p.step_max
            previous = (d, g_free, binding, t, slope)
            U, f, g = U_t, f_t, g_t
        return U, g, budget, evaluations, a, "max_iter"

    def _optimise(self, x0: ArrayLike, target: ArrayLike | tuple[ArrayLike, ArrayLike],
                  weights: TrackingWeights | ArrayLike | None, U0: np.ndarray | None,
                  lam0: np.ndarray | None) -> tuple[Solution, np.ndarray, np.ndarray, np.ndarray]:
        """Optimise from ``U0`` (3 x N; coasting if ``None``) and multipliers ``lam0`` (N; zeros if ``None``).

        Returns the solution, its ``U (N, 3)``, ``X (N + 1, 6)`` and the multipliers ``(N,)``.
        """
        start = time.perf_counter()
        p = self.params
        x0 = vector("x0", x0, 6)
        R = target_trajectory(target, p.N, p.dt)
        base = np.concatenate([x0, R.ravel(), weights_array(weights, p.weights), [p.v_max]])
        lo, hi = np.array(p.u_min)[:, None], np.array(p.u_max)[:, None]
        U = np.clip(np.zeros((3, p.N)) if U0 is None else U0, lo, hi)
        lam = np.zeros(p.N) if lam0 is None else np.maximum(lam0, 0.0)
        rho, a = p.penalty, min(p.step_max, 1.0)
        iterations = evaluations = outer = 0
        violation_prev, status = np.inf, "max_outer"
        while outer < p.max_outer:
            outer += 1
            P = ca.DM(np.concatenate([base, lam, [rho]]))
            tol = max(p.pg_tol, min(_INNER_TOL_CAP, _INNER_TOL_FACTOR * violation_prev))
            U, g, steps, n_eval, a, inner = self._subproblem(U, P, lo, hi, p.max_iter - iterations, a, tol)
            iterations, evaluations = iterations + steps, evaluations + n_eval
            c = self._plan_outputs(U, P)[2].full().ravel()
            # Feasibility and complementarity in one measure (m/s): zero iff c <= 0 and lam_k c_k = 0.
            violation = float(np.abs(np.maximum(c, -lam / rho)).max())
            lam = np.maximum(0.0, lam + rho * c)  # first-order multiplier update; grad L(U, lam) = g
            if inner != "converged":
                status = inner
                break
            if violation <= p.feas_tol and np.abs(np.clip(U - g, lo, hi) - U).max() <= p.pg_tol:
                status = "converged"
                break
            if violation > _QUARTER * violation_prev:
                rho = min(rho * p.penalty_growth, p.penalty_max)
            violation_prev = violation
        X_dm, J_dm, _ = self._plan_outputs(U, ca.DM(np.concatenate([base, lam, [rho]])))
        X, J = X_dm.full(), float(J_dm)
        pg = float(np.abs(np.clip(U - g, lo, hi) - U).max())
        success = status == "converged" and bool(np.all(np.isfinite(U)))
        if not success:
            log.info("gradient OC stopped without converging: %s after %d steps, %d multiplier updates "
                     "(projected gradient %.2g, violation %.2g m/s)", status, iterations, outer, pg, violation)
        speed = np.linalg.norm(X[3:, 1:], axis=0)
        extra: dict[str, Any] = {"backend": "gradient", "projected_gradient": pg, "violation": violation,
                                 "max_speed_excess": float(max(0.0, speed.max() - p.v_max)),
                                 "outer_iterations": outer, "evaluations": evaluations, "penalty": rho,
                                 "multipliers": lam.copy()}
        U_plan, X_plan = U.T.copy(), X.T.copy()
        sol = Solution(u=U[:, 0].copy(), cost=J, success=success, status=status, iterations=iterations,
                       solve_time=time.perf_counter() - start, U=U_plan, X=X_plan, extra=extra)
        return sol, U_plan, X_plan, lam

    def solve(self, x0: ArrayLike, target: ArrayLike | tuple[ArrayLike, ArrayLike],
              weights: TrackingWeights | ArrayLike | None = None) -> Solution:
        """Receding horizon: optimise the plan now, warm started from the previous plan and multipliers shifted.

        Parameters
        ----------
        x0 : array_like, shape (6,)
            UAV state ``[p (m), v (m/s)]``.
        target : array_like (N + 1, 3) or tuple (target_pos, target_vel)
            Predicted target positions (m), or position and velocity (constant-velocity prediction).
        weights : TrackingWeights or 3-vector, optional
            ``[w_pos, w_u, w_final]`` of eq. (7.10) for this solve; the params' if omitted.

        Returns
        -------
        Solution
            ``u`` the first control (m/s^2), ``U (N, 3)``, ``X (N + 1, 6)``, ``cost`` of eq.
            (7.10); ``iterations`` the gradient steps over all multiplier updates; ``status``
            ``"converged"``, ``"max_iter"``, ``"max_outer"`` or ``"line_search_failed"``, and
            ``success`` whether it is ``"converged"``. ``extra``: ``projected_gradient`` (the
            stationarity measure reached), ``violation`` (m/s, the speed limit's feasibility and
            complementarity measure), ``max_speed_excess`` (m/s), ``outer_iterations``,
            ``evaluations`` (merit and gradient calls), ``penalty`` (the final ``rho``),
            ``multipliers`` (``(N,)``, of ``c_k <= 0``, cost units per m/s) and ``backend``.
        """
        U0 = lam0 = None
        if self._previous is not None:
            U_prev, lam_prev = self._previous
            U0 = np.hstack([U_prev[:, 1:], U_prev[:, -1:]])
            lam0 = np.r_[lam_prev[1:], lam_prev[-1:]]  # stage k takes stage k + 1's, as the NMPC's duals
        sol, U, _, lam = self._optimise(x0, target, weights, U0, lam0)
        usable = np.all(np.isfinite(U)) and np.all(np.isfinite(lam))
        self._previous = (U.T.copy(), lam) if usable else None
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
            plan, U, X, _ = self._optimise(x0, target, weights, None, None)
            self._open_loop = (plan, U, X, 0)
            return plan.replace(extra={**plan.extra, "stage": 0})
        plan, U, X, k = self._open_loop
        k += 1
        self._open_loop = (plan, U, X, k)
        return plan.replace(u=U[k].copy(), U=U[k:].copy(), X=X[k:].copy(), iterations=0,
                            solve_time=time.perf_counter() - start, extra={**plan.extra, "stage": k})
