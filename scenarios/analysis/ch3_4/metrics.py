"""Chapter 3-4 metrics of a closed-loop run: manoeuvre load, approach, altitude band, image size.

Pure numpy on the log of a :class:`~chase.scenarios.sim.engine.ClosedLoopResult`, so they
hold for any controller; :func:`chapter_metrics` picks the ones a scenario's
controllers make meaningful. Each UAV is measured against its nearest active
target (3D distance, as :func:`chase.scenarios.analysis.metrics.tracking_distance`). Per-UAV
keys carry the engine's ``uavN.`` prefix when there are several UAVs.

- Manoeuvre (thesis 3.10-3.11), from the applied acceleration ``u_k`` on
  ``[t_k, t_k+1)`` and the velocity ``v_k`` at its start: normal acceleration
  ``a_n = (v_x u_y - v_y u_x)/|v_xy|``, bank angle ``atan(a_n / g)`` of the
  coordinated turn, turn rate ``a_n / |v_xy|``, flight-path angle
  ``atan2(v_z, |v_xy|)``: ``bank_max``, ``turn_rate_max``, ``fpa_max`` (rad, rad/s).
- Approach (3.5.2-3.5.3): ``t_first_horiz_300``, the first time the horizontal
  distance is at most 300 m, ``horiz_dist_max_after_300`` its largest value
  afterwards, and ``horiz_dist_mean`` over the run (m).
- Altitude band (4.4): with ``z_d`` the law's desired altitude at each
  sample and ``h`` its band half-width, ``t_enter_band`` (first sample with
  ``|z_a - z_d| <= h``), ``band_kept`` (1 when no later sample leaves the
  band, else 0), ``alt_err_max_after_entry`` and ``alt_err_final`` (m), and
  ``t_settle_2m``, the first time after which ``|z_a - z_d| <= 2 m`` holds.
- Image size (4.18-4.23): ``x_si = x_sw f_c / (z_a - z_g)``: ``image_size_final``,
  ``image_size_des``, ``image_size_err_final`` (relative) and
  ``t_image_settle_5pct``, the first time after which the relative error stays
  within 5 %.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from chase.ocp.altitude.laws import ImageSizeParams
from chase.scenarios.analysis.metrics import tracking_distance
from chase.scenarios.sim.engine import ClosedLoopResult

APPROACH_RADIUS = 300.0  # m, first approach of thesis 3.5.2-3.5.3 (docs/deviations.md, "ch3-straight")
IMAGE_TOLERANCE = 0.05  # relative image-size error that counts as settled
ALTITUDE_SETTLE = 2.0  # m, altitude error that counts as settled on z_d (tells the saturated laws apart)
SPEED_FLOOR = 1e-9  # m/s, below which a heading frame is undefined


def nearest_target(result: ClosedLoopResult) -> np.ndarray:
    """``(T, Nu)`` index of each UAV's nearest active target (-1 when none is active)."""
    d = np.linalg.norm(result.uav_pos[:, :, None, :] - result.target_pos[:, None, :, :], axis=3)
    d = np.where(result.target_active[:, None, :], d, np.inf)
    j = np.argmin(d, axis=2) if d.shape[2] else np.zeros(d.shape[:2], dtype=int)
    return np.where(np.isfinite(tracking_distance(result)), j, -1)


def opponent_track(result: ClosedLoopResult, i: int, array: np.ndarray) -> np.ndarray:
    """``(T, 3)`` rows of ``array`` (a ``(T, Nq, 3)`` target log) at UAV ``i``'s nearest target (NaN when none)."""
    j = nearest_target(result)[:, i]
    out = array[np.arange(len(j)), np.maximum(j, 0)].copy()
    out[j < 0] = np.nan
    return out


def manoeuvre(vel: np.ndarray, acc: np.ndarray, g: float) -> dict[str, np.ndarray]:
    """Per-sample ``a_n``, ``bank``, ``turn_rate`` and ``fpa`` of velocities and applied accelerations ``(T, 3)``."""
    s = np.maximum(np.hypot(vel[:, 0], vel[:, 1]), SPEED_FLOOR)
    a_n = (vel[:, 0] * acc[:, 1] - vel[:, 1] * acc[:, 0]) / s
    return {"a_n": a_n, "bank": np.arctan(a_n / g), "turn_rate": a_n / s,
            "fpa": np.arctan2(vel[:, 2], np.hypot(vel[:, 0], vel[:, 1]))}


def manoeuvre_stats(result: ClosedLoopResult, i: int, g: float) -> dict[str, float]:
    """``bank_max``, ``turn_rate_max`` (over the steps) and ``fpa_max`` (over the samples) of UAV ``i``."""
    m = manoeuvre(result.uav_vel[:-1, i], result.uav_acc[:-1, i], g)
    fpa = manoeuvre(result.uav_vel[:, i], np.zeros_like(result.uav_vel[:, i]), g)["fpa"]
    return {"bank_max": float(np.max(np.abs(m["bank"]))), "turn_rate_max": float(np.max(np.abs(m["turn_rate"]))),
            "fpa_max": float(np.max(np.abs(fpa)))}


def horizontal_distance(result: ClosedLoopResult, i: int) -> np.ndarray:
    """``(T,)`` horizontal distance from UAV ``i`` to its nearest active target, m."""
    q = opponent_track(result, i, result.target_pos)
    return np.hypot(*(result.uav_pos[:, i, :2] - q[:, :2]).T)


def approach_stats(result: ClosedLoopResult, i: int, radius: float = APPROACH_RADIUS) -> dict[str, float]:
    """First approach within ``radius`` (m) and the largest horizontal distance afterwards."""
    d = horizontal_distance(result, i)
    r = f"{radius:g}"
    out = {"horiz_dist_mean": float(np.nanmean(d))}
    inside = np.flatnonzero(d <= radius)
    if inside.size:
        k = int(inside[0])
        out[f"t_first_horiz_{r}"] = float(result.t[k])
        out[f"horiz_dist_max_after_{r}"] = float(np.nanmax(d[k:]))
        out[f"horiz_dist_mean_after_{r}"] = float(np.nanmean(d[k:]))
    else:
        out.update({f"t_first_horiz_{r}": math.nan, f"horiz_dist_max_after_{r}": math.nan,
                    f"horiz_dist_mean_after_{r}": math.nan})
    return out


def settle_time(t: np.ndarray, within: np.ndarray) -> float:
    """The first time after which ``within`` holds at every sample (NaN if it does not hold at the end)."""
    outside = np.flatnonzero(~within)
    if outside.size == 0:
        return float(t[0])
    return float(t[outside[-1] + 1]) if outside[-1] + 1 < len(t) else math.nan


def band_stats(t: np.ndarray, z: np.ndarray, z_d: np.ndarray, h: float) -> dict[str, float]:
    """Entry into and stay in the band ``|z - z_d| <= h`` of altitudes ``z`` against desired ``z_d`` (m)."""
    err = np.abs(z - z_d)
    inside = np.flatnonzero(err <= h)
    out = {"alt_err_final": float(err[-1]), f"t_settle_{ALTITUDE_SETTLE:g}m": settle_time(t, err <= ALTITUDE_SETTLE)}
    if inside.size:
        k = int(inside[0])
        out.update(t_enter_band=float(t[k]), band_kept=float(np.all(err[k:] <= h)),
                   alt_err_max_after_entry=float(err[k:].max()))
    else:
        out.update(t_enter_band=math.nan, band_kept=0.0, alt_err_max_after_entry=math.nan)
    return out


def image_size_stats(t: np.ndarray, height: np.ndarray, x_sw: float, f_c: float, h_d: float,
                     tolerance: float = IMAGE_TOLERANCE) -> dict[str, float]:
    """Image size ``x_sw f_c / height`` (4.18) against the desired ``x_sw f_c / h_d``; heights in m."""
    size = x_sw * f_c / np.where(height > 0, height, np.nan)
    desired = x_sw * f_c / h_d
    rel = np.abs(size / desired - 1.0)
    settle = settle_time(t, rel <= tolerance)
    return {"image_size_final": float(size[-1]), "image_size_des": desired, "image_size_err_final": float(rel[-1]),
            f"t_image_settle_{tolerance * 100:g}pct": settle}


def _uav_metrics(scenario: Any, result: ClosedLoopResult, i: int) -> dict[str, float]:
    spec = scenario.uav[i]
    out = manoeuvre_stats(result, i, spec.params.g)
    if not result.target_names:
        return out
    out.update(approach_stats(result, i))
    if spec.controller.type != "minmax" or spec.controller.params.altitude.law == "none":
        return out
    alt = spec.controller.params.altitude
    z_g = opponent_track(result, i, result.target_pos)[:, 2]
    z_a = result.uav_pos[:, i, 2]
    out.update(band_stats(result.t, z_a, alt.desired_altitude(z_g), alt.band))
    if alt.law == "image_size":
        camera = ImageSizeParams(**{k: getattr(alt, k) for k in ("x_sw", "f_c", "h_d") if getattr(alt, k) is not None})
        out.update(image_size_stats(result.t, z_a - z_g, camera.x_sw, camera.f_c, camera.h_d))
    return out


def chapter_metrics(scenario: Any, result: ClosedLoopResult) -> dict[str, float]:
    """The chapter 3-4 metrics of every UAV of ``scenario`` (see the module docstring)."""
    per = [_uav_metrics(scenario, result, i) for i in range(len(result.uav_names))]
    if len(per) == 1:
        return per[0]
    return {f"uav{i}.{k}": v for i, p in enumerate(per) for k, v in p.items()}
