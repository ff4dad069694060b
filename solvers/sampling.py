"""The sampling reference solver: thesis Algorithm 1 and its reference [14], for any StageProblem.

The thesis solves its min-max problems by sampling: controls on the boundary
of the feasible set (box edges replaced by the speed-band arcs, Algorithm 1
steps 4-10) and inside it (step 11); each sample's worst case is taken over a
grid of the adversary's directions; the best sample is polished by gradient
descent with Armijo's rule (step 15). Here:

- boundary samples come from the problem's own sampler (edges and arcs, ``n_edge``
  per edge or arc) and from ray bisection: rays from a feasible interior point
  to the bounding box, bisected to the first constraint crossing;
- interior samples are a deterministic low-discrepancy (Kronecker) sequence in
  the bounding box, kept where feasible;
- every evaluation is vectorised (the problem's numpy ``cost_batch`` or its
  CasADi Function over many columns); no Python loop over samples;
- with ``closed_form_inner`` (the tracker's and the evader's default) the inner
  optimum is the problem's closed form instead of the grid: exact, and one numpy
  kernel per batch instead of one per grid direction;
- the polish is projected gradient descent with the textbook Armijo test along
  the projection arc, ``phi(x(a)) <= phi(u) + c grad . (x(a) - u)`` with
  ``x(a) = P(u - a grad)``. The reference implementation's test has the wrong
  sign and its step is not projected. ``P`` backtracks into feasibility: the
  last feasible point on the segment from the (feasible) iterate to the trial
  point, found by vectorised bisection. It is not the Euclidean projection, so
  an iterate on the boundary whose gradient points outward stops there; the
  boundary samples cover that case, to their spacing; with ``boundary_polish``
  (the evader's default) the descent goes on from there along the active
  constraints (Rosen's gradient projection, restored toward an interior
  point), to a KKT point of the boundary. The backtracking trials are projected
  and evaluated a batch at a time; the first to pass is taken, as one by one.

Algorithm 1 stops at the best boundary sample when it beats the interior; the
polish here starts from the best sample of either kind (it only accepts
decreases, so it never loses to Algorithm 1).
"""
from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from chase.ocp.minmax.evader import EvaderMaximiser, EvaderParams, EvaderStage
from chase.ocp.minmax.tracker import MinMaxTracker, TrackerParams
from chase.ocp.minmax.tracker_stage import TrackerStage
from chase.ocp.nlp.adversary import AdversarySearch, directions
from chase.ocp.nlp.batch_eval import BatchFunction, correctly_rounded
from chase.ocp.nlp.solution import Solution
from chase.ocp.nlp.stage_problem import StageProblem
from chase.solvers.params import EVADER_SAMPLING, SamplingParams

SOLVERS = ("opti", "sampling")
_BISECT = 24  # points per bisection round (resolution 1/24^rounds of the segment)
_TRIALS = 8  # at most this many Armijo backtracking steps projected and evaluated in one batch
_FRAC = np.linspace(0.0, 1.0, _BISECT + 1)[1:]  # the bisection round's points as fractions of the bracket
_POLISH_ROUNDS = 6  # bisection rounds of the boundary polish's restoration: 1/24^6 (5e-9) of the segment
_ACTIVE = 1e-6  # a constraint row (m/s or m/s^2) within this of zero is active for the boundary polish
_POLISH_TRIALS = 40  # backtracking steps of one boundary-polish line search


def kronecker(n: int, d: int) -> np.ndarray:
    """``n`` points of the additive recurrence ``frac(1/2 + k alpha)`` in ``[0, 1)^d`` (Roberts' R_d sequence)."""
    g = 2.0
    for _ in range(30):
        g = (1 + g) ** (1 / (d + 1))
    alpha = g ** -np.arange(1, d + 1)
    return np.mod(0.5 + np.arange(1, n + 1)[:, None] * alpha, 1.0)


class SamplingSolver:
    """Algorithm 1 for one :class:`~chase.ocp.nlp.stage_problem.StageProblem`, set up once.

    Parameters
    ----------
    problem : StageProblem
    params : SamplingParams
    """

    def __init__(self, problem: StageProblem, params: SamplingParams | None = None) -> None:
        params = params or SamplingParams()
        self.problem, self.params = problem, params
        self.grid = directions(problem.nw, params.n_adversary) if problem.nw else np.zeros((1, 0))
        self.unit = kronecker(params.n_sam, problem.nu)
        self.rays = directions(problem.nu, params.n_rays) if params.n_rays else np.zeros((0, problem.nu))
        u, w, p = ca.SX.sym("u", problem.nu), ca.SX.sym("w", problem.nw), ca.SX.sym("p", problem.layout.size)
        self._closed: BatchFunction | None = None
        # d phi / du: of (u, p) with the closed-form inner optimum, else of (u, w, p); a DM or an array.
        self._grad: Callable[..., Any]
        if params.closed_form_inner and problem.closed_form is not None:
            self._closed = BatchFunction(problem.closed_form)
            phi = problem.sign * problem.closed_form(u, p)[0]
            grad = ca.Function("sampling_grad", [u, p], [ca.gradient(phi, u)])
            if correctly_rounded(grad):  # CasADi's values bit for bit, without its DM conversions
                batch = BatchFunction(grad)
                self._grad = lambda uu, pp: batch(uu, pp)[0]
            else:
                self._grad = grad
        else:
            phi = problem.sign * problem.cost(u, w, p)
            self._grad = ca.Function("sampling_grad", [u, w, p], [ca.gradient(phi, u)])
        needs_search = problem.nw and problem.closed_form is None
        self._report = AdversarySearch(problem, params.n_report) if needs_search else None
        self._active_rows: ca.Function | None = None
        if params.boundary_polish:
            g_fn = problem.constraints if problem.constraints.is_a("SXFunction") else problem.constraints.expand()
            g = g_fn(u, p)
            self._active_rows = ca.Function("sampling_rows", [u, p], [g, ca.jacobian(g, u)])

    # ------------------------------------------------------------------ evaluation
    def worst_on_grid(self, u: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Grid worst case ``max_j phi(u, w_j)`` of rows of ``u`` and the index of the maximiser."""
        values = self.problem.phi_batch(u, self.grid, p)
        j = np.argmax(values, axis=1)
        return values[np.arange(values.shape[0]), j], j

    def objective(self, u: np.ndarray, p: np.ndarray) -> np.ndarray:
        """The inner optimum that is optimised, ``phi`` of rows of ``u``: exact (closed form) or on the grid."""
        if self._closed is not None:
            return self.problem.sign * self._closed(np.atleast_2d(u).T, p)[0][0]
        return self.worst_on_grid(u, p)[0]

    def _gradient(self, u: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Gradient of :meth:`objective` at ``u`` (at the grid's maximiser on the grid)."""
        if self._closed is not None:
            return np.asarray(self._grad(u, p), dtype=float).ravel()
        _, j = self.worst_on_grid(u[None, :], p)
        return np.asarray(self._grad(u, self.grid[j[0]], p), dtype=float).ravel()

    def _feasible(self, u: np.ndarray, p: np.ndarray) -> np.ndarray:
        return self.problem.violation(u, p) <= self.params.feas_tol

    def _last_feasible(self, start: np.ndarray, end: np.ndarray, p: np.ndarray,
                       rounds: int | None = None) -> np.ndarray:
        """Per row, the last feasible point of ``start + l (end - start)`` before the first infeasible one.

        ``start`` rows are feasible. Vectorised bisection: ``rounds`` (default
        ``bisect_rounds``) rounds of ``_BISECT`` points each.
        """
        lo, hi = np.zeros(start.shape[0]), np.ones(start.shape[0])
        delta = end - start
        active = np.arange(start.shape[0])
        for _ in range(self.params.bisect_rounds if rounds is None else rounds):
            lam = lo[active, None] + (hi - lo)[active, None] * _FRAC[None, :]
            pts = start[active, None, :] + lam[:, :, None] * delta[active, None, :]
            ok = self._feasible(pts.reshape(-1, start.shape[1]), p).reshape(lam.shape)
            first_bad = np.where(ok.all(axis=1), _BISECT, np.argmin(ok, axis=1))
            rows = np.arange(active.size)
            new_lo = np.where(first_bad > 0, lam[rows, np.maximum(first_bad - 1, 0)], lo[active])
            hi[active] = np.where(first_bad < _BISECT, lam[rows, np.minimum(first_bad, _BISECT - 1)], hi[active])
            lo[active] = new_lo
            # a segment feasible to its end (lo == hi) would repeat that point in every later round
            active = active[lo[active] != hi[active]]
            if not active.size:
                break
        return start + lo[:, None] * delta

    def _ray_boundary(self, centre: np.ndarray, lb: np.ndarray, ub: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Boundary points on rays from a feasible ``centre`` to the bounding box."""
        if not self.rays.shape[0]:
            return np.zeros((0, self.problem.nu))
        with np.errstate(divide="ignore", invalid="ignore"):
            t_box = np.where(self.rays > 0, (ub - centre) / self.rays,
                             np.where(self.rays < 0, (lb - centre) / self.rays, np.inf)).min(axis=1)
        ends = centre + t_box[:, None] * self.rays
        return self._last_feasible(np.repeat(centre[None, :], ends.shape[0], axis=0), ends, p)

    # ------------------------------------------------------------------ solving
    def solve(self, p: ArrayLike) -> Solution:
        """Algorithm 1 at parameters ``p``; never raises.

        Returns
        -------
        Solution
            ``cost`` the inner optimum of the original cost at ``u`` (closed
            form, or a polished dense adversary search); ``success`` false when
            no sample is feasible (then ``u`` is the least violating sample);
            ``iterations`` the gradient steps. ``extra``: ``w`` (the adversary's
            reply), ``cost_grid`` (the value that was optimised: on the grid, or
            the closed form with ``closed_form_inner``),
            ``violation``, ``source`` (``"boundary"``/``"interior"``), ``n_feasible``.
        """
        clock = time.perf_counter()
        p = np.asarray(p, dtype=float).ravel()
        pr, prm = self.problem, self.params
        lb, ub = pr.bounding_box(p)
        interior = lb + (ub - lb) * self.unit
        sampled = pr.boundary(p, prm.edge) if pr.boundary is not None else np.zeros((0, pr.nu))
        if self.rays.shape[0]:
            ok_in = self._feasible(interior, p)
            parts = [sampled]
            if ok_in.any():
                feasible_in = interior[ok_in]
                centre = feasible_in[np.argmin(np.linalg.norm(feasible_in - feasible_in.mean(axis=0), axis=1))]
                parts.append(self._ray_boundary(centre, lb, ub, p))
            boundary = np.vstack(parts)
            ok_bd = self._feasible(boundary, p) if boundary.shape[0] else np.zeros(0, dtype=bool)
        else:  # no rays wait for a feasible interior point: one feasibility test for every sample
            boundary = sampled
            ok = self._feasible(np.vstack([boundary, interior]), p)
            ok_bd, ok_in = ok[:boundary.shape[0]], ok[boundary.shape[0]:]
        candidates = np.vstack([boundary[ok_bd], interior[ok_in]])
        n_feasible = candidates.shape[0]
        if not n_feasible:
            everything = np.vstack([boundary, interior])
            u = everything[np.argmin(pr.violation(everything, p))]
            return self._result(u, float(self.objective(u[None, :], p)[0]), p, clock, False, "no_feasible_sample", 0,
                                "none", 0)
        values = self.objective(candidates, p)
        k = int(np.argmin(values))
        source = "boundary" if k < int(ok_bd.sum()) else "interior"
        centre = None
        if self._active_rows is not None and ok_in.any():  # the boundary polish restores toward it
            feasible_in = interior[ok_in]
            centre = feasible_in[np.argmin(np.linalg.norm(feasible_in - feasible_in.mean(axis=0), axis=1))]
        u, f, iterations = self._descend(candidates[k], float(values[k]), p, float(np.linalg.norm(ub - lb)), centre)
        return self._result(u, f, p, clock, True, "Sampling_Succeeded", iterations, source, n_feasible)

    def _descend(self, u: np.ndarray, f: float, p: np.ndarray, scale: float,
                 centre: np.ndarray | None = None) -> tuple[np.ndarray, float, int]:
        """Projected gradient descent on :meth:`objective` with the textbook Armijo test: ``(u, phi(u), steps)``.

        With ``boundary_polish`` and a feasible interior ``centre``, a step that stalls on the
        boundary (the gradient points out of the set, so the last feasible point on the segment is
        ``u`` itself) is replaced by :meth:`_boundary_step` along the active constraints.
        """
        prm = self.params
        alpha = None
        polish_alpha = 0.1 * scale
        for it in range(prm.max_iter):
            g = self._gradient(u, p)
            gnorm = float(np.linalg.norm(g))
            if gnorm == 0.0:
                return u, f, it
            if alpha is None:
                alpha = 0.1 * scale / gnorm  # first trial moves a tenth of the box diagonal
            step = self._armijo(u, f, g, alpha, p)
            if centre is not None and (step is None or np.linalg.norm(step[0] - u) < prm.step_tol):
                polished = self._boundary_step(u, f, g, p, centre, polish_alpha)
                if polished is None:
                    return u, f, it + (step is not None)
                u, f, polish_alpha = polished
                polish_alpha /= prm.armijo_beta
                continue
            if step is None:
                return u, f, it
            x, fx, alpha = step
            if np.linalg.norm(x - u) < prm.step_tol:
                return u, f, it + 1
            u, f = x, fx
            alpha /= prm.armijo_beta
        return u, f, prm.max_iter

    def _boundary_step(self, u: np.ndarray, f: float, g: np.ndarray, p: np.ndarray, centre: np.ndarray,
                       alpha: float) -> tuple[np.ndarray, float, float] | None:
        """One gradient-projection step along the active constraints (Rosen's method): ``(x, phi(x), step)``.

        The direction is the negative gradient projected onto the tangent space of the active rows
        of ``g(u, p) <= 0`` (within ``_ACTIVE``), ``d = -(grad + N mu)`` with ``mu`` the least-squares
        multipliers; where ``d`` vanishes, a row with a negative multiplier is released, and with
        none ``u`` is a KKT point (``None``). The trial ``u + a d`` leaves a curved boundary to
        second order, so it is restored to the last feasible point on the segment from the
        interior ``centre`` to it (``_POLISH_ROUNDS`` bisection rounds), and Armijo's test
        ``phi(x) <= phi(u) + c grad . (x - u)`` is backtracked from ``a = alpha / |d|``. ``None``
        when no step passes before ``a |d|`` falls below ``step_tol``.
        """
        prm = self.params
        assert self._active_rows is not None
        rows, jac = (np.asarray(m, dtype=float) for m in self._active_rows(u, p))
        normals = np.atleast_2d(jac)[rows.ravel() >= -_ACTIVE].T  # (nu, k): gradients of the active rows
        gnorm = float(np.linalg.norm(g))
        while True:
            if not normals.shape[1]:
                d = -g
                break
            mu = np.linalg.lstsq(normals, -g, rcond=None)[0]
            d = -(g + normals @ mu)
            if float(np.linalg.norm(d)) > 1e-9 * gnorm:
                break
            if mu.min() >= 0.0:
                return None  # grad + N mu = 0 with mu >= 0: first-order optimal on the boundary
            normals = np.delete(normals, int(np.argmin(mu)), axis=1)
        dnorm = float(np.linalg.norm(d))
        a = alpha / dnorm
        for _ in range(_POLISH_TRIALS):
            if a * dnorm < prm.step_tol:
                return None
            trial = u + a * d
            x = self._last_feasible(centre[None, :], trial[None, :], p, _POLISH_ROUNDS)[0]
            fx = float(self.objective(x[None, :], p)[0])
            if np.linalg.norm(x - u) >= prm.step_tol and fx <= f + prm.armijo_c * float(g @ (x - u)):
                return x, fx, a * dnorm
            a *= prm.armijo_beta
        return None

    def _armijo(self, u: np.ndarray, f: float, g: np.ndarray, alpha: float,
                p: np.ndarray) -> tuple[np.ndarray, float, float] | None:
        """Backtracking from ``alpha`` to the first step passing the Armijo test: ``(x, phi(x), step)``.

        ``None`` once the step falls below ``step_tol``. The trials ``alpha beta^k``
        are projected and evaluated in batches of 1, 2, 4, then ``_TRIALS`` (one
        answer: the first that passes, as a sequential backtracking would find).
        """
        prm = self.params
        gnorm = float(np.linalg.norm(g))
        batch = 1  # the first trial usually passes (the step grows after each acceptance): batches double from one
        while True:
            alphas = [alpha]
            while len(alphas) < batch and alphas[-1] * prm.armijo_beta * gnorm >= prm.step_tol:
                alphas.append(alphas[-1] * prm.armijo_beta)
            ends = u[None, :] - np.array(alphas)[:, None] * g[None, :]
            xs = self._last_feasible(np.repeat(u[None, :], len(alphas), axis=0), ends, p)
            fxs = self.objective(xs, p)
            for a, x, fx in zip(alphas, xs, fxs):
                if fx <= f + prm.armijo_c * float(g @ (x - u)):
                    return x, float(fx), a
            alpha = alphas[-1] * prm.armijo_beta
            if alpha * gnorm < prm.step_tol:
                return None
            batch = min(2 * batch, _TRIALS)

    def _result(self, u: np.ndarray, grid_value: float, p: np.ndarray, clock: float, success: bool, status: str,
                iterations: int, source: str, n_feasible: int) -> Solution:
        pr = self.problem
        w = None
        if self._closed is not None:
            value, w_cf = self._closed(u, p)
            cost, w = float(value[0, 0]), w_cf[:, 0]
        elif pr.closed_form is not None:
            value, w_cf = pr.closed_form(u, p)
            cost, w = float(value), np.asarray(w_cf, dtype=float).ravel()
        elif self._report is not None:
            phi, w_all = self._report.worst(u[None, :], p)
            cost, w = pr.sign * float(phi[0]), w_all[0]
        else:
            cost = pr.sign * grid_value
        extra: dict[str, Any] = {"w": w, "cost_grid": pr.sign * grid_value,
                                 "violation": float(pr.violation(u, p)[0]), "source": source,
                                 "n_feasible": n_feasible}
        return Solution(u=u, cost=cost, success=success, status=status, iterations=iterations,
                        solve_time=time.perf_counter() - clock, extra=extra)


# ---------------------------------------------------------------------- the tracker and the evader
TRACKER_SAMPLING = SamplingParams(n_sam=300, n_edge=100, n_rays=0, closed_form_inner=True, bisect_rounds=1)
"""The tracker's default sampling settings: closed-form inner maximum, 300 interior samples, no rays, 1 round.

With ``kim`` the inner maximum is the closed form (3.13)-(3.14), exact where
the 72-direction grid under-estimates it, so the polished ``u`` minimises the
true worst case rather than the grid's, with one numpy kernel per batch
instead of one per direction. The boundary keeps the reference's 100 samples
per edge or arc (with 50 the largest gap to the brute force doubles); the
rays and 700 of the interior samples go: on the 200 ``kim`` and 100 ``flee``
brute-force cases of the tests no answer moved with them gone except through
the rays (mean gap 1.80e-5 instead of 1.71e-5 for ``kim``, largest 5.27e-4
either way; ``flee`` unchanged, mean 2.96e-5, largest 5.53e-4), for about
half the solve time. One bisection round (resolution 1/24 of an Armijo
trial step: the descent goes on from the last feasible point) instead of three
moved none of those answers either; on the 200 states of the bench loop 6
answers moved, by at most 8e-6 of the cost and 2.2e-4 m/s^2 (the same with two
rounds), for about a tenth less time.
"""


class SamplingTracker:
    """The min-max tracker solved by the sampling reference; ``solve`` as
    :class:`chase.ocp.minmax.tracker.MinMaxTracker`.

    ``sampling`` defaults to :data:`TRACKER_SAMPLING`.
    """

    def __init__(self, params: TrackerParams | None = None, sampling: SamplingParams | None = None) -> None:
        self.stage = TrackerStage(params)
        self.params, self.problem = self.stage.params, self.stage.problem
        self.solver = SamplingSolver(self.problem, sampling or TRACKER_SAMPLING)

    def solve(self, uav_pos: ArrayLike, uav_vel: ArrayLike, target_pos: ArrayLike, target_vel: ArrayLike,
              bounds: Mapping[str, Any] | None = None) -> Solution:
        """As :meth:`chase.ocp.minmax.tracker.MinMaxTracker.solve`; ``cost`` the exact worst case at the sampled
        ``u``."""
        st = self.stage.state(uav_pos, uav_vel, target_pos, target_vel, bounds)
        raw = self.solver.solve(st.p)
        return self.stage.solution(st, raw.u, raw.extra["w"], violation=raw.extra["violation"],
                                   success=raw.success, status=raw.status, iterations=raw.iterations,
                                   solve_time=raw.solve_time, source=raw.extra["source"],
                                   n_feasible=raw.extra["n_feasible"])


class SamplingEvader:
    """The evader solved by the sampling reference; same ``solve`` as
    :class:`chase.ocp.minmax.evader.EvaderMaximiser`.

    ``sampling`` defaults to :data:`chase.solvers.params.EVADER_SAMPLING` (closed-form inner minimum
    where the problem has one, boundary polish); ``SamplingParams()`` is Algorithm 1's adversary grid.
    """

    def __init__(self, params: EvaderParams | None = None, sampling: SamplingParams | None = None) -> None:
        self.stage = EvaderStage(params)
        self.params, self.problem = self.stage.params, self.stage.problem
        self.solver = SamplingSolver(self.problem, sampling or EVADER_SAMPLING)

    def solve(self, uav_pos: ArrayLike, uav_vel: ArrayLike, target_pos: ArrayLike, target_vel: ArrayLike,
              bounds: Mapping[str, Any] | None = None) -> Solution:
        """As :meth:`chase.ocp.minmax.evader.EvaderMaximiser.solve`; ``cost`` the UAV's exact best response at ``a``."""
        p = self.stage.parameters(uav_pos, uav_vel, target_pos, target_vel, bounds)
        raw = self.solver.solve(p)
        return self.stage.solution(raw.u, raw.extra["w"], p, np.asarray(target_pos).size,
                                   violation=raw.extra["violation"], success=raw.success, status=raw.status,
                                   iterations=raw.iterations, solve_time=raw.solve_time,
                                   source=raw.extra["source"], n_feasible=raw.extra["n_feasible"])


def build_tracker(params: TrackerParams | None = None, solver: str = "opti",
                  sampling: SamplingParams | None = None) -> MinMaxTracker | SamplingTracker:
    """The tracker with the chosen solver, ``"opti"`` (SQP, IPOPT as its fallback) or ``"sampling"`` (Algorithm 1)."""
    if solver not in SOLVERS:
        raise ValueError(f"solver: must be one of {', '.join(SOLVERS)}, got {solver!r}")
    return MinMaxTracker(params) if solver == "opti" else SamplingTracker(params, sampling)


def build_evader(params: EvaderParams | None = None, solver: str = "opti",
                 sampling: SamplingParams | None = None) -> EvaderMaximiser | SamplingEvader:
    """The evader with the chosen solver, ``"opti"`` (IPOPT, multi-start) or ``"sampling"`` (Algorithm 1)."""
    if solver not in SOLVERS:
        raise ValueError(f"solver: must be one of {', '.join(SOLVERS)}, got {solver!r}")
    return EvaderMaximiser(params) if solver == "opti" else SamplingEvader(params, sampling)
