"""NMPC tracker of chapter 7 (thesis 7.3.1, eqs. 7.8-7.10).

On a horizon of ``N`` stages of ``dt`` seconds, with the exact zero-order-hold
point mass ``x_{k+1} = F x_k + G u_k`` (``chase.models.discretise.zoh``):

``min  sum_{k<N} (w_pos |p_k - r_k|^2 + w_u |u_k|^2) dt + w_final |p_N - r_N|^2``   (7.10)
``s.t. x_0 = x0`` (7.8c), ``u_min <= u_k <= u_max`` (7.8e), ``|v_k|^2 <= v_max^2, k = 1..N``.

The terminal equality ``x(t_f) = x_f`` (7.8d) is infeasible in general (the
UAV cannot reach an arbitrary target in ``N dt`` seconds), so it is the
terminal cost ``w_final |p_N - r_N|^2``; with ``soft_terminal`` it is also an
exact L1 soft constraint ``|p_N - r_N|_i <= s_i``, ``s >= 0``, penalised by
``terminal_penalty * sum(s)``, which enforces the equality whenever it is
feasible and the penalty exceeds the multiplier.

The Opti problem is built once, with parameters for the initial state, the
predicted target trajectory, the weights (adapted online, 7.8's ``Q_p, R_u,
Q_f``), the input box, the speed limit and the objective scale, and compiled to
one nlpsol (:class:`chase.ocp.nlp.compiled.CompiledOpti`). For fatrop's structure
detection the variables are declared stage by stage (``x0, u0, x1, u1, ...``),
each stage's constraints start with its dynamics, and (for fatrop) the
objective is divided by the cost of the initial guess so that it is near 1
(see ``NMPCParams.scale_objective``). Each solve is warm started from the
previous solution shifted by one stage, primal and dual (fatrop's interface
takes the primal part only).
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from chase.models._validate import positive, vector
from chase.models.discretise import zoh, zoh_matrices
from chase.ocp.horizon.cost import tracking_cost
from chase.ocp.horizon.tracking import TrackingProblem, TrackingWeights, solve_limits, target_trajectory, weights_array
from chase.ocp.nlp.backend import Backend, as_backend
from chase.ocp.nlp.codegen import PLUGINS_WITH_LIBRARIES
from chase.ocp.nlp.compiled import CompiledOpti, Raw
from chase.ocp.nlp.solution import Solution

log = logging.getLogger(__name__)

_NX, _NU = 6, 3


@dataclass(frozen=True)
class NMPCParams(TrackingProblem):
    """NMPC options on top of the tracking problem (horizon, limits, weights).

    Attributes
    ----------
    soft_terminal : bool
        Add the L1 soft terminal constraint ``|p_N - r_N|_i <= s_i`` (7.8d relaxed).
    terminal_penalty : float
        Penalty on ``sum(s)`` of the soft terminal constraint (> 0).
    backend : Backend or str
        NLP backend, see :mod:`chase.ocp.nlp.backend` (``"sqpmethod:hpipm"`` picks the QP solver;
        ``"osqp"`` and ``"gradient"`` are built by :func:`chase.solvers.nmpc_osqp.make_nmpc`).
    scale_objective : bool or None
        Divide the objective by the cost of the initial guess (floored at 1).
        ``None`` (default) scales for fatrop only: its tolerances need an
        objective near 1, while IPOPT scales the problem itself and the SQP
        tolerances are absolute, so shrinking the objective loosens them
        (measured on the canonical loop: cold IPOPT then off by 2e-3 in ``u``,
        qrqp stopping 1.3 % above the optimum).
    codegen : bool
        Evaluate the NLP from C code compiled once per machine and problem
        structure (:mod:`chase.ocp.nlp.codegen`, cache in ``$CHASE_CACHE_DIR`` or
        ``~/.cache/chase``); ipopt and sqpmethod backends only.
    """

    soft_terminal: bool = False
    terminal_penalty: float = 1e3
    backend: Backend | str = "ipopt"
    scale_objective: bool | None = None
    codegen: bool = False

    def __post_init__(self) -> None:
        super().__post_init__()
        if not isinstance(self.soft_terminal, bool):
            raise ValueError(f"soft_terminal: must be true or false, got {self.soft_terminal!r}")
        object.__setattr__(self, "terminal_penalty", positive("terminal_penalty", self.terminal_penalty))
        backend = as_backend(self.backend)
        object.__setattr__(self, "backend", backend)
        if self.scale_objective is not None and not isinstance(self.scale_objective, bool):
            raise ValueError(f"scale_objective: must be true, false or None, got {self.scale_objective!r}")
        if not isinstance(self.codegen, bool):
            raise ValueError(f"codegen: must be true or false, got {self.codegen!r}")
        if self.soft_terminal and backend.name == "gradient":
            raise ValueError("soft_terminal: not available with backend 'gradient' (its plan has no slack variables)")
        if self.codegen and backend.name not in PLUGINS_WITH_LIBRARIES:
            raise ValueError(f"codegen: needs backend {' or '.join(PLUGINS_WITH_LIBRARIES)}, "
                             f"got {backend.name!r}")


class NMPC:
    """Receding-horizon NMPC tracker, built once and solved at every step.

    Parameters
    ----------
    params : NMPCParams
        Horizon, limits, default weights and backend.

    Examples
    --------
    >>> mpc = NMPC(NMPCParams(backend="fatrop"))
    >>> sol = mpc.solve(x0, (target_pos, target_vel))   # doctest: +SKIP
    >>> sol.u                                             # doctest: +SKIP
    """

    def __init__(self, params: NMPCParams | None = None) -> None:
        self.params = p = params or NMPCParams()
        N = p.N
        self._F, self._G = zoh_matrices(3, p.dt)
        opti = ca.Opti()
        self._x0, self._R = opti.parameter(_NX), opti.parameter(3, N + 1)
        self._w, self._umin, self._umax = opti.parameter(3), opti.parameter(_NU), opti.parameter(_NU)
        self._vmax, self._scale = opti.parameter(), opti.parameter()
        step = zoh(3)
        X, U, decision, rows = [], [], [], {}

        def constrain(group: str, k: int, expr: ca.MX) -> None:
            start = opti.ng
            opti.subject_to(expr)
            rows[group, k] = np.arange(start, opti.ng)

        for k in range(N + 1):
            X.append(opti.variable(_NX))
            decision.append(X[k])
            if k < N:
                U.append(opti.variable(_NU))
                decision.append(U[k])
        S = None
        if p.soft_terminal:
            S = opti.variable(3)
            decision.append(S)
        for k in range(N):
            constrain("dynamics", k, X[k + 1] == step(X[k], U[k], p.dt))
            if k == 0:
                constrain("initial", k, X[0] == self._x0)
            else:
                constrain("speed", k, ca.sumsqr(X[k][3:]) <= self._vmax**2)
            constrain("input", k, opti.bounded(self._umin, U[k], self._umax))
        constrain("speed", N, ca.sumsqr(X[N][3:]) <= self._vmax**2)
        P, Umat, Xmat = ca.horzcat(*[x[:3] for x in X]), ca.horzcat(*U), ca.horzcat(*X)
        self._cost = tracking_cost(N, p.dt)
        J = self._cost(P, Umat, self._R, self._w)
        objective = J
        if S is not None:
            e_N = X[N][:3] - self._R[:, N]
            constrain("terminal", N, ca.vertcat(e_N - S, -e_N - S, -S) <= 0)
            objective = J + p.terminal_penalty * ca.sum1(S)
        opti.minimize(self._scale * objective)
        parameters = [self._x0, self._R, self._w, self._umin, self._umax, self._vmax, self._scale]
        outputs = [Umat, Xmat, J] + ([S] if S is not None else [])
        self._compiled = CompiledOpti(opti, parameters, decision, outputs, p.backend, codegen=p.codegen)
        self._shift_g = self._dual_shift(rows)
        self._scaled = self._compiled.backend.name == "fatrop" if p.scale_objective is None else p.scale_objective
        self._previous: tuple[Raw, float] | None = None

    def _dual_shift(self, rows: dict[tuple[str, int], np.ndarray]) -> np.ndarray:
        """Index map for the duals: each constraint group of stage k takes stage k + 1's."""
        idx = np.arange(self._compiled.ng)
        for (group, k), r in rows.items():
            nxt = rows.get((group, k + 1))
            if nxt is not None and nxt.size == r.size:
                idx[r] = nxt
        return idx

    def reset(self) -> None:
        """Forget the previous solution: the next solve is a cold start (e.g. after a target switch)."""
        self._previous = None

    def _split(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """States ``(N + 1, 6)``, controls ``(N, 3)`` and slack from a flat primal (stage order)."""
        N, stride = self.params.N, _NX + _NU
        stages = x[:N * stride].reshape(N, stride)
        X = np.vstack([stages[:, :_NX], x[N * stride:N * stride + _NX]])
        return X, stages[:, _NX:], x[N * stride + _NX:]

    def _join(self, X: np.ndarray, U: np.ndarray, S: np.ndarray) -> np.ndarray:
        """Flat primal in declaration order ``x0, u0, x1, u1, ..., xN, s`` (inverse of :meth:`_split`)."""
        return np.concatenate([np.hstack([X[:-1], U]).ravel(), X[-1], S])

    def _guess(self, x0: np.ndarray, u_min: np.ndarray, u_max: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """Primal guess and unscaled dual guess: the previous solution shifted by one stage.

        Without a usable previous solution: coast (``u = 0``) from ``x0``, no duals.
        """
        N = self.params.N
        if self._previous is None:
            X = np.empty((N + 1, _NX))
            X[0] = x0
            for k in range(N):
                X[k + 1] = self._F @ X[k]
            S = np.zeros(3 if self.params.soft_terminal else 0)
            return self._join(X, np.zeros((N, _NU)), S), None
        raw, scale = self._previous
        X, U, S = self._split(raw.x)
        X = np.vstack([x0, X[2:], self._F @ X[-1] + self._G @ U[-1]])
        U = np.clip(np.vstack([U[1:], U[-1]]), u_min, u_max)
        return self._join(X, U, S), raw.lam_g[self._shift_g] / scale

    def solve(self, x0: ArrayLike, target: ArrayLike | tuple[ArrayLike, ArrayLike],
              weights: TrackingWeights | ArrayLike | None = None, *, u_min: ArrayLike | None = None,
              u_max: ArrayLike | None = None, v_max: float | None = None) -> Solution:
        """Solve the NMPC problem once, warm started from the previous solution.

        Parameters
        ----------
        x0 : array_like, shape (6,)
            UAV state ``[p (m), v (m/s)]`` now.
        target : array_like (N + 1, 3) or tuple (target_pos, target_vel)
            Predicted target positions ``r_0..r_N`` (m), or the target's
            position and velocity now, predicted with constant velocity.
        weights : TrackingWeights or 3-vector, optional
            ``[w_pos, w_u, w_final]`` for this solve (e.g. from
            :func:`chase.ocp.horizon.adaptive_weights.adapt_weights`); the params' if omitted.
        u_min, u_max, v_max : optional
            Limits for this solve (adapted bounds); the params' if omitted.

        Returns
        -------
        Solution
            ``u`` first control, ``U (N, 3)``, ``X (N + 1, 6)``, ``cost`` of
            eq. (7.10). Never raises on solver failure (``success=False`` and the
            last iterate); the next solve then starts cold.
        """
        start = time.perf_counter()
        p = self.params
        x0 = vector("x0", x0, _NX)
        R = target_trajectory(target, p.N, p.dt)
        w = weights_array(weights, p.weights)
        lo, hi, vmax = solve_limits(p, u_min, u_max, v_max)
        x_guess, lam_unscaled = self._guess(x0, lo, hi)
        Xg, Ug, _ = self._split(x_guess)
        scale = 1.0 / max(float(self._cost(Xg[:, :3].T, Ug.T, R.T, w)), 1.0) if self._scaled else 1.0
        lam = None if lam_unscaled is None else lam_unscaled * scale
        raw = self._compiled.solve([x0, R.T, w, lo, hi, vmax, scale], x_guess, lam)
        usable = raw.success and np.all(np.isfinite(raw.x)) and np.all(np.isfinite(raw.lam_g))
        self._previous = (raw, scale) if usable else None
        if not raw.success:
            log.info("NMPC %s failed: %s after %d iterations", self._compiled.backend.name, raw.status, raw.iterations)
        U, X = raw.outputs[0].T.copy(), raw.outputs[1].T.copy()
        extra: dict[str, Any] = {"backend": self._compiled.backend.name}
        if p.soft_terminal:
            extra["terminal_slack"] = raw.outputs[3].ravel()
        return Solution(u=U[0].copy(), cost=float(raw.outputs[2].item()), success=raw.success, status=raw.status,
                        iterations=raw.iterations, solve_time=time.perf_counter() - start, U=U, X=X,
                        extra=extra)


def solve_nmpc(x0: ArrayLike, target_pos: ArrayLike, target_vel: ArrayLike,
               params: NMPCParams | None = None) -> Solution:
    """One-shot NMPC solve for notebooks: build, solve once from a cold start.

    Parameters
    ----------
    x0 : array_like, shape (6,)
        UAV state ``[p (m), v (m/s)]``.
    target_pos, target_vel : array_like, shape (3,)
        Target position (m) and velocity (m/s), predicted with constant velocity.
    params : NMPCParams, optional
        Problem options; the canonical problem if omitted.
    """
    return NMPC(params).solve(x0, (target_pos, target_vel))
