"""Metrics of a run with a ``[team]`` table (thesis chapter 6), added to ``compute_metrics``.

Per UAV ``i`` (``uavN.*``, with the extreme over the team unprefixed):

- ``frac_tracked``: fraction of the time after its first acquisition (the
  first sample at which its tracking distance lies in ``metrics.track_range``)
  that it stays in that range; ``frac_tracked_min`` over the team.
- ``solve_time_median``, ``solve_time_p90``: its controller's CPU time per
  update, s; ``update_time_mean``, ``update_time_median``, ``update_time_p90``:
  one control update of the whole team, the UAVs' solves plus the safety
  filter, CPU time (the mean is what adds up over a run).
- With ``[team.altitude]``: ``frac_alt_in_band``, the fraction of the time
  after the UAV first enters the band ``[h_c + h_min_offset, h_c +
  h_max_offset]`` (the end of the initial climb) that it stays inside it,
  ``h_c`` the mean altitude of the cluster's members; ``frac_all_in_fov``,
  the fraction of the run during which every member of the cluster is inside
  at least one UAV's camera cone (half-angle ``atan(s / (2 f_c))``,
  :mod:`chase.scenarios.team.spec`), and the same from the first such sample on
  (``frac_all_in_fov_after_acq``, ``t_all_in_fov_first``) and from the end
  of the initial climb, the last UAV's ``t_alt_band_first``
  (``frac_all_in_fov_after_climb``).
- With a multi-target altitude cost (6.20) logged: ``uavN.alt_cost_median``,
  the median of its ``J_h`` over the updates (dimensionless); ``alt_cost_lens_order``,
  the fraction of the pairs of UAVs with different focal lengths in which the
  longer lens has the lower median ``J_h`` (1: every pair in the order of
  thesis Fig. 6.9, 0: every pair reversed); ``alt_cost_lens_share``, the median
  over the updates and UAVs of ``J_x / (J_x + J_rho) = J_x / (2 J_h)``, the
  fraction of ``J_h`` that the lens can change (``J_rho`` does not depend on
  it; 0 to 1).
- With ``[team.assignment]``: ``breakaway_*`` of the first break-away: when it
  was assigned and to which UAV, whether that UAV was the one nearest the
  break-away target at the assignment (``breakaway_pursuer_nearest``, 1 or 0;
  3D distance), the pursuer's closest approach to it before
  it reached the facility (within ``arrive_radius``), whether that is an
  interception (within ``intercept_radius``), and the fraction of that time
  during which the other UAVs kept every remaining member of the cluster in
  view (``breakaway_frac_cluster_in_view``).
- ``min_sep_uav_target_kept``: the smallest UAV-target distance over the
  pairs the team keeps apart (every pair but a pursuer and the target it
  intercepts).
- The safety filter: how often it changed a command (``filter_frac_changed``,
  which includes projections onto the acceleration box and speed band) and
  how often a separation row was active (``filter_frac_separating``), the
  largest change and slack;
  the largest applied acceleration norm ``uav_acc_norm_max``; mean hull area
  and equivalent diameter of the cluster.

Fractions count samples ``0 .. T-2`` as holding for ``dt_sim`` each (as
:mod:`chase.scenarios.analysis.metrics`).
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from chase.scenarios.analysis.metrics import tracking_distance
from chase.scenarios.config.scenario import MetricParams
from chase.scenarios.sim.engine import ClosedLoopResult

# A filter change below this (m/s^2) is numerical noise, not an intervention.
_CHANGED = 1e-6


def _fraction_after_first(mask: np.ndarray, t: np.ndarray) -> tuple[float, float]:
    """Fraction of samples ``first .. T-2`` where ``mask`` holds, and the time of the first; NaN if never."""
    held = np.flatnonzero(mask[:-1])
    if held.size == 0:
        return math.nan, math.nan
    first = held[0]
    return float(np.count_nonzero(mask[first:-1])) / (len(mask) - 1 - first), float(t[first])


def _fraction_from(mask: np.ndarray, t: np.ndarray, t0: float) -> float:
    """Fraction of samples ``t >= t0`` up to ``T-2`` where ``mask`` holds; NaN if ``t0`` is NaN or too late."""
    start = np.flatnonzero(t[:-1] >= t0)
    if math.isnan(t0) or start.size == 0:
        return math.nan
    return float(np.count_nonzero(mask[start[0]:-1])) / (len(mask) - 1 - start[0])


def _quantiles(prefix: str, x: np.ndarray) -> dict[str, float]:
    x = x[np.isfinite(x)]
    if x.size == 0:
        return {}
    return {f"{prefix}_median": float(np.median(x)), f"{prefix}_p90": float(np.percentile(x, 90))}


def cluster_members(result: ClosedLoopResult) -> np.ndarray:
    """``(T, Nq)`` bool: the targets tracked as the cluster (active, not the one being pursued)."""
    members = result.target_active.copy()
    pursued = result.extensions["team"].pursued
    rows = np.flatnonzero(pursued >= 0)
    members[rows, pursued[rows]] = False
    return members


def in_camera_view(result: ClosedLoopResult) -> np.ndarray:
    """``(T, Nu, Nq)`` bool: target ``j`` inside UAV ``i``'s camera cone."""
    rel = result.target_pos[:, None, :, :] - result.uav_pos[:, :, None, :]
    below = -rel[..., 2]
    horizontal = np.linalg.norm(rel[..., :2], axis=3)
    tan = np.tan(result.extensions["team"].fov_half_angles)[None, :, None]
    return (below > 0) & (horizontal <= below * tan)


def _all_seen(view: np.ndarray, members: np.ndarray, viewers: np.ndarray) -> np.ndarray:
    """``(T,)``: every member seen by at least one viewer (vacuous without members)."""
    seen = view[:, viewers, :].any(axis=1)
    return np.all(seen | ~members, axis=1)


def _altitude(result: ClosedLoopResult, members: np.ndarray) -> dict[str, float]:
    out: dict[str, float] = {}
    z = np.where(members, result.target_pos[..., 2], np.nan)
    has = members.any(axis=1)
    h_c = np.full(len(result.t), np.nan)
    h_c[has] = np.nanmean(z[has], axis=1)
    lo, hi = h_c + result.extensions["team"].band[0], h_c + result.extensions["team"].band[1]
    fracs, firsts = [], []
    for i in range(len(result.uav_names)):
        zi = result.uav_pos[:, i, 2]
        frac, first = _fraction_after_first(has & (zi >= lo) & (zi <= hi), result.t)
        out[f"uav{i}.frac_alt_in_band"], out[f"uav{i}.t_alt_band_first"] = frac, first
        fracs.append(frac)
        firsts.append(first)
    out["frac_alt_in_band_min"] = float(np.min(fracs))
    view = in_camera_view(result)
    every = _all_seen(view, members, np.arange(len(result.uav_names))) & has
    out["frac_all_in_fov"] = float(np.count_nonzero(every[:-1])) / (len(every) - 1)
    out["frac_all_in_fov_after_acq"], out["t_all_in_fov_first"] = _fraction_after_first(every, result.t)
    out["frac_all_in_fov_after_climb"] = _fraction_from(every, result.t, float(np.max(firsts)))
    return out


def lens_cost_order(focal_lengths: np.ndarray, cost: np.ndarray) -> float:
    """Fraction of the UAV pairs with different ``focal_lengths`` (m) whose longer lens has the lower median of
    ``cost`` ``(T, Nu)`` over its finite samples; NaN without such a pair (module docstring)."""
    med = [float(np.median(c[np.isfinite(c)])) if np.isfinite(c).any() else math.nan for c in np.asarray(cost).T]
    pairs = ordered = 0
    for i in range(len(med)):
        for j in range(len(med)):
            if focal_lengths[i] > focal_lengths[j] and np.isfinite(med[i]) and np.isfinite(med[j]):
                pairs += 1
                ordered += med[i] < med[j]
    return ordered / pairs if pairs else math.nan


def lens_cost_share(cost_x: np.ndarray, cost: np.ndarray) -> float:
    """Median of ``J_x / (2 J_h)`` over the samples where both are finite and ``J_h > 0``; NaN if none."""
    ok = np.isfinite(cost_x) & np.isfinite(cost) & (cost > 0)
    return float(np.median(cost_x[ok] / (2.0 * cost[ok]))) if ok.any() else math.nan


def _altitude_cost(result: ClosedLoopResult) -> dict[str, float]:
    team = result.extensions["team"]
    out = {f"uav{i}.alt_cost_median": float(np.nanmedian(c)) for i, c in enumerate(team.alt_cost.T)
           if np.isfinite(c).any()}
    out["alt_cost_lens_order"] = lens_cost_order(team.focal_lengths, team.alt_cost)
    out["alt_cost_lens_share"] = lens_cost_share(team.alt_cost_x, team.alt_cost)
    return out


def nearest_uav(uav_pos: np.ndarray, target_pos: np.ndarray) -> int:
    """Index of the UAV of ``uav_pos`` ``(Nu, 3)`` nearest ``target_pos`` ``(3,)`` (3D distance, m)."""
    return int(np.argmin(np.linalg.norm(np.asarray(uav_pos) - np.asarray(target_pos), axis=1)))


def _breakaway(result: ClosedLoopResult, members: np.ndarray) -> dict[str, float]:
    team = result.extensions["team"]
    assigned = np.flatnonzero(team.pursued >= 0)
    if assigned.size == 0:
        return {"breakaway_detected": 0, "breakaway_intercepted": 0}
    k0 = int(assigned[0])
    b, a = int(team.pursued[k0]), int(team.pursuer[k0])
    to_facility = np.linalg.norm(result.target_pos[:, b] - team.facility, axis=1)
    arrived = np.flatnonzero((np.arange(len(result.t)) >= k0) & (to_facility <= float(team.arrive_radius)))
    k1 = int(arrived[0]) if arrived.size else len(result.t) - 1
    gap = np.linalg.norm(result.uav_pos[k0:k1 + 1, a] - result.target_pos[k0:k1 + 1, b], axis=1)
    close = np.flatnonzero(gap <= float(team.intercept_radius))
    others = np.array([i for i in range(len(result.uav_names)) if i != a], dtype=int)
    seen = _all_seen(in_camera_view(result)[k0:k1 + 1], members[k0:k1 + 1], others)
    return {
        "breakaway_detected": 1, "breakaway_target": b, "breakaway_uav": a,
        "breakaway_t_assign": float(result.t[k0]),
        "breakaway_pursuer_nearest": int(nearest_uav(result.uav_pos[k0], result.target_pos[k0, b]) == a),
        "breakaway_t_arrive": float(result.t[k1]) if arrived.size else math.nan,
        "breakaway_min_dist": float(gap.min()),
        "breakaway_intercepted": int(close.size > 0),
        "breakaway_t_intercept": float(result.t[k0 + close[0]]) if close.size else math.nan,
        "breakaway_frac_cluster_in_view": float(np.mean(seen)),
    }


def chapter6_metrics(scenario: Any, result: ClosedLoopResult) -> dict[str, float]:
    """:func:`team_metrics` with the scenario's metric parameters (an entry of
    :mod:`chase.scenarios.analysis.extensions`)."""
    return team_metrics(result, scenario.metrics)


def team_metrics(result: ClosedLoopResult, params: MetricParams) -> dict[str, float]:
    """The chapter 6 metrics of the module docstring; empty without a team log."""
    team = result.extensions.get("team")
    if team is None:
        return {}
    out: dict[str, float] = {}
    nu = len(result.uav_names)
    lo, hi = params.track_range
    d = tracking_distance(result)
    tracked = []
    for i in range(nu):
        frac, first = _fraction_after_first(np.isfinite(d[:, i]) & (d[:, i] >= lo) & (d[:, i] <= hi), result.t)
        out[f"uav{i}.frac_tracked"], out[f"uav{i}.t_acquired"] = frac, first
        tracked.append(frac)
        out.update(_quantiles(f"uav{i}.solve_time", result.solve_time[:, i]))
    out["frac_tracked_min"] = float(np.min(tracked))
    updates = result.control_update
    cost = np.nansum(result.solve_time[updates], axis=1) + np.nan_to_num(team.filter_time[updates])
    out.update(_quantiles("update_time", cost))
    out["update_time_mean"] = float(np.mean(cost))
    out.update(_quantiles("filter_time", team.filter_time))
    change = team.filter_change[updates]
    if np.isfinite(change).any():
        out["filter_frac_changed"] = float(np.mean(np.nanmax(change, axis=1) > _CHANGED))
        out["filter_frac_separating"] = float(np.mean(team.filter_active[updates] > 0))
        out["filter_change_max"] = float(np.nanmax(change))
        out["filter_slack_max"] = float(np.nanmax(team.filter_slack))
    out["uav_acc_norm_max"] = float(np.nanmax(np.linalg.norm(result.uav_acc, axis=2)))
    if np.isfinite(team.cluster_area).any():
        out["cluster_area_mean"] = float(np.nanmean(team.cluster_area))
        out["cluster_diameter_mean"] = float(np.nanmean(team.cluster_diameter))
    members = cluster_members(result)
    if result.target_names:
        rel = np.linalg.norm(result.uav_pos[:, :, None] - result.target_pos[:, None, :], axis=3)
        kept = np.broadcast_to(result.target_active[:, None, :], rel.shape).copy()
        rows = np.flatnonzero(team.pursued >= 0)
        kept[rows, team.pursuer[rows], team.pursued[rows]] = False
        out["min_sep_uav_target_kept"] = float(np.where(kept, rel, np.inf).min())
    if np.all(np.isfinite(team.band)):
        out.update(_altitude(result, members))
    if np.isfinite(team.alt_cost).any():
        out.update(_altitude_cost(result))
    if np.all(np.isfinite(team.facility)):
        out.update(_breakaway(result, members))
    return out
