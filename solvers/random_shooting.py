"""Sampling reference for the chapter 7 horizon problem: random shooting refined by cross-entropy.

The same problem as :class:`chase.ocp.horizon.nmpc.NMPC` and :class:`chase.solvers.gradient_oc.GradientOC`
(thesis eq. (7.10); :mod:`chase.ocp.horizon.tracking`): over control plans ``U`` (N x 3) in
the input box ``u_min <= u_k <= u_max`` (7.8e),

``J(U) = sum_{k<N} (w_pos |p_k - r_k|^2 + w_u |u_k|^2) dt + w_final |p_N - r_N|^2``

with ``x_{k+1} = F x_k + G u_k`` the exact zero-order hold of the point mass
(``chase.models.discretise.zoh_matrices``), and the speed limit ``|v_k| <= v_max``
(``k = 1..N``) as the exact L1 penalty ``mu sum_k max(0, |v_k| - v_max)``: with
``mu`` above the constraint's multiplier every feasible plan ranks before every
infeasible one of similar cost, so it acts as rejection without emptying the
population.

The states are linear in ``U``: stacked, ``X = Phi x0 + Gamma vec(U)``, with
``Phi`` and ``Gamma`` built once, so a whole population of ``M`` candidates is
rolled out by one ``(M, 3N) x (3N, 6(N+1))`` matrix product. Each iteration
draws ``M`` Gaussian plans around the current mean (clipped to the box), keeps
the ``n_elite`` best and moves the mean and the per-entry spread toward theirs
(the cross-entropy method; the first iteration from a cold start is random
shooting around coasting). The best plan ever seen is kept and also re-entered
in every population. A solve is warm started from the previous best plan
shifted by one stage, with the smaller spread ``std_warm``. Randomness comes
only from the ``numpy.random.Generator`` given at construction, so a seed
reproduces a run.
"""
from __future__ import annotations

import logging
import time

import numpy as np
from numpy.typing import ArrayLike

from chase.models._validate import vector
from chase.models.discretise import zoh_matrices
from chase.ocp.horizon.tracking import TrackingWeights, solve_limits, target_trajectory, weights_array
from chase.ocp.nlp.solution import Solution
from chase.solvers.params import RandomShootingParams

log = logging.getLogger(__name__)

_FEASIBLE_TOL = 1e-6  # m/s: speed excess still counted as feasible


def lifted_zoh(N: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``Phi ((N+1) 6, 6)`` and ``Gamma ((N+1) 6, 3 N)`` with ``vec(X) = Phi x0 + Gamma vec(U)``.

    ``vec`` stacks stage after stage (``X`` row-major ``(N+1, 6)``, ``U`` row-major
    ``(N, 3)``); row block ``k`` holds ``F^k`` and ``F^(k-1-j) G`` for ``j < k``.
    """
    F, G = zoh_matrices(3, dt)
    phi = np.zeros((N + 1, 6, 6))
    gamma = np.zeros((N + 1, 6, N, 3))
    phi[0] = np.eye(6)
    for k in range(1, N + 1):
        phi[k] = F @ phi[k - 1]
        gamma[k] = np.einsum("ab,bjc->ajc", F, gamma[k - 1])
        gamma[k, :, k - 1] = G
    return phi.reshape((N + 1) * 6, 6), gamma.reshape((N + 1) * 6, N * 3)


class RandomShooting:
    """Cross-entropy sampling solver of the tracking problem, built once, solved many times.

    Parameters
    ----------
    params : RandomShootingParams, optional
        Horizon, limits, weights and sampling options; the canonical problem if omitted.
    rng : numpy.random.Generator
        The solver's own seeded stream.
    """

    def __init__(self, params: RandomShootingParams | None = None, *, rng: np.random.Generator) -> None:
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng: must be a numpy.random.Generator, got {type(rng).__name__}")
        self.params = p = params or RandomShootingParams()
        self.rng = rng
        self._phi, gamma = lifted_zoh(p.N, p.dt)
        self._gamma_t = gamma.T.copy()  # (3N, 6(N+1)): the population is the left factor
        self._previous: np.ndarray | None = None

    def reset(self) -> None:
        """Forget the previous plan: the next solve starts cold."""
        self._previous = None

    def rollout(self, x0: np.ndarray, U: np.ndarray) -> np.ndarray:
        """States ``(M, N+1, 6)`` of plans ``U (M, N, 3)`` from ``x0`` (one matrix product)."""
        N = self.params.N
        flat = U.reshape(U.shape[0], 3 * N) @ self._gamma_t + self._phi @ x0
        return flat.reshape(U.shape[0], N + 1, 6)

    def evaluate(self, x0: np.ndarray, U: np.ndarray, R: np.ndarray, w: np.ndarray,
                 v_max: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cost (7.10) ``(M,)``, speed excess ``sum_k max(0, |v_k| - v_max)`` ``(M,)`` in m/s, states."""
        p = self.params
        X = self.rollout(x0, U)
        e = X[:, :, :3] - R
        J = (w[0] * np.einsum("mki,mki->m", e[:, :-1], e[:, :-1]) + w[1] * np.einsum("mki,mki->m", U, U)) * p.dt
        J += w[2] * np.einsum("mi,mi->m", e[:, -1], e[:, -1])
        excess = np.maximum(np.linalg.norm(X[:, 1:, 3:], axis=2) - v_max, 0.0).sum(axis=1)
        return J, excess, X

    def solve(self, x0: ArrayLike, target: ArrayLike | tuple[ArrayLike, ArrayLike],
              weights: TrackingWeights | ArrayLike | None = None, *, u_min: ArrayLike | None = None,
              u_max: ArrayLike | None = None, v_max: float | None = None) -> Solution:
        """Sample the best plan, warm started from the previous best shifted by one stage.

        Same call, parameters and defaults as :meth:`chase.ocp.horizon.nmpc.NMPC.solve` (``x0``, ``target``,
        ``weights``, ``u_min``, ``u_max``, ``v_max``).

        Returns
        -------
        Solution
            ``u``, ``U (N, 3)``, ``X (N + 1, 6)``; ``cost`` is eq. (7.10) of the best
            plan without the penalty; ``success`` means that plan respects the speed
            limit; ``status`` is ``"converged"`` (spread below ``std_tol``) or
            ``"max_iter"``; ``extra`` holds ``speed_excess`` (m/s) and ``samples``.
        """
        start = time.perf_counter()
        p = self.params
        x0 = vector("x0", x0, 6)
        R = target_trajectory(target, p.N, p.dt)
        w = weights_array(weights, p.weights)
        lo, hi, vmax = solve_limits(p, u_min, u_max, v_max)
        half = np.maximum(0.5 * (hi - lo), 1e-12)
        if self._previous is None:
            mean = np.broadcast_to(np.clip(0.0, lo, hi), (p.N, 3)).copy()
            std = np.broadcast_to(p.std_init * half, (p.N, 3)).copy()
        else:
            mean = np.clip(np.vstack([self._previous[1:], self._previous[-1:]]), lo, hi)
            std = np.broadcast_to(p.std_warm * half, (p.N, 3)).copy()
        best_U, best_key = mean.copy(), np.inf
        status, iterations = "max_iter", p.n_iter
        for it in range(1, p.n_iter + 1):
            U = np.clip(mean + std * self.rng.standard_normal((p.n_samples, p.N, 3)), lo, hi)
            U[0], U[1] = mean, best_U
            J, excess, _ = self.evaluate(x0, U, R, w, vmax)
            key = J + p.speed_penalty * excess
            order = np.argsort(key, kind="stable")
            if key[order[0]] < best_key:
                best_key, best_U = float(key[order[0]]), U[order[0]].copy()
            elite = U[order[:p.n_elite]]
            mean = p.smoothing * elite.mean(axis=0) + (1.0 - p.smoothing) * mean
            std = p.smoothing * elite.std(axis=0) + (1.0 - p.smoothing) * std
            if std.max() < p.std_tol:
                status, iterations = "converged", it
                break
        J, excess, X = self.evaluate(x0, best_U[None], R, w, vmax)
        self._previous = best_U.copy()
        success = bool(excess[0] <= _FEASIBLE_TOL)
        if not success:
            log.info("random shooting: best plan exceeds v_max by %.3g m/s in total", excess[0])
        return Solution(u=best_U[0].copy(), cost=float(J[0]), success=success, status=status, iterations=iterations,
                        solve_time=time.perf_counter() - start, U=best_U.copy(), X=X[0].copy(),
                        extra={"speed_excess": float(excess[0]), "samples": iterations * p.n_samples})


def solve_random_shooting(x0: ArrayLike, target_pos: ArrayLike, target_vel: ArrayLike, rng: np.random.Generator,
                          params: RandomShootingParams | None = None) -> Solution:
    """One-shot sampling solve for notebooks: build, solve once from a cold start.

    Parameters
    ----------
    x0, target_pos, target_vel : array_like
        As :func:`chase.ocp.horizon.nmpc.solve_nmpc`.
    rng : numpy.random.Generator
        The seeded stream of the samples.
    params : RandomShootingParams, optional
        Problem and sampling options; the canonical problem if omitted.
    """
    return RandomShooting(params, rng=rng).solve(x0, (target_pos, target_vel))
