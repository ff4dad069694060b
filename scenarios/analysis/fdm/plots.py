"""Figures of a JSBSim UAV's run: what the aircraft flew against what it was asked.

- ``airframe_acceleration.png``: per aircraft, the commanded against the achieved acceleration along
  the track, to its left and up (:func:`~chase.scenarios.analysis.fdm.metrics.commanded_achieved`),
  with each part's RMS error;
- ``airframe_states.png``: the bank against its command, the pitch, the throttle, and the height
  against the autopilot's reference.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from chase.scenarios.analysis.fdm.metrics import commanded_achieved
from chase.scenarios.analysis.plots import UAV_COLOURS, palette_colour, save_figure
from chase.scenarios.sim.engine import ClosedLoopResult


def plot_acceleration(result: ClosedLoopResult, path: Path) -> Path:
    """``airframe_acceleration.png``: commanded against achieved acceleration, per heading-frame axis."""
    log = result.extensions["airframe"]
    fig = Figure(figsize=(9.0, 7.0), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    for col, i in enumerate(log.uav_index):
        t, held, achieved = commanded_achieved(result, int(i), col)
        colour, name = palette_colour(UAV_COLOURS, col), result.uav_names[int(i)]
        for j, (ax, axis) in enumerate(zip(axes, ("along the track", "left of the track", "up"))):
            err = held[:, j] - achieved[:, j]
            rms = float(np.sqrt(np.nanmean(err ** 2)))
            ax.step(t, held[:, j], where="post", color="0.55", lw=1.0, ls="--", label=f"{name} commanded")
            ax.plot(t, achieved[:, j], color=colour, lw=1.0, label=f"{name} achieved (RMS error {rms:.2g} m/s²)")
            ax.set_ylabel(f"{axis} [m/s²]")
            ax.legend(loc="upper right", fontsize=7)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle("Acceleration commanded by the planner against achieved by the JSBSim aircraft (heading frame)")
    return save_figure(fig, path)


def plot_states(result: ClosedLoopResult, path: Path) -> Path:
    """``airframe_states.png``: bank and its command, pitch, throttle, height and its reference."""
    log = result.extensions["airframe"]
    s = log.series
    fig = Figure(figsize=(9.0, 8.0), layout="constrained")
    bank, pitch, throttle, height = fig.subplots(4, 1, sharex=True)
    for col, i in enumerate(log.uav_index):
        colour, name = palette_colour(UAV_COLOURS, col), result.uav_names[int(i)]
        bank.plot(result.t, np.degrees(s["bank_cmd"][:, col]), color="0.55", ls="--", lw=1.0, label=f"{name} command")
        bank.plot(result.t, np.degrees(s["bank"][:, col]), color=colour, lw=1.0, label=f"{name} flown")
        pitch.plot(result.t, np.degrees(s["pitch"][:, col]), color=colour, lw=1.0, label=name)
        throttle.plot(result.t, s["throttle"][:, col], color=colour, lw=1.0, label=name)
        height.plot(result.t, s["height_ref"][:, col], color="0.55", ls="--", lw=1.0, label=f"{name} reference")
        height.plot(result.t, result.uav_pos[:, int(i), 2], color=colour, lw=1.0, label=f"{name} flown")
    bank.set_ylabel("bank [deg]")
    pitch.set_ylabel("pitch [deg]")
    throttle.set_ylabel("throttle [0-1]")
    throttle.set_ylim(-0.05, 1.05)
    height.set_ylabel("height [m]")
    height.set_xlabel("time [s]")
    for ax in (bank, pitch, throttle, height):
        ax.legend(loc="upper right", fontsize=7)
    fig.suptitle("The aircraft's bank, pitch, throttle and height (JSBSim)")
    return save_figure(fig, path)


def airframe_plots(scenario: Any, result: ClosedLoopResult, folder: Path) -> list[Path]:
    """Both figures into ``folder`` when the run has the airframe log; none otherwise."""
    if "airframe" not in result.extensions:
        return []
    return [plot_acceleration(result, folder / "airframe_acceleration.png"),
            plot_states(result, folder / "airframe_states.png")]
