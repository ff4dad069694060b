"""Two-step min-max tracker of thesis chapter 3 (SPEC 3.1): ``u* = argmin_u max_e J(u, e)``.

The UAV at ``(p_a, v_a)`` picks its acceleration ``u`` for the prediction
interval ``dt``; the target, anywhere on the circle (sphere in 3D) of radius
``c = v_gmax dt`` around ``p_g`` after one step, picks the worst direction ``e``.
``target_model="kim"`` minimises the closed-form worst case (3.13)-(3.14),
``"flee"`` the thesis' wording (3.15) by an epigraph with an exchange loop
(:mod:`ocp.minmax_nlp`). Modes:

- ``"2d"``: the planar problem of section 3.2 (2-vectors in and out);
- ``"moving_frame"``: thesis section 3.4, Algorithm 2: the planar problem in
  the moving frame of (3.24)-(3.25), mapped back by (3.26) (3-vectors);
- ``"native3d"``: beyond the thesis, the target anywhere on a sphere and a 3D
  ``u`` under the full 3D envelope; the closed form holds with 3-vectors.

The Opti problem is built once; each :meth:`MinMaxTracker.solve` sets its
parameters and warm-starts from the previous solution (primal and dual).
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from models import _validate as val
from models.fixed_wing import FixedWing, FixedWingParams

from . import two_step as ts
from .backend import Backend, as_backend
from .minmax_nlp import MinMaxNLP, count, validate_settings
from .moving_frame import moving_frame
from .solution import Solution
from .stage_problem import StageProblem
from .tracker_problem import TARGET_MODELS, tracker_layout, tracker_problem, uav_constraint_rows

MODES = ("2d", "moving_frame", "native3d")
_SCREEN_PER_EDGE = 40  # boundary samples per edge or arc screened for extra starts


@dataclass(frozen=True)
class TrackerParams:
    """Settings of the min-max tracker (SPEC 3.1).

    ``dt = 2 s`` is the reference implementation's prediction interval; the
    control may be updated more often than ``dt``.
    """

    dt: float = 2.0  # s, prediction interval (fixed at build)
    v_gmax: float = 10.0  # m/s, target's assumed top speed (a solve may override it)
    target_model: str = "kim"  # "kim" (closed form) | "flee" (thesis 3.15, epigraph)
    mode: str = "2d"  # "2d" | "moving_frame" | "native3d"
    uav: FixedWingParams | None = None  # None: FixedWingParams of the mode's dimension
    n_grid: int = 16  # fixed epigraph directions (flee)
    n_dense: int = 720  # adversary search grid (circle points, or sphere points in native3d)
    exchange_tol: float = 1e-6  # relative gap max_e J - t that ends the exchange loop
    max_rounds: int = 10  # directions the exchange loop may add per solve
    eps: float = 1e-3  # m, smoothing of the norms at 2r = s
    warm_start: bool = True  # start each solve from the previous solution
    n_starts: int = 3  # extra starts from boundary samples when a non-convex limit is active (0: none)
    backend: Backend | str = "ipopt"

    def __post_init__(self) -> None:
        val.positive("dt", self.dt)
        val.positive("v_gmax", self.v_gmax)
        if self.target_model not in TARGET_MODELS:
            raise ValueError(f"target_model: must be one of {', '.join(TARGET_MODELS)}, got {self.target_model!r}")
        if self.mode not in MODES:
            raise ValueError(f"mode: must be one of {', '.join(MODES)}, got {self.mode!r}")
        dim = 2 if self.mode == "2d" else 3
        if self.uav is None:
            object.__setattr__(self, "uav", FixedWingParams(dim=dim))
        elif not isinstance(self.uav, FixedWingParams) or self.uav.dim != dim:
            raise ValueError(f"uav: must be FixedWingParams with dim={dim} for mode {self.mode!r}, got {self.uav!r}")
        validate_settings(self.n_grid, self.n_dense, self.exchange_tol, self.max_rounds, self.eps)
        count("n_starts", self.n_starts, 0)
        if not isinstance(self.warm_start, bool):
            raise ValueError(f"warm_start: must be True or False, got {self.warm_start!r}")
        object.__setattr__(self, "backend", as_backend(self.backend))

    @property
    def dim(self) -> int:
        """Length of the position and velocity vectors ``solve`` takes."""
        return 2 if self.mode == "2d" else 3


def resolve_bounds(uav: FixedWingParams, v_gmax: float, bounds: Mapping[str, Any] | None) -> dict[str, Any]:
    """The tracker's adaptive bounds: the parameters' values, overridden by ``bounds``.

    Allowed keys: ``v_min, v_max, r_min, ux, uy`` (``uz`` in 3D) and ``v_gmax``;
    ``r_min`` only where the curvature limit is on (``uav.r_min`` not ``None``).
    """
    out: dict[str, Any] = {"v_gmax": v_gmax, "v_min": uav.v_min, "v_max": uav.v_max,
                           "r_min": uav.r_min if uav.r_min is not None else 1.0, "ux": uav.ux, "uy": uav.uy}
    if uav.dim == 3:
        out["uz"] = uav.uz
    for key, value in (bounds or {}).items():
        if key not in out:
            raise ValueError(f"bounds: unknown key {key!r}, allowed {sorted(out)}")
        if key == "r_min" and uav.r_min is None:
            raise ValueError("bounds: r_min given but the curvature limit is off (uav.r_min is None)")
        out[key] = val.interval(key, value, contains_zero=True) if key in ("ux", "uy", "uz") \
            else val.positive(key, value)
    if out["v_min"] > out["v_max"]:
        raise ValueError(f"bounds: v_min ({out['v_min']:g}) must be <= v_max ({out['v_max']:g})")
    return out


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
    """

    def __init__(self, params: TrackerParams | None = None) -> None:
        self.params = params = params or TrackerParams()
        inner_uav = dataclasses.replace(params.uav, dim=2) if params.mode == "moving_frame" else params.uav
        self.problem: StageProblem = tracker_problem(inner_uav, params.dt, params.target_model, params.eps)
        self._nlp = MinMaxNLP(self.problem, params.backend, n_grid=params.n_grid, n_slots=params.max_rounds,
                              n_dense=params.n_dense, exchange_tol=params.exchange_tol)
        if params.mode == "moving_frame":
            u, p = ca.SX.sym("u", 3), ca.SX.sym("p", tracker_layout(3).size)
            rows = uav_constraint_rows(FixedWing(params.uav), tracker_layout(3), u, p, params.dt)
            self._world_constraints = ca.Function("tracker_constraints_3d", [u, p], [rows])

    def reset(self) -> None:
        """Forget the previous solution: the next solve starts cold."""
        self._nlp.reset()

    # ------------------------------------------------------------------ inputs
    def _frame(self, uav_pos: ArrayLike, uav_vel: ArrayLike, target_pos: ArrayLike,
               target_vel: ArrayLike) -> tuple[dict[str, np.ndarray], np.ndarray | None, bool]:
        """The problem's own coordinates of the state (and ``D_Rm`` in moving-frame mode)."""
        d = self.params.dim
        p_a, v_a = val.vector("uav_pos", uav_pos, d), val.vector("uav_vel", uav_vel, d)
        p_g, v_g = val.vector("target_pos", target_pos, d), val.vector("target_vel", target_vel, d)
        if self.params.mode != "moving_frame":
            return {"p_a": p_a, "v_a": v_a, "p_g": p_g}, None, False
        rot, fallback = moving_frame(v_a, v_g)
        return {"p_a": np.zeros(2), "v_a": (rot.T @ v_a)[:2], "p_g": (rot.T @ (p_g - p_a))[:2]}, rot, fallback

    def parameters(self, uav_pos: ArrayLike, uav_vel: ArrayLike, target_pos: ArrayLike, target_vel: ArrayLike,
                   bounds: Mapping[str, Any] | None = None) -> np.ndarray:
        """The parameter vector of :attr:`problem` for a state (in the moving frame where applicable)."""
        state, _, _ = self._frame(uav_pos, uav_vel, target_pos, target_vel)
        return self._pack(state, resolve_bounds(self.params.uav, self.params.v_gmax, bounds))

    def _pack(self, state: Mapping[str, np.ndarray], b: Mapping[str, Any]) -> np.ndarray:
        names = self.problem.layout.names
        return self.problem.layout.pack({**state, **{k: v for k, v in b.items() if k in names}})

    # ------------------------------------------------------------------ worst case
    def worst_case(self, u: ArrayLike, uav_pos: ArrayLike, uav_vel: ArrayLike, target_pos: ArrayLike,
                   target_vel: ArrayLike, bounds: Mapping[str, Any] | None = None) -> np.ndarray:
        """``max_e J(u, e)`` (m^2) for each row of ``u`` (world frame), vectorised.

        ``kim``: the exact closed form (no smoothing). ``flee``: a dense grid
        over ``e`` polished by Newton's method. In moving-frame mode ``u`` is
        taken into the moving frame and its out-of-plane part dropped.
        """
        u = np.atleast_2d(np.asarray(u, dtype=float))
        _, rot, _ = self._frame(uav_pos, uav_vel, target_pos, target_vel)
        if rot is not None:
            u = (u @ rot)[:, :2]
        return self._worst_case(u, self.parameters(uav_pos, uav_vel, target_pos, target_vel, bounds))

    def _worst_case(self, u: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Worst case of rows of ``u`` in the problem's coordinates."""
        if self.params.target_model == "flee":
            return self._nlp.search.worst(u, p)[0]
        f = self.problem.layout.split(p)
        r, s = ts.tracker_geometry(f["p_a"][:, None], f["v_a"][:, None], f["p_g"][:, None], u.T, self.params.dt)
        return ts.tracker_kim_worst(r, s, f["v_gmax"] * self.params.dt, 0.0, np)

    def _nonconvex_active(self, u: np.ndarray, p: np.ndarray) -> bool:
        """Whether ``u`` lies on a non-convex part of the feasible set: the lower speed band or the flight-path cone.

        The worst case is convex in ``u`` and the rest of the feasible set is a
        polytope, so a local minimum anywhere else is global; on these surfaces
        other local minima may exist and boundary-sampled starts are tried.
        """
        f = self.problem.layout.split(p)
        v_next = f["v_a"] + u * self.params.dt
        speed = float(np.hypot(v_next[0], v_next[1]))
        if speed <= f["v_min"] * (1 + 1e-6):
            return True
        sigma = self.params.uav.sigma_max
        return self.problem.nu == 3 and sigma is not None and abs(v_next[2]) >= math.tan(sigma) * speed * (1 - 1e-6)

    # ------------------------------------------------------------------ solve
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
            case ``max_e J`` (m^2). ``extra``: ``theta`` (worst target heading,
            rad; moving-frame angle in that mode), ``direction`` (3D worst unit
            direction, world frame, 3D modes), ``violation`` (largest
            constraint violation, m/s or m/s^2), ``rounds`` (exchange rounds),
            and in moving-frame mode ``frame`` (``"moving"`` or ``"horizontal"``
            fallback) and ``u_moving`` (the planar control in the moving frame).
        """
        state, rot, fallback = self._frame(uav_pos, uav_vel, target_pos, target_vel)
        b = resolve_bounds(self.params.uav, self.params.v_gmax, bounds)
        p = self._pack(state, b)
        res = self._nlp.solve(p, warm=self.params.warm_start)
        if self.params.n_starts and self._nonconvex_active(res.u, p):
            box_lb, box_ub = self.problem.bounding_box(p)
            starts = self._nlp.screen(p, self.problem.boundary(p, _SCREEN_PER_EDGE), self.params.n_starts,
                                      0.05 * float(np.linalg.norm(box_ub - box_lb)))
            again = self._nlp.solve(p, starts, warm=True)
            res = dataclasses.replace(again, iterations=res.iterations + again.iterations,
                                      solve_time=res.solve_time + again.solve_time)
        cost = res.phi if self.params.target_model == "flee" else float(self._worst_case(res.u[None], p)[0])
        extra: dict[str, Any] = {"violation": res.violation, "rounds": res.rounds}
        u = res.u
        if res.w is not None and res.w.size == 2:
            extra["theta"] = float(math.atan2(res.w[1], res.w[0]))
        if rot is not None:
            u = rot[:, :2] @ res.u
            extra.update(u_moving=res.u, frame="horizontal" if fallback else "moving",
                         direction=rot[:, :2] @ res.w)
            world = {"p_a": np.asarray(uav_pos, dtype=float), "v_a": np.asarray(uav_vel, dtype=float),
                     "p_g": np.asarray(target_pos, dtype=float), **b}
            g = np.asarray(self._world_constraints(u, tracker_layout(3).pack(world))).ravel()
            extra["violation"] = float(max(0.0, g.max()))
        elif self.params.mode == "native3d":
            extra["direction"] = res.w
        return Solution(u=u, cost=cost, success=res.success, status=res.status, iterations=res.iterations,
                        solve_time=res.solve_time, extra=extra)


def solve_minmax(uav_pos: ArrayLike, uav_vel: ArrayLike, target_pos: ArrayLike, target_vel: ArrayLike,
                 params: TrackerParams | None = None, bounds: Mapping[str, Any] | None = None) -> Solution:
    """One-shot min-max solve (builds a tracker; use :class:`MinMaxTracker` in loops).

    Without ``params``: ``TrackerParams()`` for 2-vectors, ``mode="native3d"`` for 3-vectors.
    """
    if params is None:
        params = TrackerParams(mode="2d" if np.asarray(uav_pos).size == 2 else "native3d")
    return MinMaxTracker(params).solve(uav_pos, uav_vel, target_pos, target_vel, bounds)
