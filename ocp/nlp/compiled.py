"""Build once, solve many: an Opti problem compiled to one ``nlpsol`` callable.

A problem builder declares its variables, parameters, cost and constraints on a
``casadi.Opti`` once; :class:`CompiledOpti` turns that into an ``nlpsol`` built
from Opti's own NLP (``opti.x, opti.p, opti.f, opti.g``) plus small Functions
for the parameter-dependent bounds and the requested outputs. Each
:meth:`CompiledOpti.solve` is then one call of compiled objects: no symbolic
work, no Opti bookkeeping, and the solver's statistics (status, iterations,
success) read from ``nlpsol.stats()``. It never raises on solver failure.

Flat vectors ``x`` and ``lam_g`` are in Opti's own order (variables in
declaration order, constraint rows in the order they were added), so a problem
builder that shifts a plan by one stage knows where each entry lives.
"""
from __future__ import annotations

import contextlib
import io
import logging
import os
import sys
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from chase.ocp.nlp.backend import Backend, as_backend, solver_options
from chase.ocp.nlp.codegen import compiled_library, library_nlpsol

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Raw:
    """Raw result of one compiled solve.

    Attributes
    ----------
    outputs : list of numpy.ndarray
        The requested output expressions at the returned iterate, each shaped
        like its expression (2-D, CasADi convention).
    x : numpy.ndarray
        Flat primal iterate in ``opti.x`` order.
    lam_g : numpy.ndarray
        Flat constraint multipliers in ``opti.g`` order (the next dual warm start).
    cost : float
        Objective ``opti.f`` at the returned iterate.
    success : bool
        The plugin's convergence flag.
    status : str
        The plugin's return status (e.g. ``Solve_Succeeded``, ``Maximum_Iterations_Exceeded``).
    iterations : int
        Iterations of the plugin.
    solve_time : float
        Wall time of the solve in seconds.
    """

    outputs: list[np.ndarray]
    x: np.ndarray
    lam_g: np.ndarray
    cost: float
    success: bool
    status: str
    iterations: int
    solve_time: float


def _permutation(symbols: Sequence[ca.MX], stacked: ca.MX, what: str) -> np.ndarray:
    """Index map from the concatenated column-major values of ``symbols`` to ``stacked``.

    Evaluating ``stacked`` with each entry set to its own position in the
    concatenation reads the map off without any symbolic inspection.
    """
    try:
        pack = ca.Function(f"pack_{what}", list(symbols), [stacked])
    except RuntimeError as err:
        raise ValueError(f"{what}: must list every Opti {what} symbol ({err.args[0].splitlines()[0]})") from None
    offsets = np.cumsum([0] + [s.numel() for s in symbols])
    ids = [np.arange(offsets[i], offsets[i + 1], dtype=float).reshape(s.shape, order="F")
           for i, s in enumerate(symbols)]
    perm = pack.call([ca.DM(i) for i in ids])[0].full().ravel().astype(int)
    if stacked.numel() != offsets[-1]:
        raise ValueError(f"{what}: must list each Opti {what} symbol exactly once")
    return perm


def _flatten(values: Sequence[ArrayLike], symbols: Sequence[ca.MX], what: str) -> np.ndarray:
    """Concatenate values column-major, each matching its symbol's shape (scalars broadcast)."""
    if len(values) != len(symbols):
        raise ValueError(f"{what}: expected {len(symbols)} values, got {len(values)}")
    parts = []
    for i, (v, s) in enumerate(zip(values, symbols)):
        arr = np.asarray(v, dtype=float)
        if arr.size == 1:
            arr = np.full(s.shape, float(arr.reshape(())))
        elif arr.shape != s.shape and not (arr.ndim == 1 and arr.size == s.numel() and 1 in s.shape):
            raise ValueError(f"{what}[{i}]: expected shape {s.shape}, got {arr.shape}")
        parts.append(arr.reshape(s.shape, order="F").ravel(order="F"))
    return np.concatenate(parts) if parts else np.zeros(0)


@contextlib.contextmanager
def _stdout_silenced(silence: bool) -> Iterator[None]:
    """File descriptor 1 pointed at the null device for the block (when ``silence``).

    qpOASES prints its licence banner from C, past every option, on each solver it
    builds; on stdout it would corrupt ``chase solve``'s JSON and the run summaries.
    CasADi's Python module sends its C++ output through ``sys.stdout`` (so that it shows
    in notebooks), so ``sys.stdout`` is replaced for the block as well as descriptor 1.
    """
    if not silence:
        yield
        return
    if sys.stdout is not None:
        sys.stdout.flush()  # what Python buffered belongs before the block, not in the null device
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
        with contextlib.redirect_stdout(io.StringIO()):
            yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


class CompiledOpti:
    """An already-built ``casadi.Opti`` compiled once for repeated solves.

    Parameters
    ----------
    opti : casadi.Opti
        The problem, with cost and all constraints added.
    parameters : sequence of casadi.MX
        Every ``opti.parameter`` symbol, in the order :meth:`solve` takes values.
    decision : sequence of casadi.MX
        Every ``opti.variable`` symbol, in the order :meth:`pack` takes values.
    outputs : sequence of casadi.MX
        Expressions in variables and parameters to return after each solve.
    backend : Backend or str
        NLP backend (:mod:`chase.ocp.nlp.backend`).
    codegen : bool
        Evaluate the NLP from C code compiled once per machine and structure
        (:mod:`chase.ocp.nlp.codegen`); ipopt and sqpmethod only.
    cache : path, optional
        Folder of the compiled libraries; :func:`chase.ocp.nlp.codegen.cache_dir` if omitted.
    """

    def __init__(self, opti: ca.Opti, parameters: Sequence[ca.MX], decision: Sequence[ca.MX],
                 outputs: Sequence[ca.MX], backend: Backend | str = "ipopt", *, codegen: bool = False,
                 cache: str | Path | None = None) -> None:
        self.backend = as_backend(backend)
        self.codegen, self._cache = codegen, None if cache is None else Path(cache)
        self.library: Path | None = None
        self.parameters, self.decision = list(parameters), list(decision)
        x, p = opti.x, opti.p
        self._p_perm = _permutation(self.parameters, p, "parameters")
        self._x_perm = _permutation(self.decision, x, "decision")
        self._x_inv = np.argsort(self._x_perm)
        self.nx, self.ng = x.numel(), opti.ng
        self._nlp = {"x": x, "p": p, "f": opti.f, "g": opti.g}
        self._equality = equality_rows(opti) if self.backend.name == "fatrop" else None
        self._solvers: dict[bool, ca.Function] = {}
        self._bounds = ca.Function("bounds", [p], [opti.lbg, opti.ubg])
        # Bounds without a parameter in them (the usual case) are evaluated once, not per solve.
        fixed = not ca.depends_on(ca.vertcat(opti.lbg, opti.ubg), p) if p.numel() else True
        self._fixed_bounds = self._bounds(np.zeros(p.numel())) if fixed else None
        self._outputs = ca.Function("outputs", [x, p], list(outputs))
        self._x_default = np.asarray(opti.value(x, opti.initial()), dtype=float).ravel()
        self._solver(warm_start=False)

    def _solver(self, *, warm_start: bool) -> ca.Function:
        """The nlpsol for cold or warm starts, each built once on first use."""
        key = warm_start and self.backend.name in ("ipopt", "fatrop")
        if key not in self._solvers:
            name, opts = solver_options(self.backend, self._equality, warm_start=key)
            with _stdout_silenced(self.backend.name == "sqpmethod" and self.backend.qpsol == "qpoases"):
                if self.codegen:
                    self.library, _ = compiled_library(self._nlp, name, opts, self._cache)
                    self._solvers[key] = library_nlpsol(f"compiled_{name}", name, self.library, opts)
                else:
                    self._solvers[key] = ca.nlpsol(f"compiled_{name}", name, self._nlp, opts)
        return self._solvers[key]

    def pack(self, values: Sequence[ArrayLike]) -> np.ndarray:
        """Flat primal vector in ``opti.x`` order from one value per decision symbol."""
        return _flatten(values, self.decision, "decision")[self._x_perm]

    def unpack(self, x: ArrayLike) -> list[np.ndarray]:
        """Values of each decision symbol from a flat primal vector (inverse of :meth:`pack`)."""
        flat = np.asarray(x, dtype=float).ravel()[self._x_inv]
        offsets = np.cumsum([0] + [s.numel() for s in self.decision])
        return [flat[offsets[i]:offsets[i + 1]].reshape(s.shape, order="F")
                for i, s in enumerate(self.decision)]

    def solve(self, param_values: Sequence[ArrayLike], x_init: ArrayLike | None = None,
              lam_g_init: ArrayLike | None = None) -> Raw:
        """Solve once for the given parameter values, warm started if guesses are given.

        Parameters
        ----------
        param_values : sequence of array_like
            One value per parameter symbol (its shape, or a scalar to broadcast).
        x_init : array_like, optional
            Flat primal guess in ``opti.x`` order; Opti's ``set_initial`` values if omitted.
        lam_g_init : array_like, optional
            Flat dual guess in ``opti.g`` order; switches IPOPT and fatrop to
            their warm-start options (a second nlpsol, built on first use).

        Returns
        -------
        Raw
            Never raises on solver failure: ``success`` is false and the last
            iterate (or the initial guess, if the plugin threw) is returned.
        """
        p = _flatten(param_values, self.parameters, "parameters")[self._p_perm]
        x0 = self._x_default if x_init is None else np.asarray(x_init, dtype=float).ravel()
        if x0.size != self.nx:
            raise ValueError(f"x_init: expected {self.nx} entries, got {x0.size}")
        lam0 = np.zeros(self.ng) if lam_g_init is None else np.asarray(lam_g_init, dtype=float).ravel()
        if lam0.size != self.ng:
            raise ValueError(f"lam_g_init: expected {self.ng} entries, got {lam0.size}")
        lbg, ubg = self._bounds(p) if self._fixed_bounds is None else self._fixed_bounds
        solver = self._solver(warm_start=lam_g_init is not None)
        p_dm = ca.DM(p)  # converted once, for the solver and the outputs
        start = time.perf_counter()
        try:
            res = solver(x0=x0, p=p_dm, lbg=lbg, ubg=ubg, lam_g0=lam0)
            stats = solver.stats()
            x_dm = res["x"]
            x, lam_g, cost = x_dm.full().ravel(), res["lam_g"].full().ravel(), float(res["f"])
            status = stats.get("return_status", "unknown")
            if not isinstance(status, str):  # fatrop reports an integer flag
                status = str(stats.get("unified_return_status", status))
            success = bool(stats.get("success", False))
            iterations = int(stats.get("iter_count", 0))
        except RuntimeError as err:
            log.warning("%s solve raised: %s", self.backend.name, err.args[0].strip().splitlines()[-1])
            x, lam_g, cost, success, status, iterations = x0, lam0, float("nan"), False, "exception", 0
            x_dm = ca.DM(x)
        solve_time = time.perf_counter() - start
        outputs = [o.full() for o in self._outputs.call([x_dm, p_dm])]
        if not np.isfinite(cost):
            success = False
        return Raw(outputs, x, lam_g, cost, success, status, iterations, solve_time)


def equality_rows(opti: ca.Opti) -> list[bool]:
    """Which constraint rows of ``opti`` are equalities (same lower and upper bound expression)."""
    lbg, ubg = opti.lbg, opti.ubg
    return [bool(ca.is_equal(lbg[i], ubg[i], 2)) for i in range(opti.ng)]


def configure(opti: ca.Opti, backend: Backend | str, *, warm_start: bool = False) -> None:
    """Set ``opti.solver(...)`` for repeated solves with ``backend``.

    Call it after all constraints are added: fatrop's equality hint is read
    from the constraints present at this point.
    """
    b = as_backend(backend)
    equality = equality_rows(opti) if b.name == "fatrop" else None
    name, opts = solver_options(b, equality, warm_start=warm_start)
    opti.solver(name, opts)
