"""Metrics of a closed-loop run that need no chapter-specific controller.

A flat dict ``name -> number or string``; names without a prefix aggregate
over all UAVs, ``uavN.*`` keys give each UAV when there are several. The
tracking distance of a UAV at a sample is its distance to the nearest active
target (m). Time integrals treat sample ``k`` as holding on ``[t_k, t_{k+1})``,
which is exact for the piecewise-constant accelerations, so
``control_effort = sum |u_k|^2 dt``; the area under the distance (thesis 5.9,
the Monte Carlo histograms of Figs. 5.3-5.5) is the trapezoidal
``integral d dt`` in m s.
"""
from __future__ import annotations

import math

import numpy as np

from chase.scenarios.config.scenario import MetricParams
from chase.scenarios.sim.engine import ClosedLoopResult

UNITS = {
    "duration_capped": "",  # a 0/1 flag (chase.scenarios.analysis.ch7.run_files), before "duration"
    "dist_undulations": "",  # a count, before "dist"
    "duration": "s", "dist_area": "m s", "dist": "m", "time": "s", "t_first": "s", "min_sep": "m",
    "control_effort": "m^2/s^3", "path_length": "m", "solve_time": "s",
    "thesis_energy": "J/kg", "wind_score": "s", "path_rms_error": "m", "path_max_error": "m",
    "speed_max": "m/s", "height_above": "m", "alt_dip": "m", "target_descent": "m",
    # chapter 3-4 (chase.scenarios.analysis.ch3_4.metrics)
    "t_": "s", "level_off_time": "s", "horiz_dist_mean_ratio": "", "horiz_dist": "m", "heading_sweep": "rad",
    "bank": "rad", "turn_rate": "rad/s", "turn_radius": "m", "fpa": "rad", "alt_err": "m", "track_gap": "m",
    "target_lateral_ratio": "", "target_lateral": "m/s^2", "image_size_err": "", "image_size": "m",
}


def unit(name: str) -> str:
    """The unit of metric ``name`` ('' for counts and ratios); the first matching prefix of ``UNITS`` wins."""
    base = name.split(".")[-1]
    if base.startswith("frac"):
        return ""
    return next((u for prefix, u in UNITS.items() if base.startswith(prefix)), "")


def tracking_distance(result: ClosedLoopResult) -> np.ndarray:
    """``(T, Nu)`` distance from each UAV to its nearest active target, m (NaN when none is active)."""
    d = np.linalg.norm(result.uav_pos[:, :, None, :] - result.target_pos[:, None, :, :], axis=3)
    d = np.where(result.target_active[:, None, :], d, np.inf)
    nearest = d.min(axis=2, initial=np.inf)
    return np.where(np.isfinite(nearest), nearest, np.nan)


def in_field_of_view(result: ClosedLoopResult, half_angle: float) -> np.ndarray:
    """``(T, Nu)`` whether an active target lies in the UAV's nadir cone of ``half_angle`` rad."""
    rel = result.target_pos[:, None, :, :] - result.uav_pos[:, :, None, :]
    horizontal = np.linalg.norm(rel[..., :2], axis=3)
    below = -rel[..., 2]
    seen = (below > 0) & (horizontal <= below * math.tan(half_angle)) & result.target_active[:, None, :]
    return seen.any(axis=2)


def _holding(mask: np.ndarray, dt: float) -> float:
    """Time a per-sample condition held, counting samples ``0 .. T-2`` (s)."""
    return float(np.count_nonzero(mask[:-1])) * dt


def _distance_stats(d: np.ndarray, t: np.ndarray, dt: float, band: tuple[float, float]) -> dict[str, float]:
    """Statistics of one UAV's tracking distance; NaN samples (no active target) are left out."""
    valid = np.isfinite(d)
    if not valid.any():
        return {}
    dv, tv = d[valid], t[valid]
    inside = valid & (d >= band[0]) & (d <= band[1])
    first = np.flatnonzero(inside)
    return {
        "dist_mean": float(dv.mean()),
        "dist_median": float(np.median(dv)),
        "dist_std": float(dv.std()),
        "dist_min": float(dv.min()),
        "dist_max": float(dv.max()),
        "dist_p90": float(np.percentile(dv, 90)),
        "dist_final": float(dv[-1]),
        "dist_area": float(0.5 * np.sum((dv[1:] + dv[:-1]) * np.diff(tv))),
        "time_in_range": _holding(inside, dt),
        "frac_in_range": _holding(inside, dt) / max(t[-1] - t[0], dt),
        "t_first_in_range": float(t[first[0]]) if first.size else math.nan,
    }


def _per_uav(result: ClosedLoopResult, i: int, params: MetricParams, d: np.ndarray,
             fov: np.ndarray) -> dict[str, float]:
    dt = result.dt_sim
    out = _distance_stats(d[:, i], result.t, dt, params.track_range)
    out["time_in_fov"] = _holding(fov[:, i], dt)
    out["control_effort"] = float(np.sum(result.uav_acc[:-1, i] ** 2) * dt)
    out["path_length"] = _path_length(result.uav_pos[:, i])
    return out


def _path_length(p: np.ndarray) -> float:
    """Polyline length of a ``(T, 3)`` track, m."""
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


_SOLVER_KEYS = {
    "solves": "solver_solves", "failures": "solver_failures", "unsuccessful": "failures_unsuccessful",
    "exceptions": "failures_exceptions", "nonfinite": "failures_nonfinite", "timeouts": "failures_timeouts",
    "previous_plan": "fallback_previous_plan", "reference": "fallback_reference",
    "safe_hold": "fallback_safe_hold", "fallbacks": "fallbacks",
}


def _solver(result: ClosedLoopResult) -> dict[str, float]:
    """Solve-time quantiles and sum (``solve_time_total``, s) over every controller solve of every UAV, and the
    summed counters."""
    times = result.solve_time[np.isfinite(result.solve_time)]
    out: dict[str, float] = {}
    if times.size:
        out.update(solve_time_median=float(np.median(times)), solve_time_p90=float(np.percentile(times, 90)),
                   solve_time_max=float(times.max()), solve_time_total=float(times.sum()))
    for stats in result.stats:
        for key, value in stats.as_dict().items():
            out[_SOLVER_KEYS[key]] = out.get(_SOLVER_KEYS[key], 0) + value
    return out


def _aggregate(key: str, values: list[float]) -> float:
    """Over UAVs: the extreme for minima, maxima and first times, else the mean."""
    if key in ("dist_min", "t_first_in_range"):
        return float(np.nanmin(values)) if not np.all(np.isnan(values)) else math.nan
    if key == "dist_max":
        return float(np.max(values))
    return float(np.mean(values))


def compute_metrics(result: ClosedLoopResult, params: MetricParams, *,
                    uav_separation: bool = True) -> dict[str, float | int | str]:
    """All generic metrics of ``result`` as a flat dict (see the module docstring).

    Per-UAV quantities aggregate over UAVs by :func:`_aggregate`; with several
    UAVs each also appears as ``uavN.<name>``; ``targetN.path_length`` per target.
    ``min_sep_uav_uav`` (m) is left out with ``uav_separation=False``: UAVs that
    fly independent engagements on one time axis (``[events] collision_radius =
    "none"``, ch4-fpa-options) have no separation to report.
    A run's chapter metrics are added by :func:`chase.scenarios.analysis.extensions.run_metrics`.
    """
    d = tracking_distance(result)
    fov = in_field_of_view(result, params.fov_half_angle)
    nu = len(result.uav_names)
    out: dict[str, float | int | str] = {
        "termination": result.termination,
        "duration": float(result.t[-1] - result.t[0]),
        "steps": int(len(result.t) - 1),
    }
    for kind in ("capture", "neutralised", "collision", "leave_arena"):
        out[f"events_{kind}"] = sum(e.kind == kind for e in result.events)
    per = [_per_uav(result, i, params, d, fov) for i in range(nu)]
    for key in per[0]:
        out[key] = _aggregate(key, [p[key] for p in per])
    if nu > 1:
        for i, p in enumerate(per):
            out.update({f"uav{i}.{k}": v for k, v in p.items()})
    if nu > 1 and uav_separation:
        sep = np.linalg.norm(result.uav_pos[:, :, None] - result.uav_pos[:, None, :], axis=3)
        sep[:, np.arange(nu), np.arange(nu)] = np.inf
        out["min_sep_uav_uav"] = float(sep.min())
    if result.target_names:
        rel = np.linalg.norm(result.uav_pos[:, :, None] - result.target_pos[:, None, :], axis=3)
        out["min_sep_uav_target"] = float(np.where(result.target_active[:, None, :], rel, np.inf).min())
        for j in range(len(result.target_names)):
            out[f"target{j}.path_length"] = _path_length(result.target_pos[:, j])
    out.update(_solver(result))
    return out
