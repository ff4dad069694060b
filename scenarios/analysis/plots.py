"""Figures of a closed-loop run, saved as PNG (matplotlib's object API, no pyplot state).

- ``trajectories.png``: 3D tracks with start (circle) and end (square) markers,
  captures as stars and the UAV tracks' ground shadows;
- ``states.png``: position, velocity and applied acceleration per axis;
- ``distance.png``: each UAV's distance to its nearest target, with the
  tracking band of the metrics;
- ``solve_time.png``: histogram of the controllers' solve times.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator
from mpl_toolkits.mplot3d.axes3d import Axes3D

from chase.scenarios.analysis.metrics import tracking_distance
from chase.scenarios.config.scenario import MetricParams
from chase.scenarios.sim.engine import ClosedLoopResult

DPI = 150
UAV_COLOURS = ("#1f77b4", "#2ca02c", "#9467bd", "#17becf", "#8c564b", "#7f7f7f")
TARGET_COLOURS = ("#d62728", "#ff7f0e", "#e377c2", "#bcbd22", "#8c564b", "#393b79")
AXES = ("East", "North", "Up")


def palette_colour(palette: tuple[str, ...], i: int) -> str:
    """Colour ``i`` of ``palette``, cycling when there are more lines than colours."""
    return palette[i % len(palette)]


def save_figure(fig: Figure, path: Path) -> Path:
    """Render ``fig`` without a GUI backend and write it to ``path`` (PNG at :data:`DPI`); returns ``path``."""
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=DPI, bbox_inches="tight", pad_inches=0.1)
    return path


def scale_3d_axes(ax: Axes3D, points: np.ndarray, *, zoom: float = 0.9, ticks: int = 5, labelpad: float = 8.0) -> None:
    """East-North-Up labels and a box aspect that follows the data on a 3D axes.

    The box keeps the horizontal extent of ``points`` (``(n, 3)``, m) to scale; the vertical side is
    at least 0.35 of the larger horizontal one, so a nearly level flight still shows its climbs.
    """
    span = np.ptp(points, axis=0)
    horizontal = max(span[0], span[1], 1.0)
    ax.set_box_aspect((max(span[0], 1.0), max(span[1], 1.0), max(span[2], 0.35 * horizontal)), zoom=zoom)
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(ticks))
    ax.set_xlabel("East [m]", labelpad=labelpad)
    ax.set_ylabel("North [m]", labelpad=labelpad)
    ax.set_zlabel("Up [m]", labelpad=labelpad - 2.0)



def _tracks(result: ClosedLoopResult):
    """``(label, positions (T, 3), colour, is_uav)`` of every agent."""
    for i, name in enumerate(result.uav_names):
        yield name, result.uav_pos[:, i], palette_colour(UAV_COLOURS, i), True
    for j, name in enumerate(result.target_names):
        yield name, result.target_pos[:, j], palette_colour(TARGET_COLOURS, j), False


def plot_trajectories(result: ClosedLoopResult, path: Path, title: str) -> Path:
    """3D trajectories with start/end markers."""
    fig = Figure(figsize=(7.5, 6.0))
    ax = fig.add_subplot(projection="3d")
    every = np.concatenate([result.uav_pos.reshape(-1, 3), result.target_pos.reshape(-1, 3)])
    z_floor = float(every[:, 2].min())
    for label, p, colour, is_uav in _tracks(result):
        ax.plot(p[:, 0], p[:, 1], p[:, 2], color=colour, lw=1.6, label=label)
        if is_uav:
            ax.plot(p[:, 0], p[:, 1], np.full(len(p), z_floor), color=colour, lw=0.8, ls=":", alpha=0.6)
        ax.scatter(*p[0], color=colour, marker="o", s=36, depthshade=False)
        ax.scatter(*p[-1], color=colour, marker="s", s=36, depthshade=False)
    captures = [e for e in result.events if e.kind == "capture"]
    for n, e in enumerate(captures):
        i = result.uav_names.index(e.agents[0])
        ax.scatter(*result.uav_pos[e.step, i], color="k", marker="*", s=140, depthshade=False,
                   label="capture" if n == 0 else None)
    ax.scatter([], [], color="0.4", marker="o", label="start")
    ax.scatter([], [], color="0.4", marker="s", label="end")
    scale_3d_axes(ax, every)
    ax.set_title(title)
    ax.legend(loc="upper left", fontsize=8, frameon=False)
    return save_figure(fig, path)


def plot_states(result: ClosedLoopResult, path: Path, title: str) -> Path:
    """Position, velocity and acceleration histories, one column per axis."""
    fig = Figure(figsize=(11.0, 7.5), layout="constrained")
    axes = fig.subplots(3, 3, sharex=True)
    rows = (
        ("position [m]", result.uav_pos, result.target_pos),
        ("velocity [m/s]", result.uav_vel, result.target_vel),
        ("acceleration [m/s$^2$]", result.uav_acc, result.target_acc),
    )
    t = result.t
    for r, (quantity, uav, target) in enumerate(rows):
        for c in range(3):
            ax = axes[r, c]
            for i, name in enumerate(result.uav_names):
                style = {"drawstyle": "steps-post"} if r == 2 else {}
                ax.plot(t, uav[:, i, c], color=palette_colour(UAV_COLOURS, i), lw=1.2, label=name, **style)
            for j, name in enumerate(result.target_names):
                style = {"drawstyle": "steps-post"} if r == 2 else {}
                ax.plot(t, target[:, j, c], color=palette_colour(TARGET_COLOURS, j), lw=1.2, ls="--", label=name,
                        **style)
            ax.grid(alpha=0.3)
            if r == 0:
                ax.set_title(AXES[c])
            if c == 0:
                ax.set_ylabel(quantity)
            if r == 2:
                ax.set_xlabel("time [s]")
    fig.legend(*axes[0, 0].get_legend_handles_labels(), loc="outside lower center", ncols=6, frameon=False)
    fig.suptitle(title)
    return save_figure(fig, path)


def plot_distance(result: ClosedLoopResult, path: Path, title: str, params: MetricParams) -> Path:
    """Tracking distance of each UAV against time, the tracking band shaded."""
    fig = Figure(figsize=(7.5, 4.0), layout="constrained")
    ax = fig.add_subplot()
    d = tracking_distance(result)
    lo, hi = params.track_range
    ax.axhspan(lo, hi, color="0.85", alpha=0.6, lw=0, label=f"tracking band {lo:g}-{hi:g} m")
    for i, name in enumerate(result.uav_names):
        ax.plot(result.t, d[:, i], color=palette_colour(UAV_COLOURS, i), lw=1.5, label=name)
    for n, e in enumerate(e for e in result.events if e.kind == "capture"):
        i = result.uav_names.index(e.agents[0])
        ax.plot(e.t, d[e.step, i], "k*", ms=11, clip_on=False, zorder=5, label="capture" if n == 0 else None)
    for n, e in enumerate(e for e in result.events if e.kind == "neutralised"):
        ax.axvline(e.t, color="k", lw=0.8, ls=":", label="neutralisation" if n == 0 else None)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("distance to nearest target [m]")
    span = result.t[-1] - result.t[0]
    ax.set_xlim(result.t[0], result.t[-1] + 0.02 * span)
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper center", fontsize=8, frameon=False)
    ax.set_title(title)
    return save_figure(fig, path)


def plot_solve_times(result: ClosedLoopResult, path: Path, title: str) -> Path:
    """Histogram of the solve times (ms), log-spaced bins, with the fallback counts."""
    fig = Figure(figsize=(6.5, 4.0), layout="constrained")
    ax = fig.add_subplot()
    ms = result.solve_time * 1e3
    finite = ms[np.isfinite(ms) & (ms > 0)]
    if finite.size:
        lo, hi = finite.min(), finite.max()
        wide = hi > 10 * lo
        edges = np.geomspace(lo / 1.05, hi * 1.05, 30) if wide else np.linspace(lo, hi, 30) if hi > lo else None
        bins = 10 if edges is None else edges.tolist()  # Axes.hist is typed for a list of edges, not an array
        for i, name in enumerate(result.uav_names):
            col = ms[:, i]
            ax.hist(col[np.isfinite(col) & (col > 0)], bins=bins, color=palette_colour(UAV_COLOURS, i), alpha=0.7,
                    label=name)
        if wide:
            ax.set_xscale("log")
        if len(result.uav_names) > 1:
            ax.legend(loc="center right", fontsize=8, frameon=False)
    fails = sum(s.failures for s in result.stats)
    fallbacks = sum(s.fallbacks for s in result.stats)
    solves = sum(s.solves for s in result.stats)
    ax.text(0.98, 0.95, f"{solves} solves\n{fails} failures\n{fallbacks} fallbacks", transform=ax.transAxes,
            ha="right", va="top", fontsize=8, bbox={"facecolor": "white", "edgecolor": "0.7"})
    ax.set_xlabel("solve time (CPU) [ms]")
    ax.set_ylabel("solves")
    ax.grid(alpha=0.3)
    ax.set_title(title)
    return save_figure(fig, path)


def save_plots(result: ClosedLoopResult, folder: Path, title: str, params: MetricParams) -> list[Path]:
    """Write every figure of the module docstring into ``folder``; returns their paths."""
    folder = Path(folder)
    return [
        plot_trajectories(result, folder / "trajectories.png", title),
        plot_states(result, folder / "states.png", title),
        plot_distance(result, folder / "distance.png", title, params),
        plot_solve_times(result, folder / "solve_time.png", title),
    ]
