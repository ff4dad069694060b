"""Chapter 3-4 figures of a closed-loop run (matplotlib's object API, PNG).

- ``manoeuvre.png``: bank angle and turn rate of every UAV against time with
  the airframe's limits (thesis 3.5.1, Fig. 3.9's comparison);
- ``engagements.png``: one 3D panel per UAV and its nearest target, for
  scenarios that fly several independent engagements side by side;
- ``altitude.png``: flight-path angle, vertical velocity and altitude of every
  UAV with a chapter 4 altitude law, the desired altitude and its band
  (Fig. 4.6, and Figs. 4.9-4.10's relative altitude);
- ``feasible_sets.png`` (Figs. 3.3, 3.6), for a min-max tracker against a ground
  target: both players' feasible control sets at the run's start, their cost
  contours and their optima (:mod:`chase.scenarios.analysis.ch3_4.contour`);
- ``image_size.png``: image size against the desired one and its 5 % band,
  and the height above the target (Fig. 4.7).

Figures 3.13-3.15 (accelerations and positions per axis) are the engine's
``states.png``.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from chase.ocp.altitude.laws import ImageSizeParams
from chase.ocp.minmax.evader import EvaderParams
from chase.scenarios.analysis.ch3_4.contour import plot_cost_contours
from chase.scenarios.analysis.ch3_4.metrics import IMAGE_TOLERANCE, manoeuvre, nearest_target, opponent_track
from chase.scenarios.analysis.plots import TARGET_COLOURS, UAV_COLOURS, palette_colour, save_figure, scale_3d_axes
from chase.scenarios.pursuers.minmax import tracker_params
from chase.scenarios.sim.engine import ClosedLoopResult


def _law(scenario: Any, i: int) -> Any:
    """UAV ``i``'s altitude spec, or ``None`` when it has no altitude law."""
    c = scenario.uav[i].controller
    if c.type != "minmax" or c.params.altitude.law == "none":
        return None
    return c.params.altitude


def plot_manoeuvre(scenario: Any, result: ClosedLoopResult, path: Path) -> Path:
    """Bank angle (deg) and turn rate (deg/s) of every UAV, limits dashed."""
    fig = Figure(figsize=(8.0, 5.5), layout="constrained")
    ax_bank, ax_rate = fig.subplots(2, 1, sharex=True)
    t = result.t[:-1]
    for i, name in enumerate(result.uav_names):
        p = scenario.uav[i].params
        m = manoeuvre(result.uav_vel[:-1, i], result.uav_acc[:-1, i], p.g)
        colour = palette_colour(UAV_COLOURS, i)
        ax_bank.plot(t, np.degrees(m["bank"]), color=colour, lw=1.1, drawstyle="steps-post", label=name)
        ax_rate.plot(t, np.degrees(m["turn_rate"]), color=colour, lw=1.1, drawstyle="steps-post", label=name)
        if p.bank_max is not None:
            for s in (-1, 1):
                ax_bank.axhline(s * np.degrees(p.bank_max), color=colour, ls="--", lw=0.9,
                                label=f"{name} limit" if s > 0 else None)
        if p.turn_rate_max is not None:
            for s in (-1, 1):
                ax_rate.axhline(s * np.degrees(p.turn_rate_max), color=colour, ls="--", lw=0.9,
                                label=f"{name} limit" if s > 0 else None)
    ax_bank.set_ylabel("bank angle [deg]")
    ax_rate.set_ylabel("turn rate [deg/s]")
    ax_rate.set_xlabel("time [s]")
    for ax in (ax_bank, ax_rate):
        ax.grid(alpha=0.3)
    ax_bank.legend(fontsize=8, frameon=False, ncols=2, loc="upper left")
    fig.suptitle(f"{scenario.name}: bank angle atan(a_n/g) and turn rate a_n/|v_xy|")
    return save_figure(fig, path)


def plot_engagements(scenario: Any, result: ClosedLoopResult, path: Path) -> Path:
    """One 3D panel per UAV with the target it ends nearest to."""
    nu = len(result.uav_names)
    fig = Figure(figsize=(6.0 * nu, 5.5), layout="constrained")
    final = nearest_target(result)[-1]
    for i, name in enumerate(result.uav_names):
        ax = fig.add_subplot(1, nu, i + 1, projection="3d")
        j = int(final[i]) if final[i] >= 0 else 0
        p, q = result.uav_pos[:, i], result.target_pos[:, j]
        for track, colour, label in ((p, palette_colour(UAV_COLOURS, i), name),
                                     (q, palette_colour(TARGET_COLOURS, j), result.target_names[j])):
            ax.plot(*track.T, color=colour, lw=1.5, label=label)
            ax.scatter(*track[0], color=colour, marker="o", s=30, depthshade=False)
            ax.scatter(*track[-1], color=colour, marker="s", s=30, depthshade=False)
        z_floor = float(min(p[:, 2].min(), q[:, 2].min()))
        ax.plot(p[:, 0], p[:, 1], np.full(len(p), z_floor), color=palette_colour(UAV_COLOURS, i), lw=0.7, ls=":")
        scale_3d_axes(ax, np.vstack([p, q]), zoom=0.85, ticks=4, labelpad=6.0)
        ax.set_title(f"{name} vs {result.target_names[j]}", fontsize=10)
        ax.legend(loc="upper left", fontsize=8, frameon=False)
    fig.suptitle(f"{scenario.name}: engagements (circle start, square end)")
    return save_figure(fig, path)


def plot_altitude(scenario: Any, result: ClosedLoopResult, path: Path) -> Path:
    """FPA, vertical velocity, altitude (with ``z_d`` and its band) and altitude error of the UAVs with a law.

    The first UAV is drawn on top, so a law that chatters (Option 3 inside its
    cone saturates at ``+-sigma_max``) does not hide the others.
    """
    fig = Figure(figsize=(8.5, 10.0), layout="constrained")
    ax_fpa, ax_vz, ax_z, ax_err = fig.subplots(4, 1, sharex=True, height_ratios=(1, 1, 1.3, 1))
    t = result.t
    desired: list[np.ndarray] = []
    nu = len(result.uav_names)
    band = 0.0
    for i, name in enumerate(result.uav_names):
        alt = _law(scenario, i)
        if alt is None:
            continue
        style = {"color": palette_colour(UAV_COLOURS, i), "lw": 1.1, "zorder": 3 + nu - i}
        v = result.uav_vel[:, i]
        label = name if name == alt.law else f"{name} ({alt.law})"
        z_d = alt.desired_altitude(opponent_track(result, i, result.target_pos)[:, 2])
        ax_fpa.plot(t, np.arctan2(v[:, 2], np.hypot(v[:, 0], v[:, 1])), label=label, **style)
        ax_vz.plot(t, v[:, 2], **style)
        ax_z.plot(t, result.uav_pos[:, i, 2], **style)
        ax_err.plot(t, result.uav_pos[:, i, 2] - z_d, **style)
        band = max(band, alt.band)
        if any(np.allclose(z_d, other, equal_nan=True) for other in desired):
            continue
        first = not desired
        desired.append(z_d)
        ax_z.plot(t, z_d, color="k", lw=0.9, ls="--", label="desired altitude $z_d$" if first else None)
        ax_z.fill_between(t, z_d - alt.band, z_d + alt.band, color="0.6", alpha=0.25, lw=0,
                          label=f"band $z_d \\pm$ {alt.band:g} m" if first else None)
    ax_err.axhspan(-band, band, color="0.6", alpha=0.25, lw=0)
    ax_err.set_ylim(-2.5 * band, 2.5 * band)
    sigmas = {scenario.uav[i].params.sigma_max for i in range(nu)} - {None}
    for n, sigma in enumerate(sorted(sigmas)):
        for s in (-1, 1):
            ax_fpa.axhline(s * sigma, color="0.3", ls=":", lw=0.9,
                           label=r"$\pm\sigma_{max}$" if s > 0 and n == 0 else None)
    for j, name in enumerate(result.target_names):
        ax_z.plot(t, result.target_pos[:, j, 2], color=palette_colour(TARGET_COLOURS, j), lw=1.2, ls="-.",
                  label=f"{name} (target)")
    ax_fpa.set_ylabel("flight-path angle [rad]")
    ax_vz.set_ylabel("vertical velocity [m/s]")
    ax_z.set_ylabel("altitude [m]")
    ax_err.set_ylabel("$z_a - z_d$ [m]")
    ax_err.set_xlabel("time [s]")
    for ax in (ax_fpa, ax_vz, ax_z, ax_err):
        ax.grid(alpha=0.3)
    handles, labels = [], []
    for ax in (ax_fpa, ax_z):
        h, lab = ax.get_legend_handles_labels()
        handles += h
        labels += lab
    fig.legend(handles, labels, loc="outside lower center", ncols=4, fontsize=8, frameon=False)
    fig.suptitle(f"{scenario.name}: altitude control")
    return save_figure(fig, path)


def plot_image_size(scenario: Any, result: ClosedLoopResult, path: Path) -> Path:
    """Image size (mm) against the desired size and its tolerance band; height above the target."""
    fig = Figure(figsize=(8.0, 8.0), layout="constrained")
    ax_size, ax_c, ax_h = fig.subplots(3, 1, sharex=True)
    t = result.t
    for i, name in enumerate(result.uav_names):
        alt = _law(scenario, i)
        if alt is None or alt.law != "image_size":
            continue
        camera = ImageSizeParams(**{k: getattr(alt, k) for k in ("x_sw", "f_c", "h_d") if getattr(alt, k) is not None})
        colour = palette_colour(UAV_COLOURS, i)
        height = result.uav_pos[:, i, 2] - opponent_track(result, i, result.target_pos)[:, 2]
        size = camera.x_sw * camera.f_c / np.where(height > 0, height, np.nan)
        ax_size.plot(t, size * 1e3, color=colour, lw=1.4, label=f"{name} image size")
        # x_c (Fig. 4.7): the target image's offset from the image centre, f_c times the horizontal
        # offset over the height (pinhole camera looking down).
        offset = np.linalg.norm(result.uav_pos[:, i, :2] - opponent_track(result, i, result.target_pos)[:, :2], axis=1)
        ax_c.plot(t, camera.f_c * offset / np.where(height > 0, height, np.nan) * 1e3, color=colour, lw=1.4,
                  label=f"{name} $x_c$")
        des = camera.x_si_des * 1e3
        ax_size.axhline(des, color="k", ls="--", lw=0.9, label="desired")
        ax_size.axhspan(des * (1 - IMAGE_TOLERANCE), des * (1 + IMAGE_TOLERANCE), color="0.8", alpha=0.5, lw=0,
                        label=f"$\\pm${IMAGE_TOLERANCE * 100:g} %")
        ax_h.plot(t, height, color=colour, lw=1.4, label=f"{name} height above target")
        ax_h.axhline(camera.h_d, color="k", ls="--", lw=0.9, label="desired height")
    ax_size.set_ylabel("image size [mm]")
    ax_c.set_ylabel("image offset $x_c$ [mm]")
    ax_h.set_ylabel("height above target [m]")
    ax_h.set_xlabel("time [s]")
    for ax in (ax_size, ax_c, ax_h):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, frameon=False)
    fig.suptitle(f"{scenario.name}: image-size altitude control (x_si = x_sw f_c / h)")
    return save_figure(fig, path)


def plot_feasible_sets(scenario: Any, result: ClosedLoopResult, path: Path) -> Path:
    """Figs. 3.3 and 3.6 at the run's first sample: the UAV's and the target's feasible control sets, costs, optima."""
    uav, target = scenario.uav[0], scenario.target[0]
    tracker = tracker_params(uav.controller.params, uav.params)
    ground = dataclasses.replace(target.params, dim=2, terrain=None)
    evader = EvaderParams(dt=tracker.dt, v_amax=uav.params.v_max, target=ground)
    plot_cost_contours(result.uav_pos[0, 0], result.uav_vel[0, 0], result.target_pos[0, 0], result.target_vel[0, 0],
                       tracker, evader, path=path, n_grid=121,
                       title=f"{scenario.name}: feasible control sets and costs at t = 0 (thesis Figs. 3.3, 3.6)")
    return Path(path)


def _feasible_sets_apply(scenario: Any) -> bool:
    """A min-max tracker against a ground target: the problem pair of chapter 3."""
    return (bool(scenario.uav) and bool(scenario.target) and scenario.uav[0].controller.type == "minmax"
            and scenario.target[0].model == "ground")


def chapter_plots(scenario: Any, result: ClosedLoopResult, folder: Path) -> list[Path]:
    """Write the figures of the module docstring that apply to ``scenario``; returns their paths."""
    folder = Path(folder)
    out = [plot_manoeuvre(scenario, result, folder / "manoeuvre.png")]
    if len(result.uav_names) > 1 and len(result.target_names) > 1:
        out.append(plot_engagements(scenario, result, folder / "engagements.png"))
    laws = [_law(scenario, i) for i in range(len(result.uav_names))]
    if any(a is not None for a in laws) and result.target_names:
        out.append(plot_altitude(scenario, result, folder / "altitude.png"))
    if any(a is not None and a.law == "image_size" for a in laws) and result.target_names:
        out.append(plot_image_size(scenario, result, folder / "image_size.png"))
    if _feasible_sets_apply(scenario):
        out.append(plot_feasible_sets(scenario, result, folder / "feasible_sets.png"))
    return out
