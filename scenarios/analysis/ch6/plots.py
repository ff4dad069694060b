"""Figures of a run with a ``[team]`` table (thesis Figs. 6.5-6.9), beside the engine's own.

- ``team_trajectories.png`` (Figs. 6.5, 6.8): 3D tracks and the plan view,
  the cluster centre's path, the facility and the break-away interception;
- ``velocities.png`` (Fig. 6.6) and ``accelerations.png`` (Fig. 6.7): the
  components and the norm of every agent's velocity and applied acceleration;
- ``separations.png``: the smallest UAV-UAV and UAV-target distances with the
  safety limits;
- ``altitude_band.png``: each UAV's altitude against the band, with ``[team.altitude]``;
- ``cluster.png`` (Figs. 6.3, 6.4), with two or more targets: the cluster's
  convex hull (6.18-6.19), its area centroid, the equivalent-diameter circle
  (6.23) and the UAVs, in plan view at the start, the middle and the end;
- ``altitude_cost.png`` (Fig. 6.9): histogram of each UAV's multi-target
  altitude cost ``J_h`` (6.20), when it was logged.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from chase.scenarios.analysis.ch6.metrics import cluster_members
from chase.scenarios.analysis.plots import AXES, TARGET_COLOURS, UAV_COLOURS, palette_colour, save_figure
from chase.scenarios.sim.engine import ClosedLoopResult
from chase.scenarios.team.cluster import cluster_geometry
from chase.solvers.params import SafetyFilterParams

# Above this many targets they are drawn in one grey, unlabelled but the first.
_MANY = 4


def _target_style(result: ClosedLoopResult, j: int) -> dict[str, Any]:
    many = len(result.target_names) > _MANY
    label = ("targets" if j == 0 else None) if many else result.target_names[j]
    return {"color": "0.45" if many else palette_colour(TARGET_COLOURS, j), "label": label, "lw": 0.9 if many else 1.3}


def _break_away(result: ClosedLoopResult) -> tuple[int, int, int] | None:
    """``(first assigned sample, pursuer, pursued)`` or ``None``."""
    rows = np.flatnonzero(result.extensions["team"].pursued >= 0)
    if rows.size == 0:
        return None
    k = int(rows[0])
    return k, int(result.extensions["team"].pursuer[k]), int(result.extensions["team"].pursued[k])


def plot_team_trajectories(result: ClosedLoopResult, path: Path, title: str) -> Path:
    """3D tracks and plan view, cluster centre, facility and interception."""
    fig = Figure(figsize=(13.0, 5.8), layout="constrained")
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    ax2 = fig.add_subplot(1, 2, 2)
    team = result.extensions["team"]
    for j in range(len(result.target_names)):
        p = result.target_pos[:, j]
        style = _target_style(result, j)
        ax3.plot(p[:, 0], p[:, 1], p[:, 2], ls="--", **style)
        ax2.plot(p[:, 0], p[:, 1], ls="--", **style)
    for i, name in enumerate(result.uav_names):
        p, c = result.uav_pos[:, i], palette_colour(UAV_COLOURS, i)
        ax3.plot(p[:, 0], p[:, 1], p[:, 2], color=c, lw=1.5, label=name)
        ax2.plot(p[:, 0], p[:, 1], color=c, lw=1.5, label=name)
        ax2.plot(*p[0, :2], "o", color=c, ms=5)
    centre = team.cluster_centre[np.all(np.isfinite(team.cluster_centre), axis=1)]
    if len(result.target_names) > 1 and centre.size:
        ax3.plot(centre[:, 0], centre[:, 1], centre[:, 2], color="k", lw=1.0, label="cluster centre")
        ax2.plot(centre[:, 0], centre[:, 1], color="k", lw=1.0, label="cluster centre")
    if np.all(np.isfinite(team.facility)):
        ax3.scatter(*team.facility, color="k", marker="^", s=80, depthshade=False, label="facility")
        ax2.plot(*team.facility[:2], "k^", ms=9, label="facility")
    ba = _break_away(result)
    if ba is not None:
        k0, a, b = ba
        gap = np.linalg.norm(result.uav_pos[k0:, a] - result.target_pos[k0:, b], axis=1)
        k = k0 + int(np.argmin(gap))
        ax3.scatter(*result.target_pos[k, b], color="k", marker="*", s=160, depthshade=False,
                    label=f"closest approach {gap.min():.1f} m")
        ax2.plot(*result.target_pos[k, b, :2], "k*", ms=13, label=f"closest approach {gap.min():.1f} m")
        ax2.plot(*result.target_pos[k0, b, :2], "kx", ms=9, label=f"assigned at {result.t[k0]:.1f} s")
    ax3.set_xlabel("East [m]")
    ax3.set_ylabel("North [m]")
    ax3.set_zlabel("Up [m]")
    ax2.set_xlabel("East [m]")
    ax2.set_ylabel("North [m]")
    ax2.set_aspect("equal", adjustable="datalim")
    ax2.grid(alpha=0.3)
    ax2.legend(loc="best", fontsize=8, frameon=False)
    fig.suptitle(title)
    return save_figure(fig, path)


def _histories(result: ClosedLoopResult, path: Path, title: str, uav: np.ndarray, target: np.ndarray,
               quantity: str, steps: bool) -> Path:
    fig = Figure(figsize=(11.0, 7.0), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True).ravel()
    style = {"drawstyle": "steps-post"} if steps else {}
    names = [*AXES, "norm"]
    for c, ax in enumerate(axes):
        def pick(a: np.ndarray, c: int = c) -> np.ndarray:
            return np.linalg.norm(a, axis=-1) if c == 3 else a[..., c]

        for j in range(len(result.target_names)):
            ax.plot(result.t, pick(target[:, j]), ls="--", **_target_style(result, j), **style)
        for i, name in enumerate(result.uav_names):
            ax.plot(result.t, pick(uav[:, i]), color=palette_colour(UAV_COLOURS, i), lw=1.2, label=name, **style)
        ax.set_title(names[c])
        ax.set_ylabel(quantity)
        ax.grid(alpha=0.3)
    for ax in axes[2:]:
        ax.set_xlabel("time [s]")
    fig.legend(*axes[0].get_legend_handles_labels(), loc="outside lower center", ncols=6, frameon=False)
    fig.suptitle(title)
    return save_figure(fig, path)


def plot_separations(result: ClosedLoopResult, path: Path, title: str, d_uav: float, d_target: float) -> Path:
    """Smallest UAV-UAV and UAV-target distance at every sample, with the limits."""
    fig = Figure(figsize=(7.5, 4.0), layout="constrained")
    ax = fig.add_subplot()
    nu = len(result.uav_names)
    if nu > 1:
        sep = np.linalg.norm(result.uav_pos[:, :, None] - result.uav_pos[:, None, :], axis=3)
        sep[:, np.arange(nu), np.arange(nu)] = np.inf
        ax.plot(result.t, sep.min(axis=(1, 2)), color="C0", lw=1.4, label="closest UAV pair")
        ax.axhline(d_uav, color="C0", ls=":", lw=1.0, label=f"UAV-UAV limit {d_uav:g} m")
    if result.target_names:
        rel = np.linalg.norm(result.uav_pos[:, :, None] - result.target_pos[:, None, :], axis=3)
        ba = _break_away(result)
        kept = np.broadcast_to(result.target_active[:, None, :], rel.shape).copy()
        team = result.extensions["team"]
        rows = np.flatnonzero(team.pursued >= 0)
        kept[rows, team.pursuer[rows], team.pursued[rows]] = False  # the interception pair
        ax.plot(result.t, np.where(kept, rel, np.inf).min(axis=(1, 2)), color="C3", lw=1.4,
                label="closest UAV-target pair" + (" (pursuit pair excluded)" if ba is not None else ""))
        ax.axhline(d_target, color="C3", ls=":", lw=1.0, label=f"UAV-target limit {d_target:g} m")
    ax.set_yscale("log")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("distance [m]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(loc="best", fontsize=8, frameon=False)
    ax.set_title(title)
    return save_figure(fig, path)


def plot_altitude_band(result: ClosedLoopResult, path: Path, title: str) -> Path:
    """Each UAV's altitude with the band above the cluster's mean altitude shaded."""
    fig = Figure(figsize=(7.5, 4.0), layout="constrained")
    ax = fig.add_subplot()
    members = cluster_members(result)
    z = np.where(members, result.target_pos[..., 2], np.nan)
    has = members.any(axis=1)
    h_c = np.full(len(result.t), np.nan)
    h_c[has] = np.nanmean(z[has], axis=1)
    lo, hi = result.extensions["team"].band
    ax.fill_between(result.t, h_c + lo, h_c + hi, color="0.85", lw=0, label=f"band h_c + {lo:g} .. {hi:g} m")
    ax.plot(result.t, h_c, color="k", lw=1.0, ls="--", label="cluster altitude h_c")
    for i, name in enumerate(result.uav_names):
        focal = result.extensions["team"].focal_lengths[i] * 1e3
        ax.plot(result.t, result.uav_pos[:, i, 2], color=palette_colour(UAV_COLOURS, i), lw=1.4,
                label=f"{name} ({focal:g} mm)")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("altitude [m]")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8, frameon=False)
    ax.set_title(title)
    return save_figure(fig, path)


def plot_altitude_cost(result: ClosedLoopResult, path: Path, title: str) -> Path:
    """Histogram of each UAV's altitude cost J_h over the run (log-spaced bins)."""
    fig = Figure(figsize=(7.0, 4.0), layout="constrained")
    ax = fig.add_subplot()
    cost = result.extensions["team"].alt_cost
    finite = cost[np.isfinite(cost) & (cost > 0)]
    # Edges as a list, the type Axes.hist declares; an int (bin count) when all costs are equal.
    bins = np.geomspace(finite.min(), finite.max(), 40).tolist() if finite.max() > finite.min() else 10
    for i, name in enumerate(result.uav_names):
        col = cost[:, i]
        col = col[np.isfinite(col) & (col > 0)]
        focal = result.extensions["team"].focal_lengths[i] * 1e3
        ax.hist(col, bins=bins, color=palette_colour(UAV_COLOURS, i), alpha=0.55,
                label=f"{name} ({focal:g} mm): median {np.median(col):.3g}")
    if isinstance(bins, list):
        ax.set_xscale("log")
    ax.set_xlabel("altitude cost $J_h$ (6.20)")
    ax.set_ylabel("updates")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8, frameon=False)
    ax.set_title(title)
    return save_figure(fig, path)


def plot_cluster(result: ClosedLoopResult, path: Path, title: str) -> Path:
    """Figs. 6.3-6.4: the cluster's hull, centroid and equivalent diameter with the UAVs, at three instants."""
    updates = np.flatnonzero(result.control_update)
    moments = [int(updates[0]), int(updates[len(updates) // 2]), int(updates[-1])]
    fig = Figure(figsize=(12.0, 4.4), layout="constrained")
    axes = fig.subplots(1, 3)
    for ax, k in zip(axes, moments):
        live = np.flatnonzero(result.target_active[k])
        xy = result.target_pos[k, live, :2]
        ax.plot(*xy.T, "o", color=palette_colour(TARGET_COLOURS, 0), ms=5, label="targets")
        if live.size >= 2:
            g = cluster_geometry(xy)
            ring = np.vstack([g.vertices, g.vertices[:1]])
            ax.fill(*ring.T, color=palette_colour(TARGET_COLOURS, 0), alpha=0.15, lw=0)
            ax.plot(*ring.T, color=palette_colour(TARGET_COLOURS, 0), lw=1.2, label="hull (6.18)")
            ax.plot(*g.centroid, "+", color="k", ms=11, mew=1.8, label="centroid C (6.19)")
            circle = np.linspace(0.0, 2.0 * np.pi, 121)
            r = 0.5 * g.diameter
            ax.plot(g.centroid[0] + r * np.cos(circle), g.centroid[1] + r * np.sin(circle), color="0.4", lw=0.9,
                    ls="--", label=f"$d_p$ = {g.diameter:.1f} m (6.23)")
        for i, name in enumerate(result.uav_names):
            ax.plot(*result.uav_pos[k, i, :2], "^", color=palette_colour(UAV_COLOURS, i), ms=8, label=name)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(f"t = {result.t[k]:.1f} s", fontsize=9)
        ax.set_xlabel("x [m]")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("y [m]")
    axes[0].legend(fontsize=7, frameon=False, loc="best")
    fig.suptitle(f"{title}: the target cluster in plan view (Figs. 6.3-6.4)")
    return save_figure(fig, path)


def team_plots(scenario: Any, result: ClosedLoopResult, folder: Path) -> list[Path]:
    """The figures of the module docstring that apply to ``result`` (none without a team log)."""
    if "team" not in result.extensions:
        return []
    folder, title = Path(folder), scenario.name
    thesis = SafetyFilterParams()  # the hard limits of thesis 6.6.1: 6 m between UAVs, 10 m to a target
    limits = (thesis.d_min_uav, thesis.d_min_target)
    out = [
        plot_team_trajectories(result, folder / "team_trajectories.png", title),
        _histories(result, folder / "velocities.png", f"{title}: velocities", result.uav_vel, result.target_vel,
                   "velocity [m/s]", steps=False),
        _histories(result, folder / "accelerations.png", f"{title}: applied accelerations", result.uav_acc,
                   result.target_acc, "acceleration [m/s$^2$]", steps=True),
        plot_separations(result, folder / "separations.png", title, *limits),
    ]
    if np.all(np.isfinite(result.extensions["team"].band)):
        out.append(plot_altitude_band(result, folder / "altitude_band.png", title))
    if len(result.target_names) >= 2:
        out.append(plot_cluster(result, folder / "cluster.png", title))
    if np.isfinite(result.extensions["team"].alt_cost).any():
        out.append(plot_altitude_cost(result, folder / "altitude_cost.png", title))
    return out
