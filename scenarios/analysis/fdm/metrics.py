"""How the aircraft flew what the planners commanded: metrics of a JSBSim UAV's run.

Added to ``metrics.json`` by :mod:`chase.scenarios.analysis.extensions` when the run has the
airframe log (:mod:`chase.scenarios.sim.airframe_log`); per aircraft (``uavN.`` with several UAVs):

- ``acc_rms_error`` (m/s^2): the RMS over the plant steps of the error between the command the
  guidance holds (the planners' acceleration in the heading frame of its decision,
  :meth:`~chase.models.fixed_wing_autopilot.AccelerationGuidance.hold`) and the mean acceleration
  the aircraft achieved over the step in its current heading frame; its parts
  ``acc_rms_error_along``, ``_lateral`` (horizontal, to the left of the track) and ``_vertical``;
- ``bank_abs_max`` (rad) and ``bank_rms_error`` (rad, flown against the autopilot's bank command);
- ``pitch_min``, ``pitch_max`` (rad); ``throttle_mean`` and ``throttle_saturated`` (the fraction of
  samples at idle or full throttle, where the speed law has nothing left);
- ``airspeed_min``, ``airspeed_max`` (m/s): the stall margin and the top;
- ``height_error_rms``, ``height_error_max`` (m): the height against the autopilot's height
  reference, how well the altitude is held.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from chase.scenarios.sim.airframe_log import COMMAND
from chase.scenarios.sim.engine import ClosedLoopResult

SATURATED = 1e-3  # throttle within this of 0 or 1 counts as saturated


def components(a: np.ndarray, vel: np.ndarray) -> np.ndarray:
    """``(T, 3)`` accelerations ``a`` (m/s^2, ENU) along the track, to its left and up, in the heading of ``vel``
    (m/s)."""
    speed = np.hypot(vel[:, 0], vel[:, 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        t = vel[:, :2] / speed[:, None]
    return np.stack([a[:, 0] * t[:, 0] + a[:, 1] * t[:, 1], a[:, 1] * t[:, 0] - a[:, 0] * t[:, 1], a[:, 2]], axis=1)


def commanded_achieved(result: ClosedLoopResult, i: int, col: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per plant step of aircraft ``i`` (column ``col`` of the airframe log): start time (s), and the held command and
    the mean achieved acceleration along, left of and up from its track (``(T - 1, 3)``, m/s^2).

    Step ``k`` flies the command the log holds at sample ``k + 1`` (recorded after the step); its achieved mean is
    taken in the heading of the step's mean velocity.
    """
    series = result.extensions["airframe"].series
    held = np.stack([series[k][1:, col] for k in COMMAND], axis=1)
    vel = 0.5 * (result.uav_vel[:-1, i] + result.uav_vel[1:, i])
    return result.t[:-1], held, components(result.uav_acc[:-1, i], vel)


def _rms(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(x ** 2))) if x.size else float("nan")


def _aircraft(result: ClosedLoopResult, i: int, col: int) -> dict[str, float]:
    _, held, achieved = commanded_achieved(result, i, col)
    err = held - achieved
    s = {k: v[:, col] for k, v in result.extensions["airframe"].series.items()}
    throttle = s["throttle"][np.isfinite(s["throttle"])]
    return {
        "acc_rms_error": _rms(np.linalg.norm(err, axis=1)),
        **{f"acc_rms_error_{axis}": _rms(err[:, j]) for j, axis in enumerate(("along", "lateral", "vertical"))},
        "bank_abs_max": float(np.nanmax(np.abs(s["bank"]))), "bank_rms_error": _rms(s["bank"] - s["bank_cmd"]),
        "pitch_min": float(np.nanmin(s["pitch"])), "pitch_max": float(np.nanmax(s["pitch"])),
        "throttle_mean": float(np.mean(throttle)),
        "throttle_saturated": float(np.mean((throttle <= SATURATED) | (throttle >= 1.0 - SATURATED))),
        "airspeed_min": float(np.nanmin(s["airspeed"])), "airspeed_max": float(np.nanmax(s["airspeed"])),
        "height_error_rms": _rms(result.uav_pos[:, i, 2] - s["height_ref"]),
        "height_error_max": float(np.nanmax(np.abs(result.uav_pos[:, i, 2] - s["height_ref"]))),
    }


def airframe_metrics(scenario: Any, result: ClosedLoopResult) -> dict[str, float]:
    """The module's metrics of every aircraft of ``result`` (none without the airframe log)."""
    log = result.extensions.get("airframe")
    if log is None:
        return {}
    per = {int(i): _aircraft(result, int(i), col) for col, i in enumerate(log.uav_index)}
    if len(result.uav_names) == 1:
        return per[0]
    return {f"uav{i}.{k}": v for i, m in per.items() for k, v in m.items()}
