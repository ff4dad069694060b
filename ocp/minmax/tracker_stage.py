"""The tracker's stage, apart from any solver: parameters, coordinates, worst case, result.

:class:`TrackerStage` turns a world state into the parameter vector of the
tracker's :class:`~chase.ocp.nlp.stage_problem.StageProblem` (rotating into the moving
frame of (3.24)-(3.25) in that mode), evaluates the true worst case of a
control, and maps a solver's planar answer back to a world-frame
:class:`~chase.ocp.nlp.solution.Solution` (3.26). The Opti tracker
(:class:`chase.ocp.minmax.tracker.MinMaxTracker`) and the sampling reference
(:func:`chase.solvers.sampling.sampling_tracker`) share it, so they answer the same
question from the same inputs.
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

from chase.models import _validate as val
from chase.models._validate import count
from chase.models.fixed_wing import FixedWing
from chase.models.params import FixedWingParams
from chase.ocp.minmax import two_step as ts
from chase.ocp.minmax.moving_frame import moving_frame
from chase.ocp.minmax.tracker_problem import TARGET_MODELS, tracker_layout, tracker_problem, uav_constraint_rows
from chase.ocp.nlp.adversary import AdversarySearch
from chase.ocp.nlp.backend import Backend, as_backend
from chase.ocp.nlp.minmax_nlp import validate_settings
from chase.ocp.nlp.solution import Solution
from chase.ocp.nlp.stage_problem import StageProblem

MODES = ("2d", "moving_frame", "native3d")

TRACKER_BACKEND = Backend("sqpmethod", "qpoases", options={"convexify_strategy": "eigen-clip", "tol_du": 1e-4,
                                                           "show_eval_warnings": False})
"""The tracker's default NLP backend: CasADi's SQP with the qpOASES active-set QP solver
(``docs/deviations.md``, "Solver backends per problem family").

About a third of IPOPT's CPU time per solve on the states of the chapter 3-5 closed loops, at
IPOPT's answers (worst cases within 5e-9 relative where both converge). The eigenvalue
clipping keeps each QP convex where the lower speed band makes the Hessian indefinite;
``tol_du`` is absolute and the worst case is in m^2 (up to 3e6), so at 1e-8 converged solves
ended rounding errors short (inf_du 1e-7 to 4e-6, "Search_Direction_Becomes_Too_Small");
1e-4 leaves the control within about 3e-6 m/s^2. qrqp instead of qpOASES stalled in up to
21 of 600 solves per loop, OSQP up to 1.6x longer. Trial steps of the line search reach
``tau = 0`` of the cone lift, where ``g`` is infinite: not an error, hence no warnings.
"""


@dataclass(frozen=True)
class TrackerParams:
    """Settings of the min-max tracker (thesis 3.2.2).

    The thesis gives no prediction interval: ``dt = 2 s`` is that of the public
    reference implementation of its 2D tracker (``docs/deviations.md``,
    "Defaults"); the control may be updated more often than ``dt``.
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
    backend: Backend | str = TRACKER_BACKEND
    fallback: Backend | str | None = "ipopt"  # solves again where backend's answer is not converged (None: none)

    def __post_init__(self) -> None:
        val.step("dt", self.dt)
        val.positive("v_gmax", self.v_gmax)
        if self.target_model not in TARGET_MODELS:
            raise ValueError(f"target_model: must be one of {', '.join(TARGET_MODELS)}, got {self.target_model!r}")
        if self.mode not in MODES:
            raise ValueError(f"mode: must be one of {', '.join(MODES)}, got {self.mode!r}")
        dim = 2 if self.mode == "2d" else 3
        if self.uav is None:
            object.__setattr__(self, "uav", tracker_uav(self))
        elif not isinstance(self.uav, FixedWingParams) or self.uav.dim != dim:
            raise ValueError(f"uav: must be FixedWingParams with dim={dim} for mode {self.mode!r}, got {self.uav!r}")
        validate_settings(self.n_grid, self.n_dense, self.exchange_tol, self.max_rounds, self.eps)
        count("n_starts", self.n_starts, 0)
        if not isinstance(self.warm_start, bool):
            raise ValueError(f"warm_start: must be True or False, got {self.warm_start!r}")
        object.__setattr__(self, "backend", as_backend(self.backend))
        if self.fallback is not None:
            object.__setattr__(self, "fallback", as_backend(self.fallback))

    @property
    def dim(self) -> int:
        """Length of the position and velocity vectors ``solve`` takes."""
        return 2 if self.mode == "2d" else 3


def tracker_uav(params: TrackerParams) -> FixedWingParams:
    """The UAV limits of ``params``: its ``uav``, by default (``None``) ``FixedWingParams`` of the mode's dimension.

    ``TrackerParams`` fills the default in, so this is ``params.uav`` typed as set.
    """
    return params.uav if params.uav is not None else FixedWingParams(dim=params.dim)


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


@dataclass(frozen=True)
class StageState:
    """One state in the problem's coordinates.

    Attributes
    ----------
    p : numpy.ndarray
        Parameter vector of the stage problem.
    rot : numpy.ndarray or None
        ``D_Rm`` in moving-frame mode.
    fallback : bool
        The moving frame fell back to the horizontal plane.
    world_p : numpy.ndarray or None
        The 3D tracker parameters of the world state (moving-frame mode), for
        the violation of the mapped control.
    """

    p: np.ndarray
    rot: np.ndarray | None = None
    fallback: bool = False
    world_p: np.ndarray | None = None


class TrackerStage:
    """The tracker's stage problem and its map from and to world coordinates."""

    def __init__(self, params: TrackerParams | None = None) -> None:
        self.params = params = params or TrackerParams()
        self.uav = uav = tracker_uav(params)
        inner_uav = dataclasses.replace(uav, dim=2) if params.mode == "moving_frame" else uav
        self.problem: StageProblem = tracker_problem(inner_uav, params.dt, params.target_model, params.eps)
        self.search = AdversarySearch(self.problem, params.n_dense) if params.target_model == "flee" else None
        if params.mode == "moving_frame":
            u, p = ca.SX.sym("u", 3), ca.SX.sym("p", tracker_layout(3).size)
            rows = uav_constraint_rows(FixedWing(uav), tracker_layout(3), u, p, params.dt)
            self._world_constraints = ca.Function("tracker_constraints_3d", [u, p], [rows])

    def state(self, uav_pos: ArrayLike, uav_vel: ArrayLike, target_pos: ArrayLike, target_vel: ArrayLike,
              bounds: Mapping[str, Any] | None = None) -> StageState:
        """Validate a world state and express it as the stage problem's parameters."""
        d = self.params.dim
        p_a, v_a = val.vector("uav_pos", uav_pos, d), val.vector("uav_vel", uav_vel, d)
        p_g, v_g = val.vector("target_pos", target_pos, d), val.vector("target_vel", target_vel, d)
        b = resolve_bounds(self.uav, self.params.v_gmax, bounds)
        own = {k: v for k, v in b.items() if k in self.problem.layout.names}
        if self.params.mode != "moving_frame":
            return StageState(self.problem.layout.pack({"p_a": p_a, "v_a": v_a, "p_g": p_g, **own}))
        rot, fallback = moving_frame(v_a, v_g)
        planar = {"p_a": np.zeros(2), "v_a": (rot.T @ v_a)[:2], "p_g": (rot.T @ (p_g - p_a))[:2]}
        world = tracker_layout(3).pack({"p_a": p_a, "v_a": v_a, "p_g": p_g, **b})
        return StageState(self.problem.layout.pack({**planar, **own}), rot, fallback, world)

    def worst_case(self, u: np.ndarray, p: np.ndarray) -> np.ndarray:
        """``max_e J`` (m^2) of rows of ``u`` in the problem's coordinates: exact (kim) or polished grid (flee)."""
        u = np.atleast_2d(np.asarray(u, dtype=float))
        if self.search is not None:
            return self.search.worst(u, p)[0]
        f = self.problem.layout.split(p)
        r, s = ts.tracker_geometry(f["p_a"][:, None], f["v_a"][:, None], f["p_g"][:, None], u.T, self.params.dt)
        return ts.tracker_kim_worst(r, s, f["v_gmax"] * self.params.dt, 0.0, np)

    def world_worst_case(self, u: ArrayLike, uav_pos: ArrayLike, uav_vel: ArrayLike, target_pos: ArrayLike,
                         target_vel: ArrayLike, bounds: Mapping[str, Any] | None = None) -> np.ndarray:
        """``max_e J(u, e)`` (m^2) for each row of world-frame controls ``u``, vectorised (for plots).

        In moving-frame mode ``u`` is taken into the moving frame and its
        out-of-plane part dropped.
        """
        st = self.state(uav_pos, uav_vel, target_pos, target_vel, bounds)
        u = np.atleast_2d(np.asarray(u, dtype=float))
        return self.worst_case(u if st.rot is None else (u @ st.rot)[:, :2], st.p)

    def nonconvex_active(self, u: np.ndarray, p: np.ndarray) -> bool:
        """Whether ``u`` lies on a non-convex part of the feasible set: the lower speed band or the flight-path cone.

        The worst case is convex in ``u`` and the rest of the feasible set is a
        polytope, so a local minimum anywhere else is global; on these surfaces
        other local minima may exist.
        """
        f = self.problem.layout.split(p)
        v_next = f["v_a"] + np.asarray(u, dtype=float) * self.params.dt
        speed = float(np.hypot(v_next[0], v_next[1]))
        if speed <= f["v_min"] * (1 + 1e-6):
            return True
        sigma = self.uav.sigma_max
        return self.problem.nu == 3 and sigma is not None and abs(v_next[2]) >= math.tan(sigma) * speed * (1 - 1e-6)

    def solution(self, st: StageState, u: np.ndarray, w: np.ndarray | None, *, violation: float, success: bool,
                 status: str, iterations: int, solve_time: float, cost: float | None = None,
                 **extra: Any) -> Solution:
        """A world-frame Solution from a solver's answer ``u`` (and the adversary's ``w``) in problem coordinates.

        ``cost`` defaults to :meth:`worst_case` at ``u``. ``extra`` gets
        ``theta`` (worst target heading, rad; moving-frame angle in that
        mode), ``direction`` (worst unit direction in world coordinates, 3D
        modes), ``violation`` (m/s or m/s^2; of the mapped 3D control in
        moving-frame mode), plus ``frame`` (``"moving"``/``"horizontal"``) and
        ``u_moving`` in moving-frame mode, plus the given keywords.
        """
        u = np.asarray(u, dtype=float)
        cost = float(self.worst_case(u, st.p)[0]) if cost is None else float(cost)
        info: dict[str, Any] = {"violation": float(violation), **extra}
        if w is not None and w.size == 2:
            info["theta"] = float(math.atan2(w[1], w[0]))
        u_world = u
        if st.rot is not None and st.world_p is not None:  # both set together, in moving-frame mode
            u_world = st.rot[:, :2] @ u
            g = np.asarray(self._world_constraints(u_world, st.world_p)).ravel()
            info.update(u_moving=u, frame="horizontal" if st.fallback else "moving",
                        violation=float(max(0.0, g.max())))
            if w is not None:
                info["direction"] = st.rot[:, :2] @ w
        elif self.params.mode == "native3d" and w is not None:
            info["direction"] = np.asarray(w, dtype=float)
        return Solution(u=u_world, cost=cost, success=success, status=status, iterations=iterations,
                        solve_time=solve_time, extra=info)
