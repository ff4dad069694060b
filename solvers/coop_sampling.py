"""The cooperative tracker (thesis 6.3) solved by the sampling reference, on the same combined cost.

:class:`SamplingCooperative` has the interface of
:class:`chase.ocp.cooperative.problem.CooperativeTracker` (``parameters``, ``solve``,
``solve_parameters``, ``reset``) but solves
:func:`chase.ocp.cooperative.problem.cooperative_problem`, the very ``J_comb`` with its
closed-form inner maximum, the UAV envelope and the hard separations, by
:class:`chase.solvers.sampling.SamplingSolver` (thesis Algorithm 1: boundary and
interior samples, projected Armijo descent). Its ``cost`` is that closed
form at the sampled control, so the two backends' costs compare exactly.
"""
from __future__ import annotations

import numpy as np

from chase.ocp.cooperative.params import CooperativeParams
from chase.ocp.cooperative.problem import CooperativeReport, CooperativeSolver, CooperativeTracker, cooperative_problem
from chase.ocp.nlp.solution import Solution
from chase.solvers.params import SamplingParams
from chase.solvers.sampling import SOLVERS, SamplingSolver


class SamplingCooperative(CooperativeSolver):
    """UAV ``params.index``'s cooperative problem by the sampling reference; built once.

    Parameters
    ----------
    params : CooperativeParams
    sampling : SamplingParams, optional
    """

    def __init__(self, params: CooperativeParams | None = None, sampling: SamplingParams | None = None) -> None:
        self.params = params = params or CooperativeParams()
        self.problem = cooperative_problem(params)
        self.solver = SamplingSolver(self.problem, sampling)
        self._report = CooperativeReport(params, self.problem.layout)

    def reset(self) -> None:
        """Nothing to forget: every solve samples afresh."""

    def solve_parameters(self, p: np.ndarray, *, warm_start: bool = True) -> Solution:
        """Algorithm 1 at a packed parameter vector ``p``; ``extra`` as the Opti tracker's plus the sampler's.

        ``warm_start`` has no effect: every solve samples afresh.
        """
        raw = self.solver.solve(np.asarray(p, dtype=float).ravel())
        extra = {**raw.extra, **self._report.extra(raw.u, p, raw.extra["w"])}
        return raw.replace(extra=extra)


def build_cooperative(params: CooperativeParams, solver: str = "opti",
                      sampling: SamplingParams | None = None) -> CooperativeTracker | SamplingCooperative:
    """The cooperative tracker with the chosen solver, ``"opti"`` (IPOPT) or ``"sampling"`` (Algorithm 1)."""
    if solver not in SOLVERS:
        raise ValueError(f"solver: must be one of {', '.join(SOLVERS)}, got {solver!r}")
    return CooperativeTracker(params) if solver == "opti" else SamplingCooperative(params, sampling)
