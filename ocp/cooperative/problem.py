"""Decentralised cooperative tracking of one target by ``N_u`` UAVs (thesis 6.3, 6.6.1).

Each UAV ``i`` solves its own stage problem, built once::

    min_u max_e  w1 J_tr(u, e) + w2 J_avd(u) + w3 J_alt(u)    (6.3), w1 + w2 + w3 = 1 (6.4)
    s.t.  the UAV envelope (FixedWing.constraints, 6.6)
          |p_n(u) - q_j| >= d_min_uav  for every teammate j
          |p_n(u) - g_1| >= d_min_target

with the normalised terms of :mod:`chase.ocp.cooperative.costs`. 3-D split: ``J_tr`` is
the planar min-max worst case (3.13)-(3.14) on the horizontal channel (the
target anywhere on a circle of radius ``c = v_gmax dt``, Euler prediction
``p_a1 = p_a + v_a dt``, ``p_a2 = p_a1 + (v_a + u dt) dt``), ``J_alt`` (6.16)
acts through ``u_z``, and ``J_avd`` on the predicted next state
``p_n = p_a + v_a dt + u dt^2/2``, ``v_n = v_a + u dt`` (exact for a held
``u``, so ``p_n`` depends on ``u``, unlike ``p_a1``). The target's next
position is predicted at constant velocity, ``g_1 = p_g + v_g dt``.

Teammates enter as parameters: their broadcast predictions ``(q_j, w_j)``
of the position and velocity at the same instant ``t + dt``, from their
previous update (each :meth:`CooperativeTracker.solve` returns its own as
``extra["broadcast_pos"]``, ``extra["broadcast_vel"]``). The separations are
hard constraints; where they cannot hold the solve reports ``success=False``
and the driver's fallbacks (or :mod:`chase.solvers.safety.filter`) take over.

The problem is a :class:`~chase.ocp.nlp.stage_problem.StageProblem` (the cooperative
cost with the adversary direction, its closed-form inner maximum, the
constraints and the tracker's bounding box and boundary sampler), solved by
:class:`~chase.ocp.nlp.minmax_nlp.MinMaxNLP`: one Opti/IPOPT problem compiled once,
warm started from the previous solution (primal and dual), and the same
description serves the sampling reference. The worst case is convex in
``u`` and the envelope is convex apart from the lower speed band; the
separations (outsides of balls) are not. When the solution lies on one of
these, it is solved again from the best feasible boundary samples whose
worst case already beats it (from the best ones at all after a failed
solve), as the min-max tracker does on the speed band.
"""
from __future__ import annotations

import dataclasses
import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from chase.models import _validate as val
from chase.models.fixed_wing import FixedWing
from chase.ocp.cooperative import costs as cc
from chase.ocp.cooperative.params import CooperativeParams, combination_weights
from chase.ocp.minmax import two_step as ts
from chase.ocp.minmax.tracker import resolve_bounds
from chase.ocp.minmax.tracker_problem import tracker_layout, tracker_problem, uav_constraint_rows
from chase.ocp.nlp.layout import Layout
from chase.ocp.nlp.minmax_nlp import MinMaxNLP
from chase.ocp.nlp.solution import Solution
from chase.ocp.nlp.stage_problem import StageProblem

# Weights must sum to one within this tolerance (6.4).
# Multi-start on the non-convex parts of the feasible set (as the min-max tracker):
# boundary samples per edge or arc screened, starts kept, and the relative activity test.
_SCREEN_PER_EDGE = 40
_N_STARTS = 3
_ACTIVE_TOL = 1e-6


def cooperative_layout(n_uav: int) -> Layout:
    """The tracker's 3-D parameter layout, then the target velocity, the teammates' broadcasts,
    ``z_d`` (m), the weights and the spread phase (rad)."""
    mates = 3 * (n_uav - 1)
    return Layout(list(tracker_layout(3).fields) + [("v_g", 3), ("mates_p", mates), ("mates_v", mates),
                                                    ("z_d", 1), ("weights", 3), ("phase", 1)])


def _terms(params: CooperativeParams, u: Any, p: Any, layout: Layout) -> dict[str, Any]:
    """Every piece of the problem as expressions in ``u`` and ``p``."""
    prm, f = params, layout.split(p)
    dt = prm.dt
    c = f["v_gmax"] * dt
    r, s = ts.tracker_geometry(f["p_a"][:2], f["v_a"][:2], f["p_g"][:2], u[:2], dt)
    p_n, v_n = cc.next_state(f["p_a"], f["v_a"], u, dt)
    g1 = f["p_g"] + f["v_g"] * dt
    mates = [(f["mates_p"][3 * j:3 * j + 3], f["mates_v"][3 * j:3 * j + 3]) for j in range(prm.n_uav - 1)]
    j_uu = sum((cc.uav_uav(p_n, v_n, q, w, prm.k_a, prm.a_ref, prm.eps) for q, w in mates), ca.DM(0))
    j_ut = cc.uav_target(p_n, g1, prm.d_min_target, prm.d_warn_target, prm.eps)
    theta_d = cc.spread_angle(prm.index, prm.n_uav, f["phase"])
    j_sp = cc.spread(p_n[:2], g1[:2], theta_d, prm.eps)
    j_alt = cc.altitude(p_n[2], v_n[2], f["z_d"], cc.norm(p_n - g1, prm.eps), prm.h_band, prm.lambda_a,
                        prm.lambda_v)
    sep_uav = [cc.norm(p_n - q, prm.eps) for q, _ in mates]
    return {"r": r, "s": s, "c": c, "scale": cc.tracking_scale(r, c, prm.eps), "p_n": p_n, "v_n": v_n,
            "j_uu": j_uu, "j_ut": j_ut, "j_spread": j_sp, "j_avd": j_uu + j_ut + prm.k_spread * j_sp,
            "j_alt": j_alt, "sep_uav": sep_uav, "sep_target": cc.norm(p_n - g1, prm.eps), "w": f["weights"]}


def cooperative_problem(params: CooperativeParams) -> StageProblem:
    """One UAV's cooperative stage problem (see the module docstring).

    ``cost(u, e, p)`` is ``J_comb`` against the planar target direction ``e``;
    ``closed_form`` its maximum over ``e``; ``constraints`` the UAV envelope
    (the tracker's rows) then the separations ``d_min - distance <= 0`` (m);
    ``box`` and ``boundary`` are the tracker's, which bound the envelope.
    """
    prm = params
    layout = cooperative_layout(prm.n_uav)
    base = tracker_problem(prm.uav, prm.dt, "kim", prm.eps)
    n_tr = base.layout.size
    u, e, p = ca.SX.sym("u", 3), ca.SX.sym("w", 2), ca.SX.sym("p", layout.size)
    t = _terms(prm, u, p, layout)
    w = t["w"]
    rest = w[1] * t["j_avd"] + w[2] * t["j_alt"]
    j_tr_e = ts.tracker_kim(t["r"], t["s"], t["c"], e) / t["scale"]
    j_tr = cc.tracking(t["r"], t["s"], t["c"], prm.eps)
    cost = ca.Function("coop_cost", [u, e, p], [w[0] * j_tr_e + rest], ["u", "w", "p"], ["J"])
    closed = ca.Function("coop_worst", [u, p], [w[0] * j_tr + rest, ts.tracker_kim_direction(t["r"], t["s"],
                                                                                              prm.eps, ca)],
                         ["u", "p"], ["J", "w"])
    lift = ca.Function("coop_lift", [u, p], [w[0] * ts.tracker_kim_base(t["r"], t["s"], t["c"]) / t["scale"] + rest,
                                             w[0] * 2 * t["c"] / t["scale"],
                                             ca.vertcat(2 * t["r"] - t["s"], prm.eps)], ["u", "p"], ["base", "k", "a"])
    rows = [uav_constraint_rows(FixedWing(prm.uav), layout, u, p, prm.dt)]
    rows += [prm.d_min_uav - d for d in t["sep_uav"]]
    rows.append(prm.d_min_target - t["sep_target"])
    g = ca.Function("coop_constraints", [u, p], [ca.vertcat(*rows)], ["u", "p"], ["g"])
    pp = ca.SX.sym("p", layout.size)
    box = ca.Function("coop_box", [pp], list(base.box(pp[:n_tr])), ["p"], ["u_lb", "u_ub"])

    def boundary(values: np.ndarray, n: int) -> np.ndarray:
        return base.sample_boundary(np.asarray(values, dtype=float).ravel()[:n_tr], n)

    return StageProblem(name=f"cooperative_{prm.index}_of_{prm.n_uav}", nu=3, nw=2, layout=layout, cost=cost,
                        outer="min", inner="max", constraints=g, box=box, closed_form=closed, lift=lift,
                        boundary=boundary)


class CooperativeReport:
    """The terms of a solution, for :class:`~chase.ocp.nlp.solution.Solution`'s ``extra`` (whichever solver found it).

    ``extra(u, p, w)`` gives ``broadcast_pos``/``broadcast_vel`` (the UAV's
    predicted ``p_n``, ``v_n`` for its teammates), the terms ``J_tr``,
    ``J_avd``, ``J_alt``, ``J_uu``, ``J_ut``, ``J_spread``, the predicted
    separations ``separation_uav`` (m, per teammate) and ``separation_target``
    (m) and, given the adversary's direction ``w``, ``theta`` (rad).
    """

    def __init__(self, params: CooperativeParams, layout: Layout) -> None:
        u, p = ca.SX.sym("u", 3), ca.SX.sym("p", layout.size)
        t = _terms(params, u, p, layout)
        seps = ca.vertcat(*t["sep_uav"]) if t["sep_uav"] else ca.DM.zeros(0, 1)
        self._report = ca.Function("coop_report", [u, p], [
            cc.tracking(t["r"], t["s"], t["c"], params.eps), t["j_avd"], t["j_alt"], t["j_uu"], t["j_ut"],
            t["j_spread"], t["p_n"], t["v_n"], seps, t["sep_target"]])

    def extra(self, u: np.ndarray, p: np.ndarray, w: np.ndarray | None) -> dict[str, Any]:
        """The ``extra`` entries of the class docstring at control ``u`` and parameters ``p``."""
        j_tr, j_avd, j_alt, j_uu, j_ut, j_sp, p_n, v_n, seps, sep_t = (
            np.asarray(x, dtype=float).ravel() for x in self._report(u, p))
        out: dict[str, Any] = {
            "broadcast_pos": p_n, "broadcast_vel": v_n, "J_tr": float(j_tr[0]), "J_avd": float(j_avd[0]),
            "J_alt": float(j_alt[0]), "J_uu": float(j_uu[0]), "J_ut": float(j_ut[0]), "J_spread": float(j_sp[0]),
            "separation_uav": seps, "separation_target": float(sep_t[0])}
        if w is not None:
            out["theta"] = float(math.atan2(w[1], w[0]))
        return out


def cooperative_parameters(params: CooperativeParams, layout: Layout, own_pos: ArrayLike, own_vel: ArrayLike,
                           target_pos: ArrayLike, target_vel: ArrayLike, teammates_pos_pred: ArrayLike,
                           teammates_vel_pred: ArrayLike | None = None, *, z_d: float | None = None,
                           weights: ArrayLike | None = None, spread_phase: float = 0.0,
                           bounds: Mapping[str, Any] | None = None) -> np.ndarray:
    """The parameter vector of :func:`cooperative_problem` (arguments as for :meth:`CooperativeTracker.solve`)."""
    prm = params
    n_mates = prm.n_uav - 1
    q = np.asarray(teammates_pos_pred, dtype=float).reshape(-1, 3) if n_mates else np.zeros((0, 3))
    if q.shape != (n_mates, 3) or not np.all(np.isfinite(q)):
        raise ValueError(f"teammates_pos_pred: must be a finite ({n_mates}, 3) array, "
                         f"got shape {np.shape(teammates_pos_pred)}")
    w = np.zeros_like(q) if teammates_vel_pred is None else np.asarray(teammates_vel_pred, dtype=float)
    if w.shape != q.shape or not np.all(np.isfinite(w)):
        raise ValueError(f"teammates_vel_pred: must be a finite ({n_mates}, 3) array, got shape {w.shape}")
    p_g = val.vector("target_pos", target_pos, 3)
    values = {"p_a": val.vector("own_pos", own_pos, 3), "v_a": val.vector("own_vel", own_vel, 3),
              "p_g": p_g, "v_g": val.vector("target_vel", target_vel, 3),
              "mates_p": q.ravel(), "mates_v": w.ravel(),
              "z_d": p_g[2] + prm.z_offset if z_d is None else val.finite("z_d", z_d),
              "weights": prm.weights if weights is None else combination_weights("weights", weights),
              "phase": val.finite("spread_phase", spread_phase)}
    b = resolve_bounds(prm.uav, prm.v_gmax, bounds)
    return layout.pack({**values, **{k: v for k, v in b.items() if k in layout.names}})


class CooperativeSolver(ABC):
    """What every solver of UAV ``params.index``'s cooperative problem offers.

    A subclass sets ``params`` (:class:`CooperativeParams`) and ``problem``
    (:func:`cooperative_problem`) and implements ``solve_parameters(p, *,
    warm_start)``; packing the state into ``p`` and :meth:`solve` are shared.
    """

    params: CooperativeParams
    problem: StageProblem

    @abstractmethod
    def solve_parameters(self, p: np.ndarray, *, warm_start: bool = True) -> Solution:
        """:meth:`solve` at a packed parameter vector ``p`` (:meth:`parameters`)."""

    def parameters(self, own_pos: ArrayLike, own_vel: ArrayLike, target_pos: ArrayLike, target_vel: ArrayLike,
                   teammates_pos_pred: ArrayLike, teammates_vel_pred: ArrayLike | None = None, *,
                   z_d: float | None = None, weights: ArrayLike | None = None, spread_phase: float = 0.0,
                   bounds: Mapping[str, Any] | None = None) -> np.ndarray:
        """The parameter vector of ``problem`` (arguments as for :meth:`solve`)."""
        return cooperative_parameters(self.params, self.problem.layout, own_pos, own_vel, target_pos, target_vel,
                                      teammates_pos_pred, teammates_vel_pred, z_d=z_d, weights=weights,
                                      spread_phase=spread_phase, bounds=bounds)

    def solve(self, own_pos: ArrayLike, own_vel: ArrayLike, target_pos: ArrayLike, target_vel: ArrayLike,
              teammates_pos_pred: ArrayLike, teammates_vel_pred: ArrayLike | None = None, *,
              z_d: float | None = None, weights: ArrayLike | None = None, spread_phase: float = 0.0,
              bounds: Mapping[str, Any] | None = None, warm_start: bool = True) -> Solution:
        """The cooperative control for one update; never raises on solver failure.

        Parameters
        ----------
        own_pos, own_vel, target_pos, target_vel : array_like
            ``(3,)``, m and m/s, East-North-Up.
        teammates_pos_pred : array_like
            ``(N_u - 1, 3)``: the teammates' broadcast positions at ``t + dt``, m.
        teammates_vel_pred : array_like, optional
            ``(N_u - 1, 3)``: their broadcast velocities (m/s); zero if omitted
            (teammates treated as fixed points).
        z_d : float, optional
            Desired altitude, m; ``target_pos[2] + z_offset`` if omitted.
        weights : array_like, optional
            ``[w1, w2, w3]`` for this solve (summing to 1); the params' if omitted.
        spread_phase : float
            Rotation of the spread goals, rad (``theta_d_i = phase + i 2 pi / N_u``).
        bounds : mapping, optional
            Overrides of ``v_min, v_max, r_min, ux, uy, uz, v_gmax`` (as the min-max tracker).
        warm_start : bool
            Start from the previous solution.

        Returns
        -------
        Solution
            ``u`` (m/s^2, world frame), ``cost`` the worst-case ``J_comb``;
            ``extra``: ``broadcast_pos``/``broadcast_vel`` (this UAV's predicted
            ``p_n``, ``v_n`` for its teammates), ``theta`` (worst target
            heading, rad), the terms ``J_tr``, ``J_avd``, ``J_alt``, ``J_uu``,
            ``J_ut``, ``J_spread``, the predicted separations
            ``separation_uav`` (m, per teammate) and ``separation_target``
            (m), and ``violation`` (largest constraint violation, m/s, m/s^2 or m).
        """
        p = self.parameters(own_pos, own_vel, target_pos, target_vel, teammates_pos_pred, teammates_vel_pred,
                            z_d=z_d, weights=weights, spread_phase=spread_phase, bounds=bounds)
        return self.solve_parameters(p, warm_start=warm_start)


class CooperativeTracker(CooperativeSolver):
    """UAV ``params.index``'s cooperative tracker, built once, solved at every update.

    Parameters
    ----------
    params : CooperativeParams

    Attributes
    ----------
    problem : StageProblem
        The stage problem (for the sampling reference).
    """

    def __init__(self, params: CooperativeParams | None = None) -> None:
        self.params = params = params or CooperativeParams()
        self.problem = cooperative_problem(params)
        self._nlp = MinMaxNLP(self.problem, params.backend)
        self._report = CooperativeReport(params, self.problem.layout)

    def reset(self) -> None:
        """Forget the previous solution: the next solve starts cold."""
        self._nlp.reset()

    def _nonconvex_active(self, u: np.ndarray, p: np.ndarray) -> bool:
        """Whether ``u`` lies on the lower speed band or on a separation constraint."""
        f = self.problem.layout.split(p)
        v_next = f["v_a"][:2] + u[:2] * self.params.dt
        if float(np.hypot(v_next[0], v_next[1])) <= f["v_min"] * (1 + _ACTIVE_TOL):
            return True
        g = np.asarray(self.problem.constraints(u, p), dtype=float).ravel()
        return bool(np.any(g[-self.params.n_uav:] >= -_ACTIVE_TOL))

    def solve_parameters(self, p: np.ndarray, *, warm_start: bool = True) -> Solution:
        """:meth:`solve` at a packed parameter vector ``p`` (:meth:`parameters`)."""
        p = np.asarray(p, dtype=float).ravel()
        res = self._nlp.solve(p, warm=warm_start)
        if not res.success or self._nonconvex_active(res.u, p):
            box_lb, box_ub = self.problem.bounding_box(p)
            # As the min-max tracker: after a successful solve, only boundary samples
            # already better than it are worth a start.
            starts = self._nlp.screen(p, self.problem.sample_boundary(p, _SCREEN_PER_EDGE), _N_STARTS,
                                      0.05 * float(np.linalg.norm(box_ub - box_lb)),
                                      below=res.phi if res.success else np.inf)
            if starts or not res.success:
                again = self._nlp.refine(p, starts)
                res = dataclasses.replace(again, iterations=res.iterations + again.iterations,
                                          solve_time=res.solve_time + again.solve_time)
        extra = {**self._report.extra(res.u, p, res.w), "violation": res.violation}
        return Solution(u=res.u, cost=res.phi, success=res.success, status=res.status, iterations=res.iterations,
                        solve_time=res.solve_time, extra=extra)
