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
- Turns (3.9e, 3.5.2-3.5.3), over the steps: ``turn_radius_min``, the tightest
  turn ``|v_xy|^2 / |a_n|`` (m, NaN when the UAV never turns), and
  ``turn_reversals``, how often the turn changes side (sign changes of ``a_n``
  among the steps with ``|a_n| >= 0.1 m/s^2``): a sinusoidal path reverses twice a period.
- Approach (3.5.2-3.5.3): ``t_first_horiz_300``, the first time the horizontal
  distance is at most 300 m, ``horiz_dist_max_after_300`` and ``horiz_dist_mean_after_300``
  its largest and mean value afterwards, ``horiz_dist_mean`` over the run (m), and
  ``heading_sweep_after_300``, the largest turn of the UAV's heading away from its
  heading at the first approach (rad, unwrapped: a full circle is ``2 pi``).
- The nearest target's evasion (3.5.4): ``target_lateral_near_300`` and
  ``target_lateral_far_300``, its mean ``|a_n|`` (m/s^2, in its own heading frame) over
  the steps with the UAV within 300 m horizontally and beyond, and
  ``target_lateral_ratio_300``, near over far: above 1 when the target turns
  harder as the UAV closes in.
- Limits compared (3.5.1), when the UAVs fly different bank or turn-rate limits:
  ``t_first_sharp``, the first step at which a UAV banks or turns beyond the
  tightest limit any UAV of the run has (s), ``track_gap_before_sharp`` the largest
  horizontal gap between the UAVs' tracks up to it and ``track_gap_max`` over the run (m).
- Twin engagements (two UAVs, several targets): ``horiz_dist_mean_ratio``,
  ``uav0.horiz_dist_mean / uav1.horiz_dist_mean``.
- Altitude band (4.4): with ``z_d`` the law's desired altitude at each
  sample and ``h`` its band half-width, ``t_enter_band`` (first sample with
  ``|z_a - z_d| <= h``), ``band_kept`` (1 when no later sample leaves the
  band, else 0), ``alt_err_max_after_entry`` and ``alt_err_final`` (m), and
  ``t_settle_2m``, the first time after which ``|z_a - z_d| <= 2 m`` holds.
- Level-off (4.4.1): ``t_reach_2m``, the first time ``|z_a - z_d| <= 2 m``;
  ``t_level_off``, the last sample before it at the FPA limit (``|sigma| >= 0.9
  sigma_max``), where the law starts to round off its climb or descent;
  ``level_off_time``, the time between the two (s), and ``alt_err_at_level_off`` (m).
  With several UAVs, ``t_level_off_lead`` is how much earlier a UAV levels off
  than the first of the others (s, negative when later).
- Image size (4.18-4.23): ``x_si = x_sw f_c / (z_a - z_g)``: ``image_size_initial``, ``image_size_final``,
  ``image_size_des``, ``image_size_err_final`` (relative) and
  ``t_image_settle_5pct``, the first time after which the relative error stays
  within 5 %.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from chase.ocp.altitude.laws import FPAParams, ImageSizeParams
from chase.scenarios.analysis.metrics import tracking_distance
from chase.scenarios.sim.engine import ClosedLoopResult

APPROACH_RADIUS = 300.0  # m, first approach of thesis 3.5.2-3.5.3 (docs/deviations.md, "ch3-straight")
IMAGE_TOLERANCE = 0.05  # relative image-size error that counts as settled
ALTITUDE_SETTLE = 2.0  # m, altitude error that counts as settled on z_d (tells the saturated laws apart)
SPEED_FLOOR = 1e-9  # m/s, below which a heading frame is undefined
TURN_DEADBAND = 0.1  # m/s^2, normal acceleration below which a step counts as straight (turn reversals)
FPA_AT_LIMIT = 0.9  # fraction of sigma_max at which the UAV counts as flying at its FPA limit
LIMIT_TOL = 1e-9  # rad, rad/s: a bank or turn rate beyond a limit by more than this is beyond it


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


def turn_stats(vel: np.ndarray, acc: np.ndarray, deadband: float = TURN_DEADBAND) -> dict[str, float]:
    """``turn_radius_min`` (m) and ``turn_reversals`` of the steps' velocities and applied accelerations ``(T, 3)``.

    The radius of a step is ``|v_xy|^2 / |a_n|`` (3.9e bounds it below by ``r_min``); steps
    with ``a_n = 0`` fly straight. A reversal is a change of the turn's side between two
    steps with ``|a_n| >= deadband`` (m/s^2), straight steps in between being skipped.
    """
    s = np.hypot(vel[:, 0], vel[:, 1])
    a_n = (vel[:, 0] * acc[:, 1] - vel[:, 1] * acc[:, 0]) / np.maximum(s, SPEED_FLOOR)
    turning = (np.abs(a_n) > 0.0) & (s > SPEED_FLOOR)
    radius = s[turning] ** 2 / np.abs(a_n[turning])
    side = np.sign(a_n[np.abs(a_n) >= deadband])
    return {"turn_radius_min": float(radius.min()) if radius.size else math.nan,
            "turn_reversals": int(np.count_nonzero(side[1:] != side[:-1]))}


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
        heading = np.unwrap(np.arctan2(result.uav_vel[k:, i, 1], result.uav_vel[k:, i, 0]))
        out[f"t_first_horiz_{r}"] = float(result.t[k])
        out[f"horiz_dist_max_after_{r}"] = float(np.nanmax(d[k:]))
        out[f"horiz_dist_mean_after_{r}"] = float(np.nanmean(d[k:]))
        out[f"heading_sweep_after_{r}"] = float(np.max(np.abs(heading - heading[0])))
    else:
        out.update({f"t_first_horiz_{r}": math.nan, f"horiz_dist_max_after_{r}": math.nan,
                    f"horiz_dist_mean_after_{r}": math.nan, f"heading_sweep_after_{r}": math.nan})
    return out


def evasion_stats(result: ClosedLoopResult, i: int, radius: float = APPROACH_RADIUS) -> dict[str, float]:
    """Mean ``|a_n|`` of UAV ``i``'s nearest target with the UAV within ``radius`` (m) horizontally and beyond.

    ``a_n`` is the target's applied acceleration normal to its planar velocity (m/s^2),
    over the steps at which it moves; a mean over no step is NaN, and so is the ratio then.
    """
    d = horizontal_distance(result, i)[:-1]
    v = opponent_track(result, i, result.target_vel)[:-1]
    a = opponent_track(result, i, result.target_acc)[:-1]
    s = np.hypot(v[:, 0], v[:, 1])
    moving = np.isfinite(d) & (s > SPEED_FLOOR)
    a_n = np.abs(v[:, 0] * a[:, 1] - v[:, 1] * a[:, 0]) / np.maximum(s, SPEED_FLOOR)
    r = f"{radius:g}"
    near, far = a_n[moving & (d <= radius)], a_n[moving & (d > radius)]
    mean_near = float(near.mean()) if near.size else math.nan
    mean_far = float(far.mean()) if far.size else math.nan
    ratio = mean_near / mean_far if mean_far > 0 else math.nan
    return {f"target_lateral_near_{r}": mean_near, f"target_lateral_far_{r}": mean_far,
            f"target_lateral_ratio_{r}": ratio}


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
        out.update(t_enter_band=float(t[k]), band_kept=int(np.all(err[k:] <= h)),
                   alt_err_max_after_entry=float(err[k:].max()))
    else:
        out.update(t_enter_band=math.nan, band_kept=0, alt_err_max_after_entry=math.nan)
    return out


def level_off_stats(t: np.ndarray, z: np.ndarray, z_d: np.ndarray, sigma: np.ndarray,
                    sigma_max: float) -> dict[str, float]:
    """How an altitude law rounds off its climb or descent onto ``z_d`` (m), from the FPA ``sigma`` (rad).

    ``t_reach_2m`` is the first sample within 2 m of ``z_d``, ``t_level_off`` the last
    sample before it (or at it) with ``|sigma| >= 0.9 sigma_max``; NaN when the UAV never
    arrives or never flew at its limit before arriving.
    """
    err = np.abs(z - z_d)
    reach = np.flatnonzero(err <= ALTITUDE_SETTLE)
    settle = f"{ALTITUDE_SETTLE:g}m"
    out = {f"t_reach_{settle}": math.nan, "t_level_off": math.nan, "level_off_time": math.nan,
           "alt_err_at_level_off": math.nan}
    if not reach.size:
        return out
    k = int(reach[0])
    out[f"t_reach_{settle}"] = float(t[k])
    at_limit = np.flatnonzero(np.abs(sigma[:k + 1]) >= FPA_AT_LIMIT * sigma_max)
    if at_limit.size:
        j = int(at_limit[-1])
        out.update(t_level_off=float(t[j]), level_off_time=float(t[k] - t[j]), alt_err_at_level_off=float(err[j]))
    return out


def limit_stats(result: ClosedLoopResult, limits: list[tuple[float | None, float | None]],
                g: float) -> dict[str, float]:
    """Where UAVs flying different bank / turn-rate ``limits`` (rad, rad/s; ``None`` = none) part (3.5.1).

    A step is sharp when some UAV banks (``atan(a_n / g)``) or turns beyond the tightest
    limit of any UAV; the tracks' gap is the largest horizontal distance between two UAVs
    at a sample (m). Before the first sharp step the limits cannot have acted.
    """
    banks = [b for b, _ in limits if b is not None]
    rates = [r for _, r in limits if r is not None]
    bank_lim = min(banks) if banks else math.inf
    rate_lim = min(rates) if rates else math.inf
    sharp = np.zeros(len(result.t) - 1, dtype=bool)
    for i in range(len(result.uav_names)):
        m = manoeuvre(result.uav_vel[:-1, i], result.uav_acc[:-1, i], g)
        sharp |= (np.abs(m["bank"]) > bank_lim + LIMIT_TOL) | (np.abs(m["turn_rate"]) > rate_lim + LIMIT_TOL)
    xy = result.uav_pos[:, :, :2]
    gap = np.linalg.norm(xy[:, :, None] - xy[:, None, :], axis=3).max(axis=(1, 2))
    first = np.flatnonzero(sharp)
    k = int(first[0]) if first.size else len(gap) - 1
    return {"t_first_sharp": float(result.t[k]) if first.size else math.nan,
            "track_gap_before_sharp": float(gap[:k + 1].max()), "track_gap_max": float(gap.max())}


def image_size_stats(t: np.ndarray, height: np.ndarray, x_sw: float, f_c: float, h_d: float,
                     tolerance: float = IMAGE_TOLERANCE) -> dict[str, float]:
    """Image size ``x_sw f_c / height`` (4.18) against the desired ``x_sw f_c / h_d``; heights in m."""
    size = x_sw * f_c / np.where(height > 0, height, np.nan)
    desired = x_sw * f_c / h_d
    rel = np.abs(size / desired - 1.0)
    settle = settle_time(t, rel <= tolerance)
    return {"image_size_initial": float(size[0]), "image_size_final": float(size[-1]), "image_size_des": desired,
            "image_size_err_final": float(rel[-1]), f"t_image_settle_{tolerance * 100:g}pct": settle}


def _uav_metrics(scenario: Any, result: ClosedLoopResult, i: int) -> dict[str, float]:
    spec = scenario.uav[i]
    out = manoeuvre_stats(result, i, spec.params.g)
    out.update(turn_stats(result.uav_vel[:-1, i], result.uav_acc[:-1, i]))
    if not result.target_names:
        return out
    out.update(approach_stats(result, i))
    out.update(evasion_stats(result, i))
    if spec.controller.type != "minmax" or spec.controller.params.altitude.law == "none":
        return out
    alt = spec.controller.params.altitude
    z_g = opponent_track(result, i, result.target_pos)[:, 2]
    z_a = result.uav_pos[:, i, 2]
    z_d = alt.desired_altitude(z_g)
    out.update(band_stats(result.t, z_a, z_d, alt.band))
    sigma_max = next(s for s in (alt.sigma_max, spec.params.sigma_max, FPAParams().sigma_max) if s is not None)
    sigma = manoeuvre(result.uav_vel[:, i], np.zeros_like(result.uav_vel[:, i]), spec.params.g)["fpa"]
    out.update(level_off_stats(result.t, z_a, z_d, sigma, sigma_max))
    if alt.law == "image_size":
        camera = ImageSizeParams(**{k: getattr(alt, k) for k in ("x_sw", "f_c", "h_d") if getattr(alt, k) is not None})
        out.update(image_size_stats(result.t, z_a - z_g, camera.x_sw, camera.f_c, camera.h_d))
    return out


def chapter_metrics(scenario: Any, result: ClosedLoopResult) -> dict[str, float]:
    """The chapter 3-4 metrics of every UAV of ``scenario`` (see the module docstring)."""
    per = [_uav_metrics(scenario, result, i) for i in range(len(result.uav_names))]
    if len(per) == 1:
        return per[0]
    for i, p in enumerate(per):
        if "t_level_off" in p:
            others = [q.get("t_level_off", math.nan) for j, q in enumerate(per) if j != i]
            first = min((x for x in others if not math.isnan(x)), default=math.nan)
            p["t_level_off_lead"] = first - p["t_level_off"]
    out = {f"uav{i}.{k}": v for i, p in enumerate(per) for k, v in p.items()}
    limits = [(getattr(u.params, "bank_max", None), getattr(u.params, "turn_rate_max", None)) for u in scenario.uav]
    if len(set(limits)) > 1:
        out.update(limit_stats(result, limits, scenario.uav[0].params.g))
    if len(per) == 2 and len(result.target_names) > 1 and per[1].get("horiz_dist_mean", 0.0) > 0.0:
        out["horiz_dist_mean_ratio"] = per[0]["horiz_dist_mean"] / per[1]["horiz_dist_mean"]
    return out
