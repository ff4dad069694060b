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
import re

import numpy as np

from chase.scenarios.config.scenario import MetricParams
from chase.scenarios.sim.engine import ClosedLoopResult

_UNITS_BY_UNIT: dict[str, tuple[str, ...]] = {
    # Each base name (a ``uavN.`` or ``targetN.`` prefix stripped) where it is computed; "1" is dimensionless:
    # counts, fractions, ratios, 0/1 flags, indices and text labels (termination, orders).
    "s": (
        # this module
        "duration", "time_in_range", "t_first_in_range", "time_in_fov", "solve_time_median", "solve_time_p90",
        "solve_time_max", "solve_time_total",
        # ch3_4.metrics (the parametrised t_* names are in _UNIT_PATTERNS)
        "t_enter_band", "t_level_off", "level_off_time", "t_first_sharp", "t_level_off_lead",
        # ch5.metrics
        "time_out_of_range", "wind_score", "wind_score_gust",
        # ch6.metrics (update_time_*: one team update's CPU time; filter_time_*: the safety filter's)
        "t_acquired", "update_time_mean", "update_time_median", "update_time_p90", "filter_time_median",
        "filter_time_p90", "t_alt_band_first", "t_all_in_fov_first", "breakaway_t_assign", "breakaway_t_arrive",
        "breakaway_t_intercept",
        # ch7.run_files
        "t_tot", "t_neutralised", "t_mission",
    ),
    "m": (
        "dist_mean", "dist_median", "dist_std", "dist_min", "dist_max", "dist_p90", "dist_final", "path_length",
        "min_sep_uav_uav", "min_sep_uav_target",
        "turn_radius_min", "horiz_dist_mean", "alt_err_final", "alt_err_max_after_entry", "alt_err_at_level_off",
        "track_gap_before_sharp", "track_gap_max",
        # image size x_sw f_c / height (4.18): m m / m
        "image_size_initial", "image_size_final", "image_size_des",
        "height_above_min", "alt_dip", "target_descent", "path_rms_error", "path_max_error",
        "min_sep_uav_target_kept", "cluster_diameter_mean", "breakaway_min_dist",
        "s_utot", "s_qtot", "d_rel", "facility_dist_min", "net_hit_range_max", "net_miss_distance_min",
        "net_miss_distance_mean", "net_miss_distance_max",
        "net_miss_distances",  # comma-separated text of distances in m
        "height_error_rms", "height_error_max",
    ),
    "m s": ("dist_area",),  # trapezoidal integral of the distance over time
    "m^2": ("cluster_area_mean",),
    "m/s": ("speed_max", "airspeed_min", "airspeed_max"),
    "m/s^2": ("filter_change_max", "filter_slack_max", "uav_acc_norm_max", "acc_rms_error", "acc_rms_error_along",
              "acc_rms_error_lateral", "acc_rms_error_vertical"),
    "m^2/s^3": ("control_effort",),  # sum |u_k|^2 dt
    "rad": ("bank_max", "fpa_max", "bank_abs_max", "bank_rms_error", "pitch_min", "pitch_max"),
    "rad/s": ("turn_rate_max",),
    "J/kg": ("thesis_energy", "thesis_energy_mean"),  # (5.30)-(5.34), work per unit mass
    "1/s": ("p_met",),  # (7.20e) s_utot / (eps_f t_tot d_rel)
    "1": (
        "termination", "steps", "events_capture", "events_neutralised", "events_collision", "events_leave_arena",
        "frac_in_range", "solver_solves", "solver_failures", "failures_unsuccessful", "failures_exceptions",
        "failures_nonfinite", "failures_timeouts", "fallback_previous_plan", "fallback_reference",
        "fallback_safe_hold", "fallbacks",
        "turn_reversals", "band_kept", "image_size_err_final", "horiz_dist_mean_ratio",
        "thesis_score", "frac_in_fov", "dist_undulations", "safety_activations", "adaptive_updates",
        "frac_tracked", "frac_tracked_min", "filter_frac_changed", "filter_frac_separating", "frac_alt_in_band",
        "frac_alt_in_band_min", "frac_all_in_fov", "frac_all_in_fov_after_acq", "frac_all_in_fov_after_climb",
        "alt_cost_median", "alt_cost_lens_order", "alt_cost_lens_share", "breakaway_detected", "breakaway_target",
        "breakaway_uav", "breakaway_pursuer_nearest", "breakaway_intercepted", "breakaway_frac_cluster_in_view",
        "eps_f", "mission_complete", "duration_capped", "targets_neutralised", "targets_reached_facility",
        "selection_order", "neutralised_order", "neutralised_by", "neutralised_in_order", "net_launches",
        "net_hits", "net_misses", "net_success_rate", "throttle_mean", "throttle_saturated",
    ),
}
UNITS: dict[str, str] = {name: u for u, names in _UNITS_BY_UNIT.items() for name in names}
"""Metric base name -> SI unit, the one table every output's units come from (``"1"``: dimensionless)."""

# Names that carry a parameter of their computation (chapter 3-4: the approach radius in m, the settle
# tolerance in m or percent): the value is in the unit of the family, whatever the parameter.
_UNIT_PATTERNS: tuple[tuple[re.Pattern[str], str], ...] = (
    (re.compile(r"(t_first_horiz|t_settle|t_reach|t_image_settle)_[0-9.]+(m|pct)?"), "s"),
    (re.compile(r"horiz_dist_(max|mean)_after_[0-9.]+"), "m"),
    (re.compile(r"heading_sweep_after_[0-9.]+"), "rad"),
    (re.compile(r"target_lateral_(near|far)_[0-9.]+"), "m/s^2"),
    (re.compile(r"target_lateral_ratio_[0-9.]+"), "1"),
)
_PREFIX = re.compile(r"^(uav|target)\d+\.")


def unit(name: str) -> str | None:
    """The SI unit of metric ``name`` from :data:`UNITS` (``"1"``: dimensionless); ``None`` for a metric chase
    does not define (a plug-in layer's counter, a test's runner).

    A ``uavN.`` or ``targetN.`` prefix is the agent, not the quantity: the unit is its base name's.
    """
    base = _PREFIX.sub("", name)
    if base in UNITS:
        return UNITS[base]
    return next((u for pattern, u in _UNIT_PATTERNS if pattern.fullmatch(base)), None)


def label_unit(name: str) -> str:
    """:func:`unit` for an axis label or a table column: blank for a dimensionless or undefined metric."""
    u = unit(name)
    return "" if u in (None, "1") else u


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
