"""The smart target's two-step max-min problem (thesis 3.16-3.23) as a :class:`StageProblem`.

Planar. Parameter vector: ``p_a, p_g, v_g`` (m, m/s), ``v_amax`` (m/s, the
UAV's top speed, at which it is assumed to fly, 3.22), then the target's
adaptive limits ``v_gmax`` (m/s), ``ax, ay`` as ``[lo, hi]`` (m/s^2). The
turn-rate limit (3.18e), if any, and ``dt`` are fixed at build. Constraints
are :meth:`chase.models.GroundTarget.constraints`: next-step speed ``<= v_gmax``,
the heading-frame box, the turn rate. The thesis' UAV speed band (3.18d) is
not a constraint on the target's control and is left out.

At rest the heading frame is undefined and the model's symbolic box would
vanish (its body components are regularised to zero); the frame is then
taken along ``+x`` below ``1 mm/s`` (the body limits see ``[1e-3, 0] m/s``), as the
model's numeric ``saturate`` does; the speed limit always sees the true velocity.
"""
from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from chase.models import kinematics as kin
from chase.models.ground_target import GroundTarget
from chase.models.params import GroundTargetParams
from chase.ocp.minmax import two_step as ts
from chase.ocp.minmax.feasible_boundary import rectangle_annulus_boundary
from chase.ocp.nlp.layout import Layout
from chase.ocp.nlp.stage_problem import StageProblem

TARGET_MODELS = ("kim", "flee")
REST_SPEED = 1e-3  # m/s, below which the heading frame is taken along +x

LAYOUT = Layout([("p_a", 2), ("p_g", 2), ("v_g", 2), ("v_amax", 1), ("v_gmax", 1), ("ax", 2), ("ay", 2)])


def _frame_velocity(v: Any) -> Any:
    """``v``, or ``[REST_SPEED, 0]`` at rest, defining the heading frame.

    ``planar_speed`` regularises by ``1e-9 m/s``, so the substitute must be far
    above that for the frame to be exactly ``+x`` (``cos = 1 - 5e-13``).
    """
    return ca.if_else(ca.norm_2(v) > REST_SPEED, v, ca.vertcat(REST_SPEED, 0))


def _constraint_rows(model: GroundTarget, a: Any, p: Any, dt: float) -> Any:
    f = LAYOUT.split(p)
    v = _frame_velocity(f["v_g"])
    bounds = {"v_gmax": f["v_gmax"], "ax": (f["ax"][0], f["ax"][1]), "ay": (f["ay"][0], f["ay"][1])}
    # Rows in m/s or m/s^2, as the tracker's (see chase.ocp.minmax.tracker_problem).
    scale = {"speed": 1 / (2 * f["v_gmax"]), "turn_rate": kin.planar_speed(v)}
    # The speed limit acts on the true next velocity, the body limits in the (regularised) heading frame.
    cons = [c for c in model.constraints(f["v_g"], a, dt, bounds) if c.name == "speed"]
    cons += [c for c in model.constraints(v, a, dt, bounds) if c.name != "speed"]
    rows = []
    for c in cons:
        k = scale.get(c.name, 1)
        rows += [k * (c.lb - c.expr), k * (c.expr - c.ub)]
    return ca.vertcat(*rows)


def _box(dt: float) -> ca.Function:
    p = ca.SX.sym("p", LAYOUT.size)
    f = LAYOUT.split(p)
    v = _frame_velocity(f["v_g"])
    s = kin.planar_speed(v)
    t, n = v / s, ca.vertcat(-v[1], v[0]) / s
    corners = ca.horzcat(*[x * t + y * n for x in (f["ax"][0], f["ax"][1]) for y in (f["ay"][0], f["ay"][1])])
    centre, radius = -f["v_g"] / dt, f["v_gmax"] / dt
    lb = ca.vertcat(*[ca.fmax(ca.mmin(corners[i, :]), centre[i] - radius) for i in range(2)])
    ub = ca.vertcat(*[ca.fmin(ca.mmax(corners[i, :]), centre[i] + radius) for i in range(2)])
    return ca.Function("evader_box", [p], [lb, ub], ["p"], ["u_lb", "u_ub"])


class _EvaderBoundary:
    """Heading-frame box edges and the arc of the speed disc (Algorithm 1, steps 4-10)."""

    def __init__(self, target: GroundTargetParams, dt: float) -> None:
        self.turn_rate_max, self.dt = target.turn_rate_max, dt

    def __call__(self, p: np.ndarray, n: int) -> np.ndarray:
        f = LAYOUT.split(np.asarray(p, dtype=float))
        v = f["v_g"] if np.hypot(*f["v_g"]) > REST_SPEED else np.array([REST_SPEED, 0.0])
        s = float(np.hypot(v[0], v[1]))
        lim = np.inf if self.turn_rate_max is None else self.turn_rate_max * s
        an = (max(f["ay"][0], -lim), min(f["ay"][1], lim))
        body = rectangle_annulus_boundary((f["ax"][0], f["ax"][1]), an, -s / self.dt,
                                          (0.0, f["v_gmax"] / self.dt), n)
        t, nrm = v / s, np.array([-v[1], v[0]]) / s
        return body[:, :1] * t + body[:, 1:] * nrm


def evader_problem(target: GroundTargetParams, dt: float, target_model: str, eps: float) -> StageProblem:
    """The evader's stage problem; ``target`` of any dimension (its planar limits are used)."""
    if target_model not in TARGET_MODELS:
        raise ValueError(f"target_model: must be 'kim' or 'flee', got {target_model!r}")
    model = GroundTarget(GroundTargetParams(dim=2, v_gmax=target.v_gmax, ax=target.ax, ay=target.ay,
                                            turn_rate_max=target.turn_rate_max))
    a, e, p = ca.SX.sym("a", 2), ca.SX.sym("w", 2), ca.SX.sym("p", LAYOUT.size)
    f = LAYOUT.split(p)
    c_a = f["v_amax"] * dt
    q, w = ts.evader_geometry(f["p_a"], f["p_g"], f["v_g"], a, dt)
    closed = lift = None
    if target_model == "kim":
        cost = ts.evader_kim(q, w, c_a, e)
        closed = ca.Function("evader_kim_best", [a, p],
                             [ts.evader_kim_best(q, w, c_a, eps, ca), ts.evader_kim_direction(q, w, eps, ca)],
                             ["u", "p"], ["J", "w"])
        lift = ca.Function("evader_kim_lift", [a, p], [ts.evader_kim_base(q, w, c_a), -2 * c_a,
                                                       ca.vertcat(2 * q + w, eps)], ["u", "p"], ["base", "k", "a"])
    else:
        cost = ts.evader_flee(q, w, c_a, e, eps, ca)
    cost_fn = ca.Function(f"evader_{target_model}", [a, e, p], [cost], ["u", "w", "p"], ["J"])
    g = ca.Function("evader_constraints", [a, p], [_constraint_rows(model, a, p, dt)], ["u", "p"], ["g"])

    def cost_batch(aa: np.ndarray, ww: np.ndarray, pp: np.ndarray) -> np.ndarray:
        x = LAYOUT.split(np.asarray(pp, dtype=float).ravel())
        col = (2,) + (1,) * (aa.ndim - 1)
        qq, wv = ts.evader_geometry(x["p_a"].reshape(col), x["p_g"].reshape(col), x["v_g"].reshape(col), aa, dt)
        cc = x["v_amax"] * dt
        return ts.evader_kim(qq, wv, cc, ww) if target_model == "kim" else ts.evader_flee(qq, wv, cc, ww, eps, np)

    return StageProblem(name=f"evader_{target_model}", nu=2, nw=2, layout=LAYOUT, cost=cost_fn, outer="max",
                        inner="min", constraints=g, box=_box(dt), closed_form=closed, lift=lift,
                        cost_batch=cost_batch, boundary=_EvaderBoundary(target, dt))
