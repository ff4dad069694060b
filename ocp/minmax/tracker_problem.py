"""The two-step min-max tracking problem (thesis 3.12-3.15) as a :class:`StageProblem`.

Parameter vector (``d`` = 2 or 3): ``p_a, v_a, p_g`` (m, m/s), ``v_gmax``
(m/s), then every bound the adaptive layer may change: ``v_min, v_max``
(m/s), ``r_min`` (m), ``ux, uy`` (and ``uz`` in 3D) as ``[lo, hi]`` (m/s^2).
The prediction interval ``dt`` and the switched-on constraints are fixed at
build. The UAV constraints are :meth:`chase.models.FixedWing.constraints` on the
stage (speed band on ``v_a1 = v_a + u dt``, heading-frame box, curvature with
``r_eff``, turn rate, flight-path angle).

The feasible set of the planar control is, in the heading frame
``(a_t, a_n)``, a rectangle (box, curvature and turn-rate limits are all
linear in ``u`` at the given ``v_a``) intersected with the annulus of the
speed band centred at ``-v_a/dt``: its boundary is four straight edges and two
circular arcs, which :class:`_TrackerBoundary` samples for the sampling reference.
"""
from __future__ import annotations

import math
from typing import Any

import casadi as ca
import numpy as np

from chase.models import kinematics as kin
from chase.models.fixed_wing import FixedWing
from chase.models.params import FixedWingParams
from chase.ocp.minmax import two_step as ts
from chase.ocp.minmax.feasible_boundary import rectangle_annulus_boundary
from chase.ocp.nlp.layout import Layout
from chase.ocp.nlp.stage_problem import StageProblem

TARGET_MODELS = ("kim", "flee")


def tracker_layout(dim: int) -> Layout:
    """Parameter layout of the tracker in ``dim`` dimensions."""
    fields = [("p_a", dim), ("v_a", dim), ("p_g", dim), ("v_gmax", 1), ("v_min", 1), ("v_max", 1),
              ("r_min", 1), ("ux", 2), ("uy", 2)]
    return Layout(fields + ([("uz", 2)] if dim == 3 else []))


def uav_constraint_rows(model: FixedWing, layout: Layout, u: Any, p: Any, dt: float) -> Any:
    """``g(u, p) <= 0`` rows ``[lb - expr; expr - ub]`` of every switched-on UAV constraint."""
    f = layout.split(p)
    bounds = {"v_min": f["v_min"], "v_max": f["v_max"], "ux": (f["ux"][0], f["ux"][1]),
              "uy": (f["uy"][0], f["uy"][1])}
    if model.dim == 3:
        bounds["uz"] = (f["uz"][0], f["uz"][1])
    if model.params.r_min is not None:
        bounds["r_min"] = f["r_min"]
    s = kin.planar_speed(f["v_a"])
    # Rows in m/s or m/s^2, so one tolerance means the same for every constraint:
    # curvature times |v|^2 and turn rate times |v| are normal accelerations, and
    # the speed band on |v|^2 divided by 2 v_max is a speed near its upper edge.
    scale = {"curvature": s**2, "turn_rate": s, "speed_band": 1 / (2 * f["v_max"])}
    rows = []
    for c in model.constraints(f["v_a"], u, dt, bounds):
        k = scale.get(c.name, 1)
        rows += [k * (c.lb - c.expr), k * (c.expr - c.ub)]
    return ca.vertcat(*rows)


def _heading_axes(v: Any) -> tuple[Any, Any]:
    """The heading-frame unit vectors ``t = v_xy/|v_xy|`` and ``n`` to its left."""
    s = kin.planar_speed(v)
    c, sn = v[0] / s, v[1] / s
    return ca.vertcat(c, sn), ca.vertcat(-sn, c)


def _box(layout: Layout, dim: int, dt: float) -> ca.Function:
    """World-frame bounding box of the heading-frame box intersected with the speed-band disc."""
    p = ca.SX.sym("p", layout.size)
    f = layout.split(p)
    t, n = _heading_axes(f["v_a"])
    corners = ca.horzcat(*[a * t + b * n for a in (f["ux"][0], f["ux"][1]) for b in (f["uy"][0], f["uy"][1])])
    centre, radius = -f["v_a"][:2] / dt, f["v_max"] / dt
    lb = [ca.fmax(ca.mmin(corners[i, :]), centre[i] - radius) for i in range(2)]
    ub = [ca.fmin(ca.mmax(corners[i, :]), centre[i] + radius) for i in range(2)]
    if dim == 3:
        lb.append(f["uz"][0])
        ub.append(f["uz"][1])
    return ca.Function("tracker_box", [p], [ca.vertcat(*lb), ca.vertcat(*ub)], ["p"], ["u_lb", "u_ub"])


def effective_turn_radius(v: np.ndarray, r_min: float, bank_max: float, g: float) -> float:
    """``r_eff`` (m) of (3.10a)-(3.11) in Python floats, for one velocity ``v`` (m/s).

    The same IEEE operations in the same order as the model's CasADi
    ``r_eff`` (equal bit for bit), without a Function call per solve.
    """
    speed2 = 0.0
    for component in v:
        speed2 = speed2 + float(component) * float(component)
    return max(float(r_min), speed2 / (g * math.tan(bank_max)))


class _TrackerBoundary:
    """Problem-specific boundary sampler of the tracker (edges and arcs, extruded in ``u_z`` in 3D).

    The rectangle's ``a_n`` bounds fold in the curvature and turn-rate limits
    at the given bounds; the points are candidates, kept only where the exact
    constraints hold.
    """

    def __init__(self, model: FixedWing, layout: Layout, dt: float) -> None:
        self.model, self.layout, self.dt = model, layout, dt

    def __call__(self, p: np.ndarray, n: int) -> np.ndarray:
        f = self.layout.split(np.asarray(p, dtype=float))
        prm, dt = self.model.params, self.dt
        v = f["v_a"]
        s = max(float(np.hypot(v[0], v[1])), kin.SPEED_EPS)
        n_lim = math.inf
        if prm.r_min is not None:
            r_eff = f["r_min"] if prm.bank_max is None else effective_turn_radius(v, f["r_min"], prm.bank_max, prm.g)
            n_lim = s * s / r_eff
        if prm.turn_rate_max is not None:
            n_lim = min(n_lim, prm.turn_rate_max * s)
        an = (max(f["uy"][0], -n_lim), min(f["uy"][1], n_lim))
        body = rectangle_annulus_boundary((f["ux"][0], f["ux"][1]), an, -s / dt,
                                          (f["v_min"] / dt, f["v_max"] / dt), n)
        t, nrm = np.array([v[0], v[1]]) / s, np.array([-v[1], v[0]]) / s
        planar = body[:, :1] * t + body[:, 1:] * nrm
        if self.model.dim == 2:
            return planar
        return self._extrude(planar, f, n)

    def _extrude(self, planar: np.ndarray, f: dict[str, Any], n: int) -> np.ndarray:
        """3D candidates: the planar boundary at ``u_z`` levels, and the ``u_z`` faces over planar points."""
        dt, prm = self.dt, self.model.params
        levels = np.linspace(f["uz"][0], f["uz"][1], max(3, n // 10))
        faces = [f["uz"][0], f["uz"][1]]
        side = np.column_stack([np.repeat(planar, levels.size, axis=0), np.tile(levels, planar.shape[0])])
        lo, hi = planar.min(axis=0), planar.max(axis=0)
        g = np.linspace(0.0, 1.0, max(3, int(math.sqrt(n))))
        lattice = lo + (hi - lo) * np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2)
        cover = np.vstack([planar, lattice])
        z_sets = [np.full(cover.shape[0], z) for z in faces]
        if prm.sigma_max is not None:
            vxy_next = np.hypot(f["v_a"][0] + cover[:, 0] * dt, f["v_a"][1] + cover[:, 1] * dt)
            vz_lim = vxy_next * math.tan(prm.sigma_max)
            z_sets += [(vz_lim - f["v_a"][2]) / dt, (-vz_lim - f["v_a"][2]) / dt]
        top = np.vstack([np.column_stack([cover, z]) for z in z_sets])
        return np.vstack([side, top])


def tracker_problem(uav: FixedWingParams, dt: float, target_model: str, eps: float) -> StageProblem:
    """The tracker's stage problem for a UAV of dimension ``uav.dim``.

    Parameters
    ----------
    uav : FixedWingParams
        Which constraints exist, and the fixed limits (``bank_max``,
        ``turn_rate_max``, ``sigma_max``).
    dt : float
        Prediction interval, s.
    target_model : str
        ``"kim"`` (closed-form worst case) or ``"flee"`` (epigraph).
    eps : float
        Norm smoothing, m.
    """
    if target_model not in TARGET_MODELS:
        raise ValueError(f"target_model: must be 'kim' or 'flee', got {target_model!r}")
    d = uav.dim
    model = FixedWing(uav)
    layout = tracker_layout(d)
    u, e, p = ca.SX.sym("u", d), ca.SX.sym("w", d), ca.SX.sym("p", layout.size)
    f = layout.split(p)
    c = f["v_gmax"] * dt
    r, s = ts.tracker_geometry(f["p_a"], f["v_a"], f["p_g"], u, dt)
    closed = lift = None
    if target_model == "kim":
        cost = ts.tracker_kim(r, s, c, e)
        closed = ca.Function("tracker_kim_worst", [u, p],
                             [ts.tracker_kim_worst(r, s, c, eps, ca), ts.tracker_kim_direction(r, s, eps, ca)],
                             ["u", "p"], ["J", "w"])
        lift = ca.Function("tracker_kim_lift", [u, p], [ts.tracker_kim_base(r, s, c), 2 * c,
                                                        ca.vertcat(2 * r - s, eps)], ["u", "p"], ["base", "k", "a"])
    else:
        cost = ts.tracker_flee(r, s, c, e, eps, ca)
    cost_fn = ca.Function(f"tracker_{target_model}", [u, e, p], [cost], ["u", "w", "p"], ["J"])
    g = ca.Function("tracker_constraints", [u, p], [uav_constraint_rows(model, layout, u, p, dt)], ["u", "p"], ["g"])

    def cost_batch(uu: np.ndarray, ww: np.ndarray, pp: np.ndarray) -> np.ndarray:
        q = layout.split(np.asarray(pp, dtype=float).ravel())
        col = (d,) + (1,) * (uu.ndim - 1)
        rr, ss = ts.tracker_geometry(q["p_a"].reshape(col), q["v_a"].reshape(col), q["p_g"].reshape(col), uu, dt)
        cc = q["v_gmax"] * dt
        if target_model == "kim":
            return ts.tracker_kim(rr, ss, cc, ww)
        return ts.tracker_flee(rr, ss, cc, ww, eps, np)

    return StageProblem(name=f"tracker_{target_model}_{d}d", nu=d, nw=d, layout=layout, cost=cost_fn,
                        outer="min", inner="max", constraints=g, box=_box(layout, d, dt), closed_form=closed,
                        lift=lift, cost_batch=cost_batch, boundary=_TrackerBoundary(model, layout, dt))
