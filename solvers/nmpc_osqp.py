"""The NMPC of chapter 7 as a sequence of condensed QPs on the ``osqp`` package.

The problem of :mod:`chase.ocp.horizon.nmpc`, eq. (7.10) on the exact ZOH double
integrator, is a QP except for the speed limit ``|v_k| <= v_max`` (k = 1..N).
Condensed over the controls ``U = [u_0..u_{N-1}]`` (the states are affine in
``U``: ``p_k = p_0 + k dt v_0 + sum_{j<k} dt^2 (k - j - 1/2) u_j``,
``v_k = v_0 + sum_{j<k} dt u_j``), the cost is ``U' H U / 2 + q' U`` with a
constant ``H`` per weight set, the input box is a box, and the speed limit is
linearised about a plan ``v_bar``: with ``c_k = v_bar_k / |v_bar_k|`` the
first-order model of ``|v_k|`` at ``v_bar_k`` is the cut

``c_k . v_k <= v_max``,

a half-space containing the speed ball, tangent to it at ``v_max c_k``. The
curvature of the limit enters ``H`` as the Lagrangian term
``mu_k (I - c_k c_k') / |v_bar_k|`` (``mu_k`` the cut's multiplier), so a
second QP, linearised about the first one's plan, converges like Newton's
method. A plan that obeys the limit satisfies the NLP's KKT conditions
whenever it satisfies the QP's (an active cut then has ``v_k = v_max c_k``,
the direction of the gradient of ``|v_k|``), so the result is the NLP's
optimum, not an approximation of it; a cut of any direction is a relaxation,
so an inactive stale cut is harmless and is only refreshed when the plan
comes near the limit (each matrix change costs OSQP a refactorisation).

OSQP is set up once; each solve writes numbers into precomputed positions of
``q, l, u`` (and of the values of ``P`` and ``A`` when they change) through
``OSQP.update``, warm starts from the previous plan and multipliers shifted
by one stage, and solves a second QP only when the plan breaks the speed
limit by more than the backend's ``tol``. ADMM serves as the active-set
predictor: its iterate's active set is polished to the exact KKT point and
checked (feasible, multipliers of the right sign), with more ADMM iterations
only when that check fails.
"""
from __future__ import annotations

import dataclasses
import logging
import time

import numpy as np
import osqp
import scipy.sparse as sp
from numpy.typing import ArrayLike
from scipy.linalg import cho_factor, cho_solve

from chase.models._validate import vector
from chase.models.discretise import zoh_matrices
from chase.ocp.horizon.nmpc import NMPC, NMPCParams
from chase.ocp.horizon.tracking import (
    TrackingProblem,
    TrackingWeights,
    solve_limits,
    target_trajectory,
    weights_array,
)
from chase.ocp.nlp.backend import as_backend
from chase.ocp.nlp.solution import Solution
from chase.solvers.gradient_oc import GradientOC
from chase.solvers.params import GradientOCParams

log = logging.getLogger(__name__)

_NX, _NU = 6, 3
_SOLVED = 1  # OSQP_SOLVED
_SPEED_FLOOR = 1e-6  # m/s: below this a plan's velocity has no direction to cut along
_REFRESH = 0.9  # refresh the cuts when the plan's speed exceeds this fraction of v_max
_POLISH_TOL = 1e-9  # feasibility (row units) and relative multiplier-sign tolerance of a polished point
# ADMM passes of growing accuracy, each followed by the polish, until one is accepted. Measured on
# the canonical loop: from the shifted warm start five iterations identify the active set at most
# steps; the later passes run in the transient and when the speed limit's active set changes.
_PASSES = ({"eps_abs": 1e-4, "eps_rel": 1e-4, "max_iter": 5},
           {"eps_abs": 1e-5, "eps_rel": 1e-5, "max_iter": 200},
           {"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iter": 4000})
_OSQP_SETTINGS = {"verbose": False, "polishing": False, "warm_starting": True, "check_termination": 5,
                  **_PASSES[0]}


def _csc(shape: tuple[int, int], rows: np.ndarray, cols: np.ndarray) -> tuple[sp.csc_matrix, np.ndarray]:
    """A CSC pattern and, per stored value, the index of its entry in ``rows``/``cols``.

    Values are written as ``data = values[order]`` with ``values`` listed in
    the order of ``rows``/``cols``; explicit zeros stay in the pattern.
    """
    m = sp.csc_matrix((np.arange(1, rows.size + 1, dtype=float), (rows, cols)), shape=shape)
    m.sort_indices()
    return m, m.data.astype(int) - 1


class OSQPNMPC:
    """NMPC tracker solved by sequential condensed QPs on ``osqp`` (backend ``"osqp"``).

    Same :meth:`solve` signature and :class:`~chase.ocp.nlp.solution.Solution` as
    :class:`chase.ocp.horizon.nmpc.NMPC`. The backend's ``max_iter`` caps the QPs per solve,
    ``tol`` is the speed-limit violation (m/s) that triggers another QP, and
    ``max_cpu_time`` is OSQP's time limit per QP (s).

    Parameters
    ----------
    params : NMPCParams
        Horizon, limits, default weights; ``params.backend.name`` must be ``"osqp"``.

    Examples
    --------
    >>> mpc = OSQPNMPC(NMPCParams(backend="osqp"))
    >>> sol = mpc.solve(x0, (target_pos, target_vel))   # doctest: +SKIP
    """

    def __init__(self, params: NMPCParams | None = None) -> None:
        self.params = p = params or NMPCParams(backend="osqp")
        self._backend = backend = as_backend(p.backend)  # already a Backend (NMPCParams makes it one), typed so
        if backend.name != "osqp":
            raise ValueError(f"backend.name: OSQPNMPC needs 'osqp', got {backend.name!r}")
        N, dt = p.N, p.dt
        self._F, self._G = zoh_matrices(3, dt)
        self._nu = nu = _NU * N
        self.nz = nu + (3 if p.soft_terminal else 0)
        lag = np.arange(1, N + 1)[:, None] - np.arange(N)[None, :]  # k - j for x_k (k = 1..N), u_j
        self._Sp = np.kron(np.where(lag > 0, dt**2 * (lag - 0.5), 0.0), np.eye(3))
        self._Sv = np.kron(np.where(lag > 0, dt, 0.0), np.eye(3))
        self._steps = np.arange(1, N + 1)[:, None] * dt
        final = np.repeat(np.arange(N) == N - 1, 3)
        self._H_stage = 2.0 * dt * (self._Sp.T * ~final) @ self._Sp
        self._H_final = 2.0 * (self._Sp.T * final) @ self._Sp
        self._later = np.maximum.outer(np.arange(N), np.arange(N))
        self._build()
        self._w_H = p.weights.as_array()
        self._H = self._hessian(self._w_H)
        self._p_values, self._px = np.zeros(self._P.nnz), np.zeros(0)
        self._H_chol: tuple[np.ndarray, tuple] | None = None
        self._write_P(self._H)
        self._P.data[:] = self._px
        self._solver = osqp.OSQP()
        self._solver.setup(self._P, np.zeros(self.nz), self._A, self._l, self._u,
                           time_limit=backend.max_cpu_time, **_OSQP_SETTINGS)
        self._previous: tuple[np.ndarray, np.ndarray] | None = None

    # -- structure, built once ---------------------------------------------------------------
    def _build(self) -> None:
        """``P``: dense upper triangle over ``U`` (and the slack diagonal). ``A`` rows: the input box
        (3N), one speed cut per stage (N), with ``soft_terminal`` the L1 terminal rows (6)."""
        p, N, nu, nz = self.params, self.params.N, self._nu, self.nz
        iu, ju = np.triu_indices(nu)
        self._triu = (iu, ju)
        self._P, self._p_order = _csc((nz, nz), np.r_[iu, np.arange(nu, nz)], np.r_[ju, np.arange(nu, nz)])
        r, j = np.nonzero(self._Sv[::3, ::3])  # the cut of stage r + 1 sees u_j for j <= r
        cut_cols = (3 * j[:, None] + np.arange(3)).ravel()
        rows, cols = [np.arange(nu), np.repeat(nu + r, 3)], [np.arange(nu), cut_cols]
        values = [np.ones(nu), np.zeros(cut_cols.size)]
        self._cut_stage, self._r_cut = r, nu
        n_rows = nu + N
        if p.soft_terminal:
            # p_N - s <= r_N and p_N + s >= r_N with p_N = p_N,free + Sp_N U; together they imply
            # s >= 0, whose own row would make the KKT system singular wherever p_N = r_N
            self._r_soft, s = n_rows, nu + np.arange(3)
            for block, sign in ((0, -1.0), (3, 1.0)):
                rows += [n_rows + block + np.repeat(np.arange(3), nu), n_rows + block + np.arange(3)]
                cols += [np.tile(np.arange(nu), 3), s]
                values += [self._Sp[-3:].ravel(), np.full(3, sign)]
            n_rows += 6
        self.ng = n_rows
        self._A, self._a_order = _csc((n_rows, nz), np.concatenate(rows), np.concatenate(cols))
        self._a_values = np.concatenate(values)
        self._a_cut = slice(nu, nu + cut_cols.size)
        self._A.data[:] = self._a_values[self._a_order]
        self._A_gen = self._A[nu:].toarray()  # the rows other than the box, dense, for the polish
        self._gen_cut = (np.repeat(r, 3), cut_cols)
        self._c = np.zeros((N, 3))  # the cut normals in A now
        self._l, self._u = np.full(n_rows, -np.inf), np.full(n_rows, np.inf)
        self._q = np.zeros(nz)
        if p.soft_terminal:
            self._q[nu:] = p.terminal_penalty
        shift = np.arange(n_rows)
        shift[:nu - _NU] += _NU
        shift[nu:nu + N - 1] += 1
        self._dual_shift = shift

    def _hessian(self, w: np.ndarray) -> np.ndarray:
        """Hessian of eq. (7.10) in ``z`` for weights ``w = [w_pos, w_u, w_final]`` (zero on the slack)."""
        nu = self._nu
        H = np.zeros((self.nz, self.nz))
        H[:nu, :nu] = w[0] * self._H_stage + w[2] * self._H_final
        H[np.arange(nu), np.arange(nu)] += 2.0 * w[1] * self.params.dt
        return H

    def _write_P(self, H: np.ndarray) -> bool:
        """Store ``H``'s upper triangle as ``P``'s values; whether they changed."""
        self._p_values[:self._triu[0].size] = H[self._triu]
        px = self._p_values[self._p_order]
        changed = not np.array_equal(px, self._px)
        self._px = px
        return changed

    # -- per solve ---------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the previous solution: the next solve is a cold start (e.g. after a target switch)."""
        self._previous = None

    def _rollout(self, x0: np.ndarray, U: np.ndarray) -> np.ndarray:
        """States ``x_0..x_N`` (N + 1, 6) of the exact ZOH from ``x0`` under ``U`` (flat, 3N)."""
        X = np.empty((self.params.N + 1, _NX))
        X[0] = x0
        X[1:, :3] = x0[:3] + self._steps * x0[3:] + (self._Sp @ U).reshape(-1, 3)
        X[1:, 3:] = x0[3:] + (self._Sv @ U).reshape(-1, 3)
        return X

    def _guess(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Primal and dual guess: the previous solution shifted by one stage, or coasting."""
        if self._previous is None:
            return np.zeros(self.nz), np.zeros(self.ng)
        z_prev, y_prev = self._previous
        nu = self._nu
        z = np.empty_like(z_prev)
        z[:nu - _NU], z[nu - _NU:] = z_prev[_NU:nu], z_prev[nu - _NU:]
        z[:nu] = np.clip(z[:nu].reshape(-1, 3), lo, hi).ravel()
        return z, y_prev[self._dual_shift]

    def _linearise(self, x0: np.ndarray, z: np.ndarray, mu: np.ndarray, v_max: float,
                   refresh: bool) -> tuple[np.ndarray | None, bool]:
        """Speed cuts about the rollout of ``z``'s controls: (curvature Hessian or None, whether A changed).

        The cuts are refreshed when asked or when the plan's speed nears
        ``v_max``. The Hessian of ``sum_k mu_k |v_k|`` in ``U`` is
        ``Sv' blkdiag(mu_k (I - c_k c_k') / |v_k|) Sv``, whose (i, j) block is
        ``dt^2 sum_{k > max(i, j)} mu_k (I - c_k c_k') / |v_k|``.
        """
        p, N = self.params, self.params.N
        V = self._rollout(x0, z[:self._nu])[1:, 3:]
        speed = np.linalg.norm(V, axis=1)
        refresh = refresh or float(speed.max()) > _REFRESH * v_max
        if refresh:
            has_dir = speed > _SPEED_FLOOR
            self._c = np.where(has_dir[:, None], V / np.maximum(speed, _SPEED_FLOOR)[:, None], 0.0)
            self._a_values[self._a_cut] = (p.dt * self._c[self._cut_stage]).ravel()
            self._A_gen[self._gen_cut] = self._a_values[self._a_cut]
        # a zero normal (no direction yet) makes the row 0 <= v_max - 0: inactive
        self._u[self._r_cut:self._r_cut + N] = v_max - self._c @ x0[3:]
        kappa = np.maximum(mu, 0.0) / np.maximum(speed, _SPEED_FLOOR)
        if not refresh or not np.any(kappa > 0.0):
            return None, refresh
        c = self._c
        D = kappa[:, None, None] * (np.eye(3) - c[:, :, None] * c[:, None, :])
        tail = np.cumsum(D[::-1], axis=0)[::-1]  # tail[m] = sum over stages m + 1..N
        blocks = p.dt**2 * tail[self._later]  # (N, N, 3, 3)
        return blocks.transpose(0, 2, 1, 3).reshape(self._nu, self._nu), refresh

    def _cost(self, X: np.ndarray, U: np.ndarray, R: np.ndarray, w: np.ndarray) -> float:
        """Eq. (7.10) of the plan."""
        e = X[:, :3] - R
        N, dt = self.params.N, self.params.dt
        return float((w[0] * np.sum(e[:N] ** 2) + w[1] * np.sum(U**2)) * dt + w[2] * np.sum(e[N] ** 2))

    def solve(self, x0: ArrayLike, target: ArrayLike | tuple[ArrayLike, ArrayLike],
              weights: TrackingWeights | ArrayLike | None = None, *, u_min: ArrayLike | None = None,
              u_max: ArrayLike | None = None, v_max: float | None = None) -> Solution:
        """Solve the NMPC problem once, warm started from the previous solution.

        Arguments and result as :meth:`chase.ocp.horizon.nmpc.NMPC.solve`; ``iterations``
        counts the QPs, ``extra`` holds ``admm_iterations``, ``polished``
        (QPs solved exactly on their active set) and ``speed_violation``
        (m/s, of the returned plan). Never raises on solver failure
        (``success=False`` with the last plan or the guess); the next solve
        then starts cold.
        """
        start = time.perf_counter()
        p, N, nu = self.params, self.params.N, self._nu
        x0 = vector("x0", x0, _NX)
        R = target_trajectory(target, N, p.dt)
        w = weights_array(weights, p.weights)
        lo, hi, vmax = solve_limits(p, u_min, u_max, v_max)
        if not np.array_equal(w, self._w_H):
            self._H, self._w_H = self._hessian(w), w
        z, y = self._guess(lo, hi)
        # q = Sp' W (p_free - r), W the stage weights 2 (dt w_pos, ..., dt w_pos, w_final)
        weight = np.full(N, 2.0 * w[0] * p.dt)
        weight[-1] = 2.0 * w[2]
        q_track = self._Sp.T @ (np.repeat(weight, 3) * (x0[:3] + self._steps * x0[3:] - R[1:]).ravel())
        self._l[:nu], self._u[:nu] = np.tile(lo, N), np.tile(hi, N)
        if p.soft_terminal:
            s, e_N = self._r_soft, R[N] - x0[:3] - self._steps[-1] * x0[3:]
            self._u[s:s + 3], self._l[s + 3:s + 6] = e_N, e_N
        solved, status, qps, admm, polished, violation = False, "not_solved", 0, 0, 0, np.inf
        while qps < self._backend.max_iter:
            Hc, a_changed = self._linearise(x0, z, y[self._r_cut:self._r_cut + N], vmax, refresh=qps > 0)
            H = self._H
            self._q[:nu] = q_track
            if Hc is not None:
                H = H.copy()
                H[:nu, :nu] += Hc
                self._q[:nu] -= Hc @ z[:nu]  # the curvature model is centred on the linearisation point
            self._update(H, a_changed)
            solved, status, z_new, y_new, iters, exact = self._qp(H, z, y)
            qps, admm, polished = qps + 1, admm + iters, polished + exact
            if not solved:
                break
            z, y = z_new, y_new
            X = self._rollout(x0, z[:nu])
            violation = float(np.sqrt(np.max(np.einsum("ij,ij->i", X[1:, 3:], X[1:, 3:]))) - vmax)
            if violation <= self._backend.tol:
                break
            status = "speed_limit_linearisation_not_converged"
        success = solved and violation <= self._backend.tol
        self._previous = (z, y) if success else None
        if not success:
            log.info("NMPC osqp failed: %s after %d QPs", status, qps)
        U = z[:nu].reshape(N, _NU).copy()
        if not solved:
            X = self._rollout(x0, z[:nu])
        extra = {"backend": "osqp", "admm_iterations": admm, "polished": polished,
                 "speed_violation": max(violation, 0.0)}
        if p.soft_terminal:
            extra["terminal_slack"] = z[nu:].copy()
        return Solution(u=U[0].copy(), cost=self._cost(X, U, R, w), success=success, status=status,
                        iterations=qps, solve_time=time.perf_counter() - start, U=U, X=X, extra=extra)

    def _update(self, H: np.ndarray, a_changed: bool) -> None:
        """Write this QP's numbers into OSQP; ``P`` and ``A`` only when they changed (each refactors)."""
        kwargs = {"q": self._q, "l": self._l, "u": self._u}
        if self._write_P(H):
            kwargs["Px"] = self._px
        if a_changed:
            kwargs["Ax"] = self._a_values[self._a_order]
        self._solver.update(**kwargs)

    def _qp(self, H: np.ndarray, z: np.ndarray, y: np.ndarray) -> tuple[bool, str, np.ndarray, np.ndarray, int, bool]:
        """One QP from the guess ``(z, y)``: ADMM predicts the active set, :meth:`_polish` solves on it.

        When the polish rejects the prediction, ADMM continues from its iterate
        with a tighter tolerance (``_PASSES``); failing all, a converged ADMM
        iterate is kept. Returns (solved, status, z, y, ADMM iterations, polished).
        """
        iters, guess, exact = 0, (z, y), None
        for i, settings in enumerate(_PASSES):
            if i > 0:
                self._solver.update_settings(**settings)
            self._solver.warm_start(x=guess[0], y=guess[1])
            res = self._solver.solve(raise_error=False)
            iters += int(res.info.iter)
            if not (np.all(np.isfinite(res.x)) and np.all(np.isfinite(res.y))):
                break
            guess = (res.x, res.y)
            exact = self._polish(H, res.x, res.y)
            if exact is not None:
                break
        if i > 0:
            self._solver.update_settings(**_PASSES[0])
        if exact is not None:
            return True, "solved", *exact, iters, True
        solved = res.info.status_val == _SOLVED
        return solved, str(res.info.status), (res.x if solved else z), (res.y if solved else y), iters, False

    def _polish(self, H: np.ndarray, z: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """The exact QP solution on the active set of the ADMM iterate ``(z, y)``, if it is one.

        A row is active at its upper (lower) bound where the bound is nearer
        than the multiplier is positive (negative), OSQP's own polishing rule.
        Controls at an active box bound are fixed there, and the KKT system of
        the other variables and the active general rows is solved densely; the
        result is the QP's optimum (the QP is convex) when it is feasible and
        its multipliers have the right signs, else ``None``. (OSQP's own
        polishing is off: it prints to stdout when no row is active, whatever
        ``verbose`` says.)
        """
        nu, A = self._nu, self._A_gen
        Az = np.concatenate([z[:nu], A @ z])
        upper, lower = self._u - Az < y, Az - self._l < -y
        active = upper | lower
        if not active.any():
            z_free = self._unconstrained(H)
            return None if z_free is None else self._check(z_free, np.zeros(self.ng), upper, lower)
        fixed = np.zeros(self.nz, dtype=bool)
        fixed[:nu] = active[:nu]
        free = ~fixed
        bound = np.where(upper, self._u, self._l)
        z_new = np.zeros(self.nz)
        z_new[fixed] = bound[:nu][active[:nu]]
        rows = A[active[nu:]]
        n_free = int(np.count_nonzero(free))
        K = np.zeros((n_free + rows.shape[0], n_free + rows.shape[0]))
        K[:n_free, :n_free] = H[np.ix_(free, free)]
        K[n_free:, :n_free] = rows[:, free]
        K[:n_free, n_free:] = rows[:, free].T
        rhs = np.concatenate([-self._q[free] - H[np.ix_(free, fixed)] @ z_new[fixed],
                              bound[nu:][active[nu:]] - rows[:, fixed] @ z_new[fixed]])
        try:
            sol = np.linalg.solve(K, rhs)
        except np.linalg.LinAlgError:
            return None
        z_new[free] = sol[:n_free]
        y_new = np.zeros(self.ng)
        y_new[nu:][active[nu:]] = sol[n_free:]
        # the box multipliers from stationarity, H z + q + A' y = 0
        gradient = H @ z_new + self._q + A.T @ y_new[nu:]
        y_new[:nu][active[:nu]] = -gradient[:nu][active[:nu]]
        return self._check(z_new, y_new, upper, lower)

    def _unconstrained(self, H: np.ndarray) -> np.ndarray | None:
        """``argmin z' H z / 2 + q' z`` (``None`` if ``H`` is singular, e.g. on a free slack).

        The Cholesky factor of the weights' Hessian is kept between solves.
        """
        try:
            if H is not self._H:
                return np.linalg.solve(H, -self._q)
            if self._H_chol is None or self._H_chol[0] is not H:
                self._H_chol = (H, cho_factor(H, check_finite=False))
        except np.linalg.LinAlgError:
            return None
        return cho_solve(self._H_chol[1], -self._q, check_finite=False)

    def _check(self, z: np.ndarray, y: np.ndarray, upper: np.ndarray,
               lower: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """``(z, y)`` if it is feasible and its multipliers have the signs of the assumed active set."""
        nu = self._nu
        Az = np.concatenate([z[:nu], self._A_gen @ z])
        dual_tol = _POLISH_TOL * (1.0 + np.max(np.abs(y), initial=0.0))
        if (np.all(np.isfinite(z)) and np.all(Az <= self._u + _POLISH_TOL) and np.all(Az >= self._l - _POLISH_TOL)
                and np.all(y[upper] >= -dual_tol) and np.all(y[lower & ~upper] <= dual_tol)):
            return z, y
        return None


def make_nmpc(params: NMPCParams | None = None) -> NMPC | OSQPNMPC | GradientOC:
    """The NMPC for ``params.backend``: :class:`OSQPNMPC` for ``"osqp"``, the gradient method
    :class:`chase.solvers.gradient_oc.GradientOC` (thesis 7.3.2, at its default descent options) on the same
    tracking problem for ``"gradient"``, else :class:`chase.ocp.horizon.nmpc.NMPC`."""
    params = params or NMPCParams()
    name = as_backend(params.backend).name
    if name == "gradient":
        problem = {f.name: getattr(params, f.name) for f in dataclasses.fields(TrackingProblem)}
        return GradientOC(GradientOCParams(**problem))
    return OSQPNMPC(params) if name == "osqp" else NMPC(params)
