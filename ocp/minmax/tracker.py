"""Two-step min-max tracker of thesis chapter 3 (3.12-3.15): ``u* = argmin_u max_e J(u, e)``.

The UAV at ``(p_a, v_a)`` picks its acceleration ``u`` for the prediction
interval ``dt``; the target, anywhere on the circle (sphere in 3D) of radius
``c = v_gmax dt`` around ``p_g`` after one step, picks the worst direction ``e``.
``target_model="kim"`` minimises the closed-form worst case (3.13)-(3.14),
``"flee"`` the thesis' wording (3.15) by an epigraph with an exchange loop
(:mod:`chase.ocp.nlp.minmax_nlp`). Modes:

- ``"2d"``: the planar problem of section 3.2 (2-vectors in and out);
- ``"moving_frame"``: thesis section 3.4, Algorithm 2: the planar problem in
  the moving frame of (3.24)-(3.25), mapped back by (3.26) (3-vectors);
- ``"native3d"``: beyond the thesis, the target anywhere on a sphere and a 3D
  ``u`` under the full 3D envelope; the closed form holds with 3-vectors.

The Opti problem is built once; each :meth:`MinMaxTracker.solve` sets its
parameters and warm-starts from the previous solution (primal and dual). The
default backend is CasADi's SQP with the qpOASES QP solver
(:data:`~chase.ocp.minmax.tracker_stage.TRACKER_BACKEND`); where its best answer
is not converged, IPOPT (``TrackerParams.fallback``) solves the state again,
warm from the previous solution as a chain of its own would, and the solution
says so (``extra["fallback_from"]``).
The feasible set is not convex (the lower speed band, the flight-path cone);
when the solution lies on such a surface and a boundary sample beats it,
IPOPT is re-run from the best few such samples and the best answer kept.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from chase.ocp.minmax.tracker_stage import MODES, TrackerParams, TrackerStage, resolve_bounds
from chase.ocp.nlp.minmax_nlp import MinMaxNLP
from chase.ocp.nlp.solution import FALLBACK_FROM, Solution
from chase.ocp.nlp.stage_problem import StageProblem

__all__ = ["MODES", "MinMaxTracker", "TrackerParams", "resolve_bounds", "solve_minmax"]

_SCREEN_PER_EDGE = 40  # boundary samples per edge or arc screened for extra starts


class MinMaxTracker:
    """The min-max tracker, built once, solved many times.

    Parameters
    ----------
    params : TrackerParams

    Attributes
    ----------
    problem : StageProblem
        The stage problem solved (planar for ``"2d"`` and ``"moving_frame"``),
        for the sampling reference.
    stage : TrackerStage
        Coordinates, worst case and result mapping shared with the sampling reference.
    """

    def __init__(self, params: TrackerParams | None = None) -> None:
        self.stage = TrackerStage(params)
        self.params = params = self.stage.params
        self.problem: StageProblem = self.stage.problem
        self._nlp = MinMaxNLP(self.problem, params.backend, fallback=params.fallback, n_grid=params.n_grid,
                              n_slots=params.max_rounds, n_dense=params.n_dense, exchange_tol=params.exchange_tol,
                              search=self.stage.search)

    def reset(self) -> None:
        """Forget the previous solution: the next solve starts cold."""
        self._nlp.reset()

    def worst_case(self, u: ArrayLike, uav_pos: ArrayLike, uav_vel: ArrayLike, target_pos: ArrayLike,
                   target_vel: ArrayLike, bounds: Mapping[str, Any] | None = None) -> np.ndarray:
        """``max_e J(u, e)`` (m^2) for each row of world-frame controls ``u``, vectorised.

        ``kim``: the exact closed form; ``flee``: a dense grid over ``e``
        polished by Newton's method (:meth:`TrackerStage.world_worst_case`).
        """
        return self.stage.world_worst_case(u, uav_pos, uav_vel, target_pos, target_vel, bounds)

    def solve(self, uav_pos: ArrayLike, uav_vel: ArrayLike, target_pos: ArrayLike, target_vel: ArrayLike,
              bounds: Mapping[str, Any] | None = None) -> Solution:
        """The min-max control for one state; never raises on solver failure.

        Parameters
        ----------
        uav_pos, uav_vel, target_pos, target_vel : array_like
            Length 2 (mode ``"2d"``) or 3, m and m/s, world frame (ENU).
        bounds : mapping, optional
            Overrides of ``v_min, v_max, r_min, ux, uy, uz, v_gmax`` for this solve.

        Returns
        -------
        Solution
            ``u`` the world-frame acceleration (m/s^2), ``cost`` the true worst
            case ``max_e J`` (m^2), ``extra`` as :meth:`TrackerStage.solution`
            plus ``rounds`` (exchange rounds) and, where the fallback backend
            had to solve, ``fallback_from`` (:data:`chase.ocp.nlp.solution.FALLBACK_FROM`).
        """
        st = self.stage.state(uav_pos, uav_vel, target_pos, target_vel, bounds)
        res = self._nlp.solve(st.p, warm=self.params.warm_start)
        if self.params.n_starts and self.stage.nonconvex_active(res.u, st.p):
            lb, ub = self.problem.bounding_box(st.p)
            starts = self._nlp.screen(st.p, self.problem.sample_boundary(st.p, _SCREEN_PER_EDGE), self.params.n_starts,
                                      0.05 * float(np.linalg.norm(ub - lb)), below=res.phi)
            if starts:
                again = self._nlp.refine(st.p, starts)
                res = dataclasses.replace(again, iterations=res.iterations + again.iterations,
                                          solve_time=res.solve_time + again.solve_time,
                                          fallback=res.fallback or again.fallback)
        marks = {} if res.fallback is None else {FALLBACK_FROM: res.fallback}
        return self.stage.solution(st, res.u, res.w, violation=res.violation, success=res.success,
                                   status=res.status, iterations=res.iterations, solve_time=res.solve_time,
                                   cost=res.phi if self.params.target_model == "flee" else None,
                                   rounds=res.rounds, **marks)


def solve_minmax(uav_pos: ArrayLike, uav_vel: ArrayLike, target_pos: ArrayLike, target_vel: ArrayLike,
                 params: TrackerParams | None = None, bounds: Mapping[str, Any] | None = None) -> Solution:
    """One-shot min-max solve (builds a tracker; use :class:`MinMaxTracker` in loops).

    Without ``params``: ``TrackerParams()`` for 2-vectors, ``mode="native3d"`` for 3-vectors.
    """
    if params is None:
        params = TrackerParams(mode="2d" if np.asarray(uav_pos).size == 2 else "native3d")
    return MinMaxTracker(params).solve(uav_pos, uav_vel, target_pos, target_vel, bounds)
