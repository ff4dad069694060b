"""Chapter 5 figure of a closed-loop run: ``ch5_tracking.png``, the analogue of thesis Fig. 5.13.

Three panels against time for every UAV and target: speeds (with the UAVs'
top speed, where the thesis notes the clip), applied acceleration magnitudes
(the UAV's "rapid control input changes"), and the relative distance with
the tracking band of ``[metrics]``, each UAV's ``d_safe`` when it carries a
safety layer, and the wind speed on a second axis when the scenario has a
``[wind]`` gust. Written for runs with fixed-wing UAVs and a quadrotor target,
a safety or adaptive layer, or wind (:func:`chapter5_plots`).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from chase.models.params import FixedWingParams
from chase.scenarios.analysis.metrics import tracking_distance
from chase.scenarios.analysis.plots import TARGET_COLOURS, UAV_COLOURS, palette_colour, save_figure
from chase.scenarios.sim.engine import ClosedLoopResult


def _applies(scenario: Any, result: ClosedLoopResult) -> bool:
    if not result.target_names or not all(isinstance(s.params, FixedWingParams) for s in scenario.uav):
        return False
    layered = any(s.safety is not None or s.adaptive is not None for s in scenario.uav)
    return layered or scenario.wind is not None or any(s.model == "quadrotor" for s in scenario.target)


def plot_tracking(scenario: Any, result: ClosedLoopResult, path: Path) -> Path:
    """The three panels of the module docstring."""
    fig = Figure(figsize=(8.0, 8.0), layout="constrained")
    speed_ax, acc_ax, dist_ax = fig.subplots(3, 1, sharex=True)
    t = result.t
    for i, name in enumerate(result.uav_names):
        colour = palette_colour(UAV_COLOURS, i)
        speed_ax.plot(t, np.linalg.norm(result.uav_vel[:, i], axis=1), color=colour, lw=1.3, label=name)
        speed_ax.axhline(scenario.uav[i].params.v_max, color=colour, lw=0.8, ls=":")
        acc_ax.plot(t, np.linalg.norm(result.uav_acc[:, i], axis=1), color=colour, lw=1.1, drawstyle="steps-post")
    for j, name in enumerate(result.target_names):
        colour = palette_colour(TARGET_COLOURS, j)
        speed_ax.plot(t, np.linalg.norm(result.target_vel[:, j], axis=1), color=colour, lw=1.3, ls="--", label=name)
        acc_ax.plot(t, np.linalg.norm(result.target_acc[:, j], axis=1), color=colour, lw=1.1, ls="--",
                    drawstyle="steps-post")
    lo, hi = scenario.metrics.track_range
    dist_ax.axhspan(lo, hi, color="0.88", lw=0, label=f"tracking band {lo:g}-{hi:g} m")
    d = tracking_distance(result)
    for i, spec in enumerate(scenario.uav):
        colour = palette_colour(UAV_COLOURS, i)
        dist_ax.plot(t, d[:, i], color=colour, lw=1.5, label=f"{spec.name} to nearest target")
        if spec.safety is not None:
            dist_ax.axhline(spec.safety.d_safe, color=colour, lw=1.0, ls="-.", label=f"d_safe {spec.safety.d_safe:g} m")
    if "wind" in result.extensions:
        wind_ax = dist_ax.twinx()
        wind = result.extensions["wind"].velocity
        wind_ax.plot(t, np.linalg.norm(wind, axis=1), color="0.35", lw=1.0, ls=":", label="wind speed")
        wind_ax.set_ylabel("wind speed [m/s]")
        wind_ax.set_ylim(bottom=0)
        wind_ax.legend(loc="upper right", fontsize=8, frameon=False)
    speed_ax.set_ylabel("speed [m/s]")
    acc_ax.set_ylabel("|acceleration| [m/s$^2$]")
    dist_ax.set_ylabel("relative distance [m]")
    dist_ax.set_xlabel("time [s]")
    dist_ax.set_ylim(bottom=0)
    for ax in (speed_ax, acc_ax, dist_ax):
        ax.grid(alpha=0.3)
    speed_ax.legend(loc="center right", fontsize=8, frameon=False, ncols=2)
    dist_ax.legend(loc="upper left", fontsize=8, frameon=False)
    speed_ax.set_title(f"{scenario.name}: speeds, accelerations and relative distance (cf. thesis Fig. 5.13)")
    return save_figure(fig, path)


def chapter5_plots(scenario: Any, result: ClosedLoopResult, folder: Path) -> list[Path]:
    """Write ``ch5_tracking.png`` into ``folder`` when it applies; returns the paths written."""
    if not _applies(scenario, result):
        return []
    return [plot_tracking(scenario, result, Path(folder) / "ch5_tracking.png")]
