"""The smart target's evasive acceleration (thesis section 3.3, eqs. 3.16-3.23): ``a* = argmax_a min_e J_g(a, e)``.

The target at ``(p_g, v_g)`` picks ``a`` to maximise the two-step distance
that the best-responding UAV, flying at its top speed ``v_amax`` in any
direction ``e`` (3.22), can achieve. ``target_model="kim"`` maximises the
closed-form minimum over ``e`` (a convex function minus a norm, so not
concave); ``"flee"`` mirrors the tracker's ``flee`` (the UAV closes straight
in at the second step) through the epigraph and exchange loop. The target's
maximum is often on the boundary and may be one of several, so each solve
runs IPOPT from the previous solution and from the best few boundary samples
(:meth:`chase.ocp.nlp.minmax_nlp.MinMaxNLP.screen`) of the one Opti built at
construction, and keeps the best. The thesis' own solver (Algorithm 1) is the
sampling reference of :mod:`chase.solvers.sampling`.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from chase.models import _validate as val
from chase.models._validate import count
from chase.models.params import GroundTargetParams
from chase.ocp.minmax import two_step as ts
from chase.ocp.minmax.evader_problem import LAYOUT, TARGET_MODELS, evader_problem
from chase.ocp.nlp.adversary import AdversarySearch
from chase.ocp.nlp.backend import Backend, as_backend
from chase.ocp.nlp.minmax_nlp import MinMaxNLP, validate_settings
from chase.ocp.nlp.solution import Solution
from chase.ocp.nlp.stage_problem import StageProblem


@dataclass(frozen=True)
class EvaderParams:
    """Settings of the evader maximiser; defaults are thesis section 3.5.4's engagement (planar part)."""

    dt: float = 2.0  # s, prediction interval (fixed at build)
    v_amax: float = 40.0  # m/s, UAV top speed assumed by the target (3.22)
    target: GroundTargetParams | None = None  # None: GroundTargetParams(dim=2, v_gmax=16.7, (3.5.4) limits)
    target_model: str = "kim"  # "kim" (closed form) | "flee"
    n_starts: int = 2  # boundary-sampled IPOPT starts per solve (besides the warm start and coasting)
    n_edge: int = 40  # boundary samples per edge or arc screened for the starts
    n_grid: int = 16  # fixed epigraph directions (flee)
    n_dense: int = 720  # adversary search grid (flee)
    exchange_tol: float = 1e-6  # relative gap of the exchange loop
    max_rounds: int = 10  # directions the exchange loop may add per start
    eps: float = 1e-3  # m, smoothing of the norms
    warm_start: bool = True  # also start from the previous solution
    backend: Backend | str = "ipopt"

    def __post_init__(self) -> None:
        val.step("dt", self.dt)
        val.positive("v_amax", self.v_amax)
        if self.target is None:
            object.__setattr__(self, "target", evader_target(self))
        elif not isinstance(self.target, GroundTargetParams):
            raise ValueError(f"target: must be GroundTargetParams, got {type(self.target).__name__}")
        if self.target_model not in TARGET_MODELS:
            raise ValueError(f"target_model: must be one of {', '.join(TARGET_MODELS)}, got {self.target_model!r}")
        count("n_starts", self.n_starts, 0)
        count("n_edge", self.n_edge, 2)
        validate_settings(self.n_grid, self.n_dense, self.exchange_tol, self.max_rounds, self.eps)
        if not isinstance(self.warm_start, bool):
            raise ValueError(f"warm_start: must be True or False, got {self.warm_start!r}")
        object.__setattr__(self, "backend", as_backend(self.backend))


def evader_target(params: EvaderParams) -> GroundTargetParams:
    """The target's limits in ``params``: its ``target``, by default (``None``) the (3.5.4) ground target.

    ``EvaderParams`` fills the default in, so this is ``params.target`` typed as set.
    """
    if params.target is not None:
        return params.target
    return GroundTargetParams(dim=2, v_gmax=16.7, ax=(-2.0, 4.0), ay=(-2.0, 2.0))


def resolve_evader_bounds(params: EvaderParams, bounds: Mapping[str, Any] | None) -> dict[str, Any]:
    """The evader's adaptive limits (``v_amax, v_gmax, ax, ay``), overridden by ``bounds``."""
    t = evader_target(params)
    out: dict[str, Any] = {"v_amax": params.v_amax, "v_gmax": t.v_gmax, "ax": t.ax, "ay": t.ay}
    for key, value in (bounds or {}).items():
        if key not in out:
            raise ValueError(f"bounds: unknown key {key!r}, allowed {sorted(out)}")
        out[key] = val.interval(key, value, contains_zero=True) if key in ("ax", "ay") else val.positive(key, value)
    return out


class EvaderStage:
    """The evader's stage problem and its map from world states and to a Solution (no solver).

    Shared by :class:`EvaderMaximiser` and the sampling reference.
    """

    def __init__(self, params: EvaderParams | None = None) -> None:
        self.params = params = params or EvaderParams()
        self.target = evader_target(params)
        self.problem: StageProblem = evader_problem(self.target, params.dt, params.target_model, params.eps)
        self.search = AdversarySearch(self.problem, params.n_dense) if params.target_model == "flee" else None

    def parameters(self, uav_pos: ArrayLike, uav_vel: ArrayLike, target_pos: ArrayLike, target_vel: ArrayLike,
                   bounds: Mapping[str, Any] | None = None) -> np.ndarray:
        """The parameter vector of :attr:`problem` (horizontal components of 3D inputs)."""
        vecs = {name: val.vector(name, v, (2, 3))[:2] for name, v in
                (("uav_pos", uav_pos), ("uav_vel", uav_vel), ("target_pos", target_pos), ("target_vel", target_vel))}
        return LAYOUT.pack({"p_a": vecs["uav_pos"], "p_g": vecs["target_pos"], "v_g": vecs["target_vel"],
                            **resolve_evader_bounds(self.params, bounds)})

    def best_response(self, a: ArrayLike, p: np.ndarray) -> np.ndarray:
        """``min_e J_g(a, e)`` (m^2) for rows of ``a`` (planar): exact closed form (kim) or polished grid (flee)."""
        a = np.atleast_2d(np.asarray(a, dtype=float))
        if self.search is not None:
            return -self.search.worst(a, p)[0]
        f = LAYOUT.split(p)
        q, w = ts.evader_geometry(f["p_a"][:, None], f["p_g"][:, None], f["v_g"][:, None], a.T, self.params.dt)
        return ts.evader_kim_best(q, w, f["v_amax"] * self.params.dt, 0.0, np)

    def solution(self, a: np.ndarray, w: np.ndarray | None, p: np.ndarray, dim: int, *, violation: float,
                 success: bool, status: str, iterations: int, solve_time: float, cost: float | None = None,
                 **extra: Any) -> Solution:
        """A Solution from a solver's planar answer ``a``; a zero vertical component when ``dim`` is 3.

        ``cost`` defaults to :meth:`best_response` at ``a``; ``extra`` gets
        ``theta_a`` (the UAV's best-response heading, rad), ``violation`` and the keywords.
        """
        a = np.asarray(a, dtype=float)
        cost = float(self.best_response(a, p)[0]) if cost is None else float(cost)
        info: dict[str, Any] = {"violation": float(violation), **extra}
        if w is not None:
            info["theta_a"] = float(math.atan2(w[1], w[0]))
        u = a if dim == 2 else np.append(a, 0.0)
        return Solution(u=u, cost=cost, success=success, status=status, iterations=iterations,
                        solve_time=solve_time, extra=info)


class EvaderMaximiser:
    """The evader's max-min problem, built once, solved many times.

    Attributes
    ----------
    problem : StageProblem
        The planar stage problem, for the sampling reference.
    stage : EvaderStage
    """

    def __init__(self, params: EvaderParams | None = None) -> None:
        self.stage = EvaderStage(params)
        self.params = params = self.stage.params
        self.problem: StageProblem = self.stage.problem
        self._nlp = MinMaxNLP(self.problem, params.backend, n_grid=params.n_grid, n_slots=params.max_rounds,
                              n_dense=params.n_dense, exchange_tol=params.exchange_tol, search=self.stage.search)

    def reset(self) -> None:
        """Forget the previous solution."""
        self._nlp.reset()

    def solve(self, uav_pos: ArrayLike, uav_vel: ArrayLike, target_pos: ArrayLike, target_vel: ArrayLike,
              bounds: Mapping[str, Any] | None = None) -> Solution:
        """The evasive acceleration for one state; never raises on solver failure.

        Parameters
        ----------
        uav_pos, uav_vel, target_pos, target_vel : array_like
            Length 2 or 3 (the horizontal components are used), m and m/s.
        bounds : mapping, optional
            Overrides of ``v_amax, v_gmax, ax, ay`` for this solve.

        Returns
        -------
        Solution
            ``u`` the target's world-frame acceleration (m/s^2; a zero vertical
            component for 3D inputs, the terrain sets the altitude), ``cost`` the
            UAV's best response ``min_e J_g`` (m^2). ``extra``: ``theta_a`` (the
            UAV's best-response heading, rad), ``violation``, ``rounds``.
        """
        p = self.stage.parameters(uav_pos, uav_vel, target_pos, target_vel, bounds)
        lb, ub = self.problem.bounding_box(p)
        starts = self._nlp.screen(p, self.problem.sample_boundary(p, self.params.n_edge), self.params.n_starts,
                                  0.05 * float(np.linalg.norm(ub - lb)))
        res = self._nlp.solve(p, [np.zeros(2), *starts], warm=self.params.warm_start)
        return self.stage.solution(res.u, res.w, p, np.asarray(target_pos).size, violation=res.violation,
                                   success=res.success, status=res.status, iterations=res.iterations,
                                   solve_time=res.solve_time,
                                   cost=-res.phi if self.params.target_model == "flee" else None,
                                   rounds=res.rounds)


def solve_evader(uav_pos: ArrayLike, uav_vel: ArrayLike, target_pos: ArrayLike, target_vel: ArrayLike,
                 params: EvaderParams | None = None, bounds: Mapping[str, Any] | None = None) -> Solution:
    """One-shot evader solve (builds an :class:`EvaderMaximiser`; use the class in loops)."""
    return EvaderMaximiser(params).solve(uav_pos, uav_vel, target_pos, target_vel, bounds)
