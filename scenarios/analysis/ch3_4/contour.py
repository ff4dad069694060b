"""Both players' costs over the control plane, with the constraint boundaries and both optima (thesis Fig. 3.6).

For one engagement state the UAV's worst-case cost ``max_theta J(u, theta)``
(3.13)-(3.15) is drawn as filled contours over its acceleration ``u`` and the
target's guaranteed cost ``min_theta_a J_g(a, theta_a)`` (3.19)-(3.23) as line
contours over its acceleration ``a``; both are world-frame accelerations in
m/s^2, so the two control planes share one set of axes, as in the thesis.
Every switched-on limit of each player is drawn at its bounds (speed band,
heading-frame box, curvature, turn rate; Fig. 3.3), the feasible sets are
outlined and the optima of both problems are marked. The planar problems are
used; for 3D states, their horizontal components.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from numpy.typing import ArrayLike

from chase.models.constraint import Constraint
from chase.models.fixed_wing import FixedWing
from chase.models.ground_target import GroundTarget
from chase.models.params import GroundTargetParams
from chase.ocp.minmax.evader import EvaderParams
from chase.ocp.minmax.tracker import TrackerParams
from chase.ocp.minmax.tracker_stage import tracker_uav
from chase.ocp.nlp.solution import Solution
from chase.solvers.sampling import build_evader, build_tracker

DPI = 150
UAV_COLOUR, TARGET_COLOUR = "#1f4e9c", "#c0392b"
_STYLES = {"speed_band": "-", "speed": "-", "accel_x": "--", "accel_y": "-.", "curvature": ":", "turn_rate": ":"}
_NAMES = {"speed_band": "speed band", "speed": "speed limit", "accel_x": "tangential box", "accel_y": "normal box",
          "curvature": "curvature (r_eff)", "turn_rate": "turn rate"}


@dataclasses.dataclass(frozen=True)
class ContourResult:
    """The figure and both players' solutions it marks."""

    figure: Figure
    uav: Solution
    target: Solution


def _planar(v: ArrayLike) -> np.ndarray:
    return np.asarray(v, dtype=float).ravel()[:2]


def _constraint_fields(constraints: Callable[[ca.SX], list[Constraint]],
                       grid: np.ndarray) -> list[tuple[str, np.ndarray, float, float]]:
    """Each constraint of ``constraints(u)`` evaluated on the grid ``(n, 2)``, with its bounds."""
    u = ca.SX.sym("u", 2)
    out = []
    for c in constraints(u):
        f = ca.Function("c", [u], [c.expr]).map(grid.shape[0])
        values = np.asarray(f(grid.T), dtype=float).ravel()
        out.append((c.name, values, float(c.lb), float(c.ub)))
    return out


def _draw_limits(ax: Any, X: np.ndarray, Y: np.ndarray, fields: list, colour: str) -> None:
    """Every bound of every constraint as a thin line; the feasible set outlined and tinted.

    The outline is the zero level of ``max_c max(lb_c - g_c, g_c - ub_c)``,
    continuous in ``u``, so it follows the true boundary between grid points.
    """
    excess: np.ndarray = np.full(X.size, -np.inf)
    for name, values, lb, ub in fields:
        excess = np.maximum(excess, np.maximum(lb - values, values - ub))
        levels = sorted({b for b in (lb, ub) if np.isfinite(b) and values.min() < b < values.max()})
        if levels:
            ax.contour(X, Y, values.reshape(X.shape), levels=levels, colors=colour, linewidths=0.8,
                       linestyles=_STYLES.get(name, "-"), alpha=0.8)
    excess = excess.reshape(X.shape)
    if excess.min() < 0 < excess.max():
        ax.contour(X, Y, excess, levels=[0.0], colors=colour, linewidths=2.2)
        ax.contourf(X, Y, excess, levels=[excess.min(), 0.0], colors=[colour], alpha=0.08)


def plot_cost_contours(uav_pos: ArrayLike, uav_vel: ArrayLike, target_pos: ArrayLike, target_vel: ArrayLike,
                       tracker: TrackerParams, evader: EvaderParams, *, solver: str = "opti",
                       path: str | Path | None = None, n_grid: int = 241, title: str | None = None) -> ContourResult:
    """Fig. 3.6 for one state: both costs, both feasible sets, both optima.

    Parameters
    ----------
    uav_pos, uav_vel, target_pos, target_vel : array_like
        The engagement, m and m/s (2 or 3 entries; the horizontal part is used).
    tracker : TrackerParams
        The UAV's problem (its ``uav`` limits, ``dt``, ``v_gmax``, target model);
        the planar form is drawn whatever its mode.
    evader : EvaderParams
        The target's problem (its limits, ``dt``, the UAV's ``v_amax``).
    solver : str
        ``"opti"`` or ``"sampling``: which solver finds the marked optima.
    path : str or Path, optional
        Where to save the PNG.
    n_grid : int
        Grid points per axis.

    Returns
    -------
    ContourResult
        The figure and the two solutions (``uav.u`` the UAV's min-max control,
        ``target.u`` the target's max-min acceleration).
    """
    p_a, v_a, p_g, v_g = (_planar(x) for x in (uav_pos, uav_vel, target_pos, target_vel))
    planar = dataclasses.replace(tracker, mode="2d", uav=dataclasses.replace(tracker_uav(tracker), dim=2))
    uav_solver, target_solver = build_tracker(planar, solver), build_evader(evader, solver)
    uav_sol = uav_solver.solve(p_a, v_a, p_g, v_g)
    target_sol = target_solver.solve(p_a, v_a, p_g, v_g)
    st = uav_solver.stage.state(p_a, v_a, p_g, v_g)
    q = target_solver.stage.parameters(p_a, v_a, p_g, v_g)

    lows, highs = zip(uav_solver.problem.bounding_box(st.p), target_solver.problem.bounding_box(q))
    lo, hi = np.minimum(*lows), np.maximum(*highs)
    pad = 0.15 * (hi - lo).max()
    lo, hi = lo - pad, hi + pad
    X, Y = np.meshgrid(np.linspace(lo[0], hi[0], n_grid), np.linspace(lo[1], hi[1], n_grid))
    grid = np.column_stack([X.ravel(), Y.ravel()])
    J_uav = uav_solver.stage.worst_case(grid, st.p).reshape(X.shape)
    J_target = target_solver.stage.best_response(grid, q).reshape(X.shape)

    uav_model = FixedWing(uav_solver.stage.uav)
    t = target_solver.stage.target
    target_model = GroundTarget(GroundTargetParams(dim=2, v_gmax=t.v_gmax, ax=t.ax, ay=t.ay,
                                                   turn_rate_max=t.turn_rate_max))
    uav_fields = _constraint_fields(lambda u: uav_model.constraints(ca.DM(v_a), u, planar.dt), grid)
    target_v = v_g if np.hypot(*v_g) > 1e-6 else np.array([1e-6, 0.0])
    target_fields = _constraint_fields(lambda u: target_model.constraints(ca.DM(target_v), u, evader.dt), grid)

    fig = Figure(figsize=(8.6, 7.0), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    filled = ax.contourf(X, Y, np.sqrt(J_uav), levels=24, cmap="Blues_r", alpha=0.85)
    lines = ax.contour(X, Y, np.sqrt(J_target), levels=14, cmap="Reds", linewidths=1.0)
    ax.clabel(lines, fontsize=7, fmt="%.0f")
    fig.colorbar(filled, ax=ax, shrink=0.8, pad=0.01, label=r"UAV worst case $\sqrt{\max_\theta J}$ [m]")
    fig.colorbar(lines, ax=ax, shrink=0.8, pad=0.01, label=r"target $\sqrt{\min_{\theta_a} J_g}$ [m]")
    _draw_limits(ax, X, Y, uav_fields, UAV_COLOUR)
    _draw_limits(ax, X, Y, target_fields, TARGET_COLOUR)
    ax.plot(*uav_sol.u[:2], marker="*", ms=17, color="gold", mec=UAV_COLOUR, mew=1.5, ls="none")
    ax.plot(*target_sol.u[:2], marker="*", ms=17, color="white", mec=TARGET_COLOUR, mew=1.5, ls="none")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel(r"world-frame acceleration $a_x$ [m/s$^2$]")
    ax.set_ylabel(r"world-frame acceleration $a_y$ [m/s$^2$]")
    names = sorted({name for name, *_ in uav_fields} | {name for name, *_ in target_fields},
                   key=list(_NAMES).index)
    handles = [Line2D([], [], color="0.2", ls=_STYLES[n], lw=0.9, label=_NAMES[n]) for n in names]
    handles += [Line2D([], [], color=UAV_COLOUR, lw=2.2, label="UAV feasible set"),
                Line2D([], [], color=TARGET_COLOUR, lw=2.2, label="target feasible set"),
                Line2D([], [], marker="*", ms=13, color="gold", mec=UAV_COLOUR, ls="none",
                       label=f"UAV min-max u* = ({uav_sol.u[0]:.2f}, {uav_sol.u[1]:.2f})"),
                Line2D([], [], marker="*", ms=13, color="white", mec=TARGET_COLOUR, ls="none",
                       label=f"target max-min a* = ({target_sol.u[0]:.2f}, {target_sol.u[1]:.2f})")]
    ax.legend(handles=handles, loc="upper left", fontsize=7.5, framealpha=0.9)
    ax.set_title(title or f"Costs over the control plane ({solver}); UAV at {np.round(p_a, 1).tolist()} "
                 f"{np.round(v_a, 1).tolist()} m/s, target at {np.round(p_g, 1).tolist()}", fontsize=9)
    if path is not None:
        fig.savefig(path, dpi=DPI, bbox_inches="tight", pad_inches=0.1)
    return ContourResult(fig, uav_sol, target_sol)
