"""Figures of a chapter 7 mission run (thesis Figs. 7.3-7.5 and 7.8), saved as PNG.

- ``mission_trajectories.png`` (Fig. 7.3): the UAV and the intruders in 3D,
  each target solid while in the mission and dotted as it falls, a cross where
  it was neutralised, a diamond on the UAV's track at every selection, the
  facility, and the projectiles' flights;
- ``mission_distances.png`` (Figs. 7.4-7.5): the distance from the UAV to every
  target while it is in the mission, the tracked target shaded, the selections
  annotated with their decision scores (7.5), ``d_eng`` and the capture radius;
- ``path_lengths.png`` (Fig. 7.5): the cumulative path lengths of the UAV and of
  the target it tracks, ``s_u(t)`` and ``s_q(t)`` of (7.20a-b), and their distance;
- ``mission_states.png`` (Fig. 7.4): the UAV's planar speed against its band,
  its altitude against the targets', and its applied acceleration per axis;
- ``projectile.png`` (Fig. 7.8), when a projectile was launched: each flight
  against its target in 3D and the projectile-target range over time.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from chase.scenarios.analysis.ch7.run_files import mission_log, shots, write_events
from chase.scenarios.analysis.plots import AXES, TARGET_COLOURS, UAV_COLOURS, palette_colour, save_figure
from chase.scenarios.mission.events import NEUTRALISED, SELECT
from chase.scenarios.sim.engine import ClosedLoopResult

UAV_COLOUR = UAV_COLOURS[0]


def _sample(result: ClosedLoopResult, t: float) -> int:
    return int(np.clip(round((t - result.t[0]) / result.dt_sim), 0, len(result.t) - 1))


def _in_mission(result: ClosedLoopResult, j: int) -> np.ndarray:
    """Samples at which target ``j`` is in the mission, the sample of its exit included."""
    return result.target_active[:, j]


def plot_mission_trajectories(result: ClosedLoopResult, path: Path, title: str) -> Path:
    """Fig. 7.3: 3D tracks, neutralisations, selections, facility and projectiles."""
    log = mission_log(result)
    fig = Figure(figsize=(8.0, 6.5))
    ax = fig.add_subplot(projection="3d")
    p_u = result.uav_pos[:, 0]
    ax.plot(*p_u.T, color=UAV_COLOUR, lw=1.8, label=result.uav_names[0])
    ax.scatter(*p_u[0], color=UAV_COLOUR, marker="o", s=30, depthshade=False)
    for j, name in enumerate(result.target_names):
        colour = palette_colour(TARGET_COLOURS, j)
        q = result.target_pos[:, j]
        inside = _in_mission(result, j)
        ax.plot(*q[inside].T, color=colour, lw=1.5, label=name)
        after = np.flatnonzero(~inside)
        if after.size:
            ax.plot(*q[after[0] - 1:].T, color=colour, lw=1.0, ls=":")
        ax.scatter(*q[0], color=colour, marker="o", s=30, depthshade=False)
    first = True
    for e in log.events:
        if e.kind == NEUTRALISED:
            k = _sample(result, e.t)
            ax.scatter(*result.target_pos[k, e.target], color="k", marker="X", s=90, depthshade=False,
                       label="neutralised" if first else None)
            first = False
    selections = [(e.t, e.target) for e in log.events if e.kind == SELECT and e.target is not None]
    for n, (t_select, j) in enumerate(selections):
        k = _sample(result, t_select)
        ax.scatter(*p_u[k], color=palette_colour(TARGET_COLOURS, j), edgecolor="k", marker="D", s=45,
                   depthshade=False, label="selection" if n == 0 else None)
    for n in range(len(shots(result))):
        flight = log.projectile_pos[log.shot == n]
        ax.plot(*flight.T, color="0.3", lw=1.0, ls="--", label="projectile" if n == 0 else None)
    ax.scatter(*log.facility, color="k", marker="^", s=120, depthshade=False, label="facility")
    ax.set_xlabel("East [m]")
    ax.set_ylabel("North [m]")
    ax.set_zlabel("Up [m]")
    ax.set_title(title)
    ax.legend(loc="upper left", fontsize=8, frameon=False)
    return save_figure(fig, path)


def plot_mission_distances(result: ClosedLoopResult, path: Path, title: str, params: Any) -> Path:
    """Figs. 7.4-7.5: UAV-target distances, the tracked target shaded, selections with their scores."""
    log = mission_log(result)
    fig = Figure(figsize=(9.0, 4.8), layout="constrained")
    ax = fig.add_subplot()
    t = result.t
    d = np.linalg.norm(result.uav_pos[:, 0, None, :] - result.target_pos, axis=2)
    for j, name in enumerate(result.target_names):
        ax.plot(t, np.where(_in_mission(result, j), d[:, j], np.nan), color=palette_colour(TARGET_COLOURS, j), lw=1.5,
                label=name)
    tracked = log.tracked
    changes = np.flatnonzero(np.diff(np.concatenate([[-2], tracked, [-2]])))
    for a, b in zip(changes[:-1], changes[1:]):
        if tracked[a] >= 0:
            ax.axvspan(t[a], t[min(b, len(t) - 1)], color=palette_colour(TARGET_COLOURS, tracked[a]), alpha=0.08, lw=0)
    names = result.target_names
    for e in log.events:
        if e.kind == SELECT and e.target is not None:
            ax.axvline(e.t, color=palette_colour(TARGET_COLOURS, e.target), lw=1.0, ls="--")
            text = "\n".join(f"S({names[i]}) = {s:.2f}" for i, s in enumerate(e.scores) if np.isfinite(s))
            ax.annotate(text, (e.t, 1.0), xycoords=("data", "axes fraction"), xytext=(3, -3),
                        textcoords="offset points", va="top", fontsize=7)
        elif e.kind == NEUTRALISED:
            ax.plot(e.t, d[_sample(result, e.t), e.target], "kX", ms=8)
    ax.axhline(params.d_eng, color="0.4", lw=0.8, ls=":", label=f"d_eng = {params.d_eng:g} m")
    ax.axhline(params.capture_radius, color="0.4", lw=0.8, ls="-.", label=f"capture {params.capture_radius:g} m")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("UAV-target distance [m]")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, frameon=False, loc="center right")
    ax.set_title(title)
    return save_figure(fig, path)


def plot_path_lengths(result: ClosedLoopResult, path: Path, title: str) -> Path:
    """Fig. 7.5: cumulative path lengths of the UAV and of the tracked target (7.20a-b), and their distance."""
    log = mission_log(result)
    t, p_u = result.t, result.uav_pos[:, 0]
    tracked = log.tracked
    step_u = np.linalg.norm(np.diff(p_u, axis=0), axis=1)
    k = np.arange(len(t) - 1)
    chased = tracked[:-1] >= 0
    step_q = np.zeros(len(t) - 1)
    j = tracked[:-1][chased]
    step_q[chased] = np.linalg.norm(result.target_pos[k[chased] + 1, j] - result.target_pos[k[chased], j], axis=1)
    fig = Figure(figsize=(9.0, 5.2), layout="constrained")
    ax_s, ax_d = fig.subplots(2, 1, sharex=True)
    ax_s.plot(t, np.concatenate([[0.0], np.cumsum(step_u)]), color=palette_colour(UAV_COLOURS, 0), lw=1.6,
              label=f"UAV $s_u$ = {step_u.sum():.0f} m")
    ax_s.plot(t, np.concatenate([[0.0], np.cumsum(step_q)]), color=palette_colour(TARGET_COLOURS, 0), lw=1.6,
              label=f"tracked target $s_q$ = {step_q.sum():.0f} m")
    d = np.full(len(t), np.nan)
    on = tracked >= 0
    d[on] = np.linalg.norm(p_u[on] - result.target_pos[np.flatnonzero(on), tracked[on]], axis=1)
    ax_d.plot(t, d, color="0.25", lw=1.3, label="distance to the tracked target")
    ax_s.set_ylabel("path length [m]")
    ax_d.set_ylabel("distance [m]")
    ax_d.set_xlabel("time [s]")
    ax_d.set_ylim(bottom=0)
    for ax in (ax_s, ax_d):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, frameon=False)
    fig.suptitle(f"{title}: path lengths and distance (Fig. 7.5)")
    return save_figure(fig, path)


def plot_mission_states(result: ClosedLoopResult, path: Path, title: str, band: tuple[float, float]) -> Path:
    """Fig. 7.4: planar speed and band, altitudes, applied acceleration per axis."""
    fig = Figure(figsize=(9.0, 7.5), layout="constrained")
    ax_v, ax_z, ax_a = fig.subplots(3, 1, sharex=True)
    t = result.t
    v = result.uav_vel[:, 0]
    ax_v.plot(t, np.hypot(v[:, 0], v[:, 1]), color=UAV_COLOUR, lw=1.4, label="UAV planar speed")
    ax_v.plot(t, np.linalg.norm(v, axis=1), color=UAV_COLOUR, lw=1.0, ls="--", label="UAV speed")
    for j, name in enumerate(result.target_names):
        speed = np.linalg.norm(result.target_vel[:, j], axis=1)
        ax_v.plot(t, np.where(_in_mission(result, j), speed, np.nan), color=palette_colour(TARGET_COLOURS, j), lw=1.0,
                  label=name)
    for bound in band:
        ax_v.axhline(bound, color="0.4", lw=0.8, ls=":")
    ax_v.set_ylabel("speed [m/s]")
    ax_z.plot(t, result.uav_pos[:, 0, 2], color=UAV_COLOUR, lw=1.4, label=result.uav_names[0])
    for j, name in enumerate(result.target_names):
        ax_z.plot(t, result.target_pos[:, j, 2], color=palette_colour(TARGET_COLOURS, j), lw=1.0, label=name)
    ax_z.set_ylabel("altitude [m]")
    for c, style in enumerate(("-", "--", ":")):
        ax_a.plot(t, result.uav_acc[:, 0, c], color="k", lw=1.0, ls=style, drawstyle="steps-post",
                  label=f"u_{AXES[c][0].lower()} ({AXES[c]})")
    ax_a.set_ylabel("UAV acceleration [m/s$^2$]")
    ax_a.set_xlabel("time [s]")
    for ax in (ax_v, ax_z, ax_a):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, frameon=False, ncols=3, loc="upper right")
    ax_v.set_title(title)
    return save_figure(fig, path)


def plot_projectile(result: ClosedLoopResult, path: Path, title: str, capture_radius: float) -> Path:
    """Fig. 7.8: every projectile flight against its target, and the range over time."""
    log = mission_log(result)
    fig = Figure(figsize=(11.0, 4.8), layout="constrained")
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    ax_r = fig.add_subplot(1, 2, 2)
    for n, (start, j, closest, outcome) in enumerate(shots(result)):
        samples = np.flatnonzero(log.shot == n)
        if not samples.size:
            continue
        end = samples[-1] + 1
        p, q = log.projectile_pos[samples], result.target_pos[start:min(end + 1, len(result.t)), j]
        colour = palette_colour(TARGET_COLOURS, j)
        label = f"shot {n + 1} at {result.target_names[j]}: {outcome or 'cut short'}"
        ax3.plot(*p.T, color="0.3", lw=1.2, ls="--")
        ax3.plot(*q.T, color=colour, lw=1.5)
        ax3.scatter(*p[0], color="0.3", marker="o", s=20, depthshade=False)
        ax3.scatter(*q[-1], color=colour, marker="X" if outcome == "net" else "s", s=60, depthshade=False)
        r = np.linalg.norm(p - q[: len(p)], axis=1)
        ax_r.plot(result.t[start:end] - result.t[start], r, color=colour, lw=1.4,
                  label=f"{label} (closest sampled {closest:.1f} m)")
    ax_r.axhline(capture_radius, color="0.4", lw=0.8, ls=":", label=f"net radius {capture_radius:g} m")
    ax_r.set_xlabel("time since launch [s]")
    ax_r.set_ylabel("projectile-target range [m]")
    ax_r.set_ylim(bottom=0)
    ax_r.grid(alpha=0.3)
    ax_r.legend(fontsize=7, frameon=False)
    ax3.set_xlabel("East [m]")
    ax3.set_ylabel("North [m]")
    ax3.set_zlabel("Up [m]")
    ax3.set_title("projectile (dashed) and target")
    fig.suptitle(title)
    return save_figure(fig, path)


def save_mission_plots(result: ClosedLoopResult, folder: Path, title: str, mission: Any,
                       band: tuple[float, float]) -> list[Path]:
    """Write the figures of the module docstring into ``folder``.

    Parameters
    ----------
    result : ClosedLoopResult
        A run with a mission log.
    folder : Path
    title : str
    mission : MissionParams
        For ``d_eng`` and the capture and net radii.
    band : (float, float)
        The UAV's planar speed band, m/s.
    """
    folder = Path(folder)
    paths = [
        plot_mission_trajectories(result, folder / "mission_trajectories.png", title),
        plot_mission_distances(result, folder / "mission_distances.png", title, mission),
        plot_path_lengths(result, folder / "path_lengths.png", title),
        plot_mission_states(result, folder / "mission_states.png", title, band),
    ]
    if shots(result):
        paths.append(plot_projectile(result, folder / "projectile.png", title, mission.projectile.capture_radius))
    return paths


def mission_outputs(scenario: Any, result: ClosedLoopResult, folder: Path) -> list[Path]:
    """The mission's files of a run (``events.json`` and the figures); nothing without a mission.

    The signature of :data:`chase.scenarios.analysis.extensions.PLOTS` entries.
    """
    if "mission" not in result.extensions or scenario.mission is None:
        return []
    uav = scenario.uav[0].params
    return [write_events(folder, result),
            *save_mission_plots(result, folder, scenario.name, scenario.mission, (uav.v_min, uav.v_max))]
