"""The Opti/IPOPT form of a :class:`~chase.ocp.nlp.stage_problem.StageProblem`, built once.

With ``phi = sign * cost`` (so the outer player always minimises):

- a closed-form inner optimum (``problem.closed_form``): ``min_u phi*(u)``
  directly; where it is split as ``base + k |a|`` (``problem.lift``), as
  ``min_{u, tau} sign (base + k tau)`` subject to ``|a|^2 / tau <= tau``,
  ``tau >= 0`` (the second-order cone ``|a| <= tau`` through the convex
  quadratic-over-linear function, so the Lagrangian stays convex and its
  multiplier bounded at the kink ``a = 0``, where Newton steps on the smoothed
  norm overshoot and the form ``|a|^2 <= tau^2`` needs inertia corrections;
  for sqpmethod the cone row is ``|a| <= tau`` itself, :meth:`MinMaxNLP._compile`);
- otherwise the epigraph ``min_{u, t} t`` subject to
  ``phi(u, w_j) <= t`` on a fixed grid of directions ``w_j`` and on
  ``n_slots`` exchange slots ``mask_k (phi(u, W_k) - t) <= 1 - mask_k``. The
  slots are parameters, so adding a direction is setting a value, never a
  rebuild. The exchange loop solves, finds the adversary's true best reply to
  the current ``u`` (:class:`~chase.ocp.nlp.adversary.AdversarySearch`), puts it in the
  next slot (once all are used, in the one with the smallest multiplier) and
  re-solves warm, until ``max_w phi(u, w) - t <= tol max(1, |t|)``, for at
  most ``n_slots`` added directions. A warm solve starts with the previous
  solve's active directions and its final worst direction in the slots.

Every solve runs from a list of starts (the previous solution, primal and
dual, and/or given guesses) and keeps the best candidate: feasible ones by
worst-case ``phi``, otherwise the least violating. The starts themselves are
candidates too, so a failed solve never returns something worse than its
guess. Nothing raises on solver failure.

When the best candidate of a call is not converged, the warm-started
solves are run again from their primal guess alone, and then, if a
``fallback`` backend is given, with the fallback (compiled on its first
use): warm from the same starts with their multipliers carried over to its
form of the cone row, and from the iterate where the failed solve stopped,
then cold from the warm-started starts. The result says when the fallback
was needed (``NLPResult.fallback``), so that the caller can count the
failure of its own backend.
"""
from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from chase.models._validate import count, positive
from chase.ocp.nlp.adversary import AdversarySearch, directions
from chase.ocp.nlp.backend import Backend, as_backend
from chase.ocp.nlp.batch_eval import BatchFunction, correctly_rounded
from chase.ocp.nlp.compiled import CompiledOpti
from chase.ocp.nlp.stage_problem import StageProblem

log = logging.getLogger(__name__)

_TAU_MIN = 1e-6
"""Smallest ``tau`` of a primal guess carried from ``|a| <= tau`` to ``|a|^2 / tau <= tau``, where the
quotient is not defined at ``tau = 0`` (the tracker's ``a`` is smoothed, ``|a| >= eps``; a lift need not be)."""


def validate_settings(n_grid: int, n_dense: int, exchange_tol: float, max_rounds: int, eps: float) -> None:
    """Validate the solver settings shared by the tracker and the evader parameters."""
    count("n_grid", n_grid, 3)
    if count("n_dense", n_dense, 8) < n_grid:
        raise ValueError(f"n_dense: must be >= n_grid ({n_grid}), got {n_dense}")
    positive("exchange_tol", exchange_tol)
    count("max_rounds", max_rounds, 1)
    positive("eps", eps)


@dataclass(frozen=True)
class NLPResult:
    """Outcome of :meth:`MinMaxNLP.solve`.

    Attributes
    ----------
    u : numpy.ndarray
        Chosen control, ``(nu,)``.
    phi : float
        Worst case ``max_w phi(u, w)`` (``phi = sign * cost``) at ``u``.
    w : numpy.ndarray or None
        The adversary's best reply at ``u`` (unit direction).
    success : bool
        Solver converged (and, for the epigraph, the exchange loop did).
    status : str
        Solver status of the chosen candidate, ``"exchange_not_converged"``, ``"start"``
        (a start, none of the solves converged) or ``"best_start"`` (a feasible start
        better than every converged solve, which then counts as success).
    iterations : int
        Solver iterations summed over every start and exchange round.
    solve_time : float
        Wall time of the whole solve, s.
    violation : float
        ``max(0, max g(u))`` at ``u``, in the constraints' own units.
    rounds : int
        Exchange rounds of the chosen candidate (1 for the closed form).
    fallback : str or None
        Set when the primary backend's best answer was not converged and the
        fallback backend was run: the primary backend and its status, e.g.
        ``"sqpmethod: Search_Direction_Becomes_Too_Small"``.
    """

    u: np.ndarray
    phi: float
    w: np.ndarray | None
    success: bool
    status: str
    iterations: int
    solve_time: float
    violation: float
    rounds: int
    fallback: str | None = None


@dataclass
class _Candidate:
    u: np.ndarray
    phi: float
    w: np.ndarray | None
    violation: float
    success: bool
    status: str
    rounds: int
    x: np.ndarray | None = None
    lam_g: np.ndarray | None = None
    slots: np.ndarray | None = None  # exchange directions of the final epigraph solve
    mask: np.ndarray | None = None
    cone: float = 1.0  # scale of lam_g's cone-lift row: 1 for |a| <= tau, 1/2 for |a|^2 / tau <= tau


class MinMaxNLP:
    """One stage problem as an Opti NLP compiled once; ``solve`` is called many times.

    Parameters
    ----------
    problem : StageProblem
    backend : Backend or str
    fallback : Backend or str, optional
        The backend that solves a call again when the best answer of ``backend`` is not converged.
    n_grid : int
        Fixed epigraph directions (ignored with a closed form).
    n_slots : int
        Exchange slots, and the most directions the loop may add per solve.
    n_dense : int
        Grid size of the adversary's global search.
    exchange_tol : float
        Relative tolerance of the exchange loop.
    feas_tol : float
        Violation below which a candidate counts as feasible.
    search : AdversarySearch, optional
        The adversary search to use (shared with the caller); built from
        ``problem`` and ``n_dense`` if the epigraph needs one and none is given.
    """

    def __init__(self, problem: StageProblem, backend: Backend | str = "ipopt", *,
                 fallback: Backend | str | None = None, n_grid: int = 16, n_slots: int = 10,
                 n_dense: int = 720, exchange_tol: float = 1e-6, feas_tol: float = 1e-6,
                 search: AdversarySearch | None = None) -> None:
        self.problem = problem
        self.exchange_tol, self.feas_tol = exchange_tol, feas_tol
        self.epigraph = problem.nw > 0 and problem.closed_form is None
        self.search = search if search is not None or not self.epigraph else AdversarySearch(problem, n_dense)
        # With correctly rounded operations only, numpy gives CasADi's values bit for bit
        # and is faster from Python, on one point (no DM conversions) as on hundreds.
        closed_form = problem.closed_form
        exact = closed_form if closed_form is not None and correctly_rounded(closed_form) else None
        self._closed_batch = BatchFunction(exact) if exact is not None else None
        # Screening only ranks boundary samples for multi-start points, so numpy may stand in
        # where its transcendental functions differ from libm's in the last bit (ch6's sin, cos).
        self._screen_batch = self._closed_batch
        if self._screen_batch is None and closed_form is not None:
            try:
                self._screen_batch = BatchFunction(closed_form)
            except ValueError:  # an operation without a numpy form: CasADi ranks them
                pass
        self._point: BatchFunction | None = None
        if exact is not None and correctly_rounded(problem.constraints):
            us, ps = ca.SX.sym("u", problem.nu), ca.SX.sym("p", problem.layout.size)
            self._point = BatchFunction(ca.Function("point", [us, ps], [*exact(us, ps), problem.constraints(us, ps)]))
        self.n_slots, self._n_grid = (n_slots if self.epigraph else 0), n_grid
        if problem.lift is not None:
            us, ps = ca.SX.sym("u", problem.nu), ca.SX.sym("p", problem.layout.size)
            self._tau = ca.Function("lift_norm", [us, ps], [ca.norm_2(problem.lift(us, ps)[2])])
        self._cone_row, self._cone_scale = -1, dict[int, float]()  # row of the lift's cone; by id(CompiledOpti)
        self.compiled = self._compile(as_backend(backend))
        self.fallback = None if fallback is None else as_backend(fallback)
        self._fallback_compiled: CompiledOpti | None = None
        self._previous: _Candidate | None = None
        self._last: tuple[np.ndarray, _Candidate] | None = None  # p and result of the last solve

    def _compile(self, backend: Backend) -> CompiledOpti:
        """The Opti problem in the form ``backend`` solves best, compiled for it.

        The cone of the lift is ``|a|^2 / tau <= tau`` for IPOPT (module docstring) and
        ``|a| <= tau`` for sqpmethod: on the states of the chapter 3-5 closed loops the
        quadratic-over-linear row, whose violation grows like ``1/tau`` at a warm start
        next to the kink, stalled the SQP's line search in up to 45 of 600 solves and
        the norm row in at most 1 (with qpOASES), while IPOPT failed 1-6 times per loop
        on the norm row and never on the other. Both have the same variables and rows.
        """
        problem, sign = self.problem, self.problem.sign
        opti = ca.Opti()
        u = opti.variable(problem.nu)
        p = opti.parameter(problem.layout.size)
        opti.subject_to(problem.constraints(u, p) <= 0)
        if self.epigraph:
            t = opti.variable()
            grid = directions(problem.nw, self._n_grid).T
            opti.subject_to(sign * problem.cost(ca.repmat(u, 1, self._n_grid), grid, p).T <= t)
            slots, mask = opti.parameter(problem.nw, self.n_slots), opti.parameter(self.n_slots)
            phi_slots = sign * problem.cost(ca.repmat(u, 1, self.n_slots), slots, p).T
            opti.subject_to(mask * (phi_slots - t) <= 1 - mask)
            opti.minimize(t)
            self._slot_rows = slice(opti.ng - self.n_slots, opti.ng)
            return CompiledOpti(opti, [p, slots, mask], [u, t], [u, t], backend)
        if problem.lift is not None:
            tau = opti.variable()
            base, k, a = problem.lift(u, p)
            self._cone_row = opti.ng
            if backend.name == "sqpmethod":
                opti.subject_to(ca.norm_2(a) - tau <= 0)
            else:
                opti.subject_to(ca.sumsqr(a) / tau - tau <= 0)
            opti.subject_to(-tau <= 0)
            opti.minimize(sign * (base + k * tau))
            compiled = CompiledOpti(opti, [p], [u, tau], [u], backend)
            # Where the cone is active (|a| = tau) the gradient of |a|^2 / tau - tau is twice that of
            # |a| - tau, so its multiplier is half: the scale that carries duals from one form to the other.
            self._cone_scale[id(compiled)] = 1.0 if backend.name == "sqpmethod" else 0.5
            return compiled
        if problem.closed_form is not None:
            phi = sign * problem.closed_form(u, p)[0]
        else:
            phi = sign * problem.cost(u, ca.DM.zeros(0, 1), p)
        opti.minimize(phi)
        return CompiledOpti(opti, [p], [u], [u], backend)

    def fallback_compiled(self) -> CompiledOpti:
        """The problem compiled for the fallback backend, on first use (most loops never need it)."""
        if self.fallback is None:
            raise RuntimeError(f"{self.problem.name}: no fallback backend")
        if self._fallback_compiled is None:
            self._fallback_compiled = self._compile(self.fallback)
        return self._fallback_compiled

    def reset(self) -> None:
        """Forget the previous solution (the next solve is cold)."""
        self._previous = None
        self._last = None

    # ------------------------------------------------------------------ evaluation
    def worst_case(self, u: np.ndarray, p: np.ndarray, *,
                   polish: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
        """``max_w phi(u, w)`` for rows of ``u`` and the adversary's replies (``None`` without adversary).

        ``polish=False`` skips the Newton polish of the adversary search (screening only).
        """
        u = np.atleast_2d(np.asarray(u, dtype=float))
        pr = self.problem
        if pr.nw == 0:
            return pr.sign * np.asarray(pr.cost(u.T, ca.DM.zeros(0, u.shape[0]), p)).ravel(), None
        if pr.closed_form is None:
            if self.search is None:  # __init__ builds one for the epigraph, which such an adversary makes
                raise RuntimeError(f"{pr.name}: an adversary without a closed form needs an adversary search")
            return self.search.worst(u, p, polish=polish)
        if self._closed_batch is not None:
            value, w = self._closed_batch(u.T, p)
        else:
            value, w = map(np.asarray, pr.closed_form.call([ca.DM(u.T), ca.DM(p)]))
        return pr.sign * np.asarray(value).ravel(), np.asarray(w).T

    def screen(self, p: np.ndarray, u: np.ndarray, k: int, min_separation: float,
               below: float = np.inf) -> list[np.ndarray]:
        """The ``k`` best feasible rows of ``u`` by worst case, pairwise at least ``min_separation`` apart.

        Used to pick multi-start points from boundary samples of a non-convex
        problem; only rows whose (unpolished) worst case is below ``below`` count.
        """
        u = np.atleast_2d(np.asarray(u, dtype=float))
        u = u[self.problem.violation(u, p) <= self.feas_tol]
        if not u.shape[0]:
            return []
        if self._screen_batch is not None:
            phi = self.problem.sign * self._screen_batch(u.T, p)[0].ravel()
        else:
            phi, _ = self.worst_case(u, p, polish=False)
        chosen: list[np.ndarray] = []
        for i in np.argsort(phi):
            if phi[i] >= below:
                break
            if all(np.linalg.norm(u[i] - c) >= min_separation for c in chosen):
                chosen.append(u[i])
                if len(chosen) == k:
                    break
        return chosen

    def _evaluate(self, u: np.ndarray, p: np.ndarray, success: bool, status: str, rounds: int,
                  x: np.ndarray | None = None, lam_g: np.ndarray | None = None) -> _Candidate:
        if self._point is not None:
            value, w_col, g = self._point(u, p)
            viol = float(np.maximum(g.max(), 0.0)) if g.size else 0.0
            return _Candidate(u, float(self.problem.sign * value[0, 0]), w_col[:, 0], viol, success, status, rounds,
                              x, lam_g)
        phi, w = self.worst_case(u, p)
        viol = float(self.problem.violation(u, p)[0])
        return _Candidate(u, float(phi[0]), None if w is None else w[0], viol, success, status, rounds, x, lam_g)

    # ------------------------------------------------------------------ solving
    def solve(self, p: np.ndarray, starts: Sequence[np.ndarray] = (), *, warm: bool = True) -> NLPResult:
        """Solve from the previous solution (if ``warm``) and from each start; keep the best.

        Parameters
        ----------
        p : numpy.ndarray
            Parameter vector in ``problem.layout``.
        starts : sequence of numpy.ndarray
            Extra primal guesses for ``u`` (cold starts).
        warm : bool
            Use the previous solution, primal and dual, as a start.
        """
        clock = time.perf_counter()
        p = np.asarray(p, dtype=float)
        guesses: list[tuple[np.ndarray, _Candidate | None]] = []
        if warm and self._previous is not None:
            guesses.append((self._previous.u, self._previous))
        guesses += [(np.asarray(s, dtype=float).ravel(), None) for s in starts]
        if not guesses:
            guesses.append((np.zeros(self.problem.nu), None))
        return self._solve(p, guesses, [], clock)

    def refine(self, p: np.ndarray, starts: Sequence[np.ndarray]) -> NLPResult:
        """Solve from each start at the ``p`` of the last :meth:`solve` and keep the best, the last result included.

        The multi-start step of a non-convex problem. A converged last result
        is a candidate as it stands, not solved again; a failed one is retried
        warm as well. Without an epigraph the starts take the last result's
        multipliers as their dual guess: the active set on the far side of a
        non-convex constraint is mostly the same, and on ch6-coop-single that
        takes 14 % fewer IPOPT iterations than cold starts.
        """
        clock = time.perf_counter()
        p = np.asarray(p, dtype=float)
        if self._last is None or not np.array_equal(self._last[0], p):
            raise ValueError("refine: p must be the parameter vector of the last solve")
        last = self._last[1]
        guesses: list[tuple[np.ndarray, _Candidate | None]] = []
        if not last.success and self._previous is not None:
            guesses.append((self._previous.u, self._previous))
        guesses += [(np.asarray(s, dtype=float).ravel(), None) for s in starts]
        return self._solve(p, guesses, [last], clock, dual=last)

    def _without_multipliers(self, p: np.ndarray, starts: list[tuple[_Candidate, _Candidate | None]],
                             dual: _Candidate | None, candidates: list[_Candidate],
                             solver: CompiledOpti | None = None) -> int:
        """Solve again from every start that was warm-started with multipliers, now without them (cold duals);
        the results join ``candidates``. Returns the iterations spent."""
        iterations = 0
        for start, prev in starts:
            if prev is not None or dual is not None:
                found, its = self._run(p, start, None, None, solver)
                candidates.append(found)
                iterations += its
        return iterations

    def _solve(self, p: np.ndarray, guesses: list[tuple[np.ndarray, _Candidate | None]],
               candidates: list[_Candidate], clock: float, dual: _Candidate | None = None) -> NLPResult:
        iterations, primary = 0, None
        starts = []
        for u0, prev in guesses:
            start = self._evaluate(u0, p, False, "start", 0)
            candidates.append(start)
            starts.append((start, prev))
            found, its = self._run(p, start, prev, dual)
            candidates.append(found)
            iterations += its
        best = self._pick(candidates)
        if not self._answered(best, candidates):
            # A dual warm start can stall an SQP where the previous solution sits at a kink of the
            # cone lift (ch3-straight's head-on pass: Search_Direction_Becomes_Too_Small at u = 0);
            # the same primal guess without its multipliers converges.
            iterations += self._without_multipliers(p, starts, dual, candidates)
            best = self._pick(candidates)
        if not self._answered(best, candidates) and self.fallback is not None:
            failed = best
            status = failed.status if failed.x is not None else next(
                (c.status for c in candidates if c.x is not None), "no solve")
            primary = f"{self.compiled.backend.name}: {status}"
            log.debug("%s: %s failed, solving with %s", self.problem.name, primary, self.fallback.name)
            solver = self.fallback_compiled()
            # Warm first, as a chain of the fallback's own would start: each start with the previous
            # solution's primal and dual (carried over to the fallback's form of the cone row), and
            # the primal-dual iterate where the failed solve stopped; then cold from the warm ones.
            warm = list(starts)
            if failed.x is not None and not failed.success:
                warm.append((failed, failed))
            for start, prev in warm:
                found, its = self._run(p, start, prev, dual, solver)
                candidates.append(found)
                iterations += its
            best = self._pick(candidates)
            if not self._answered(best, candidates):
                iterations += self._without_multipliers(p, starts, dual, candidates, solver)
                best = self._pick(candidates)
        if best.x is not None:
            self._previous = best
        elif best.violation <= self.feas_tol and any(c.success for c in candidates):
            # A feasible start beat every converged solve: IPOPT stopped at a worse
            # stationary point (non-concave evader, flat plateaus of flee's max(0, .)).
            best.success, best.status = True, "best_start"
        self._last = (p.copy(), best)
        return NLPResult(best.u, best.phi, best.w, best.success, best.status, iterations,
                         time.perf_counter() - clock, best.violation, best.rounds, primary)

    def _answered(self, best: _Candidate, candidates: list[_Candidate]) -> bool:
        """Whether ``best``, :meth:`_pick` of ``candidates``, counts as a success: a converged solve or a best start."""
        if best.success:
            return True
        return best.x is None and best.violation <= self.feas_tol and any(c.success for c in candidates)

    def _pick(self, candidates: list[_Candidate]) -> _Candidate:
        """The best feasible candidate, a solved one unless a start is better beyond the solver's accuracy.

        Without a feasible candidate, the least violating.
        """
        feasible = [c for c in candidates if c.violation <= self.feas_tol and np.isfinite(c.phi)]
        if not feasible:
            return min(candidates, key=lambda c: (c.violation, not c.success))
        best = min(feasible, key=lambda c: c.phi)
        solved = [c for c in feasible if c.x is not None]
        if solved:
            # A start can beat every solve only by the solver's accuracy: the exchange
            # tolerance of the epigraph, IPOPT's tolerance otherwise.
            # Within that accuracy a converged solve beats an unconverged one that ended a rounding
            # error lower (ch5-climb: an SQP restarted at its own optimum, 1e-12 relative below it).
            tie = (self.exchange_tol if self.epigraph else 1e-8) * max(1.0, abs(best.phi))
            converged = [c for c in solved if c.success]
            if converged:
                best_converged = min(converged, key=lambda c: c.phi)
                if best_converged.phi <= best.phi + tie:
                    return best_converged
            best_solved = min(solved, key=lambda c: (c.phi, not c.success))
            if best_solved.phi <= best.phi + tie:
                return best_solved
        return best

    def _dual(self, source: _Candidate | None, solver: CompiledOpti) -> np.ndarray | None:
        """The multipliers of ``source`` as a dual guess for ``solver`` (its form of the cone row)."""
        if source is None or source.lam_g is None or self._cone_row < 0:
            return None if source is None else source.lam_g
        scale = self._cone_scale[id(solver)]
        if scale == source.cone:
            return source.lam_g
        lam = source.lam_g.copy()
        lam[self._cone_row] *= scale / source.cone
        return lam

    def _run(self, p: np.ndarray, start: _Candidate, prev: _Candidate | None, dual: _Candidate | None = None,
             compiled: CompiledOpti | None = None) -> tuple[_Candidate, int]:
        """One start: a single solve (closed form) or the exchange loop (epigraph).

        ``dual``: the candidate whose multipliers start a solve without ``prev`` (ignored by the
        epigraph); ``compiled``: the solver, by default the primary backend's.
        """
        solver = self.compiled if compiled is None else compiled
        lam = self._dual(dual if prev is None else prev, solver)
        x0: np.ndarray | None
        if not self.epigraph:
            if (prev is not None and prev.x is not None and self.problem.lift is not None
                    and prev.cone != self._cone_scale[id(solver)]):
                # From the other form of the cone row: tau on the cone or outside it (feasible for
                # both forms, which a solution within its tolerance need not be) and positive.
                u0, tau0 = solver.unpack(prev.x)
                x0 = solver.pack([u0, max(float(tau0.item()), float(self._tau(u0.ravel(), p)), _TAU_MIN)])
            elif prev is not None:
                x0 = prev.x
            elif self.problem.lift is not None:
                x0 = solver.pack([start.u, float(self._tau(start.u, p)) + 1.0])
            else:
                x0 = solver.pack([start.u])
            raw = solver.solve([p], x0, lam)
            u = raw.outputs[0].ravel()
            found = self._evaluate(u, p, raw.success, raw.status, 1, raw.x, raw.lam_g)
            found.cone = self._cone_scale.get(id(solver), 1.0)
            return found, raw.iterations
        slots, mask, lam, k = self._seed(prev)
        x0 = solver.pack([start.u, start.phi]) if prev is None else prev.x
        iterations = rounds = 0
        while True:
            raw = solver.solve([p, slots, mask], x0, lam)
            iterations += raw.iterations
            rounds += 1
            u, t = raw.outputs[0].ravel(), raw.outputs[1].item()
            found = self._evaluate(u, p, raw.success, raw.status, rounds, raw.x, raw.lam_g)
            found.slots, found.mask = slots.copy(), mask.copy()
            gap = found.phi - t
            if not raw.success or gap <= self.exchange_tol * max(1.0, abs(t)):
                return found, iterations
            if rounds > self.n_slots:
                log.debug("%s: exchange stopped with gap %.3g after %d rounds", self.problem.name, gap, rounds)
                found.success, found.status = False, "exchange_not_converged"
                return found, iterations
            # The next free slot, else the one whose constraint matters least now.
            j = k if k < self.n_slots else int(np.argmin(np.abs(raw.lam_g[self._slot_rows])))
            slots[:, j], mask[j] = found.w, 1.0
            k = min(k + 1, self.n_slots)
            x0, lam = raw.x, raw.lam_g.copy()
            lam[self._slot_rows.start + j] = 0.0

    def _seed(self, prev: _Candidate | None) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, int]:
        """Exchange slots, dual guess and slots used for a solve warm-started from ``prev``.

        The previous solve's active exchange directions (nonzero multipliers;
        at most half the slots, largest multipliers first) keep their
        multipliers, and its final worst direction is added: in a receding
        horizon the worst cases move little, so few new rounds are needed.
        """
        slots, mask = np.zeros((self.problem.nw, self.n_slots)), np.zeros(self.n_slots)
        if prev is None or prev.lam_g is None:  # a previous solution always has multipliers
            return slots, mask, None, 0
        lam = prev.lam_g.copy()
        old = lam[self._slot_rows].copy()
        lam[self._slot_rows] = 0.0
        k = 0
        if prev.slots is not None and prev.mask is not None:  # set together by the exchange loop
            active = (prev.mask > 0) & (np.abs(old) > 1e-8 * max(1.0, float(np.max(np.abs(lam)))))
            for j in sorted(np.flatnonzero(active), key=lambda i: -abs(old[i]))[: self.n_slots // 2]:
                slots[:, k], mask[k] = prev.slots[:, j], 1.0
                lam[self._slot_rows.start + k] = old[j]
                k += 1
        if prev.w is not None:
            slots[:, k], mask[k] = prev.w, 1.0
            k += 1
        return slots, mask, lam, k
