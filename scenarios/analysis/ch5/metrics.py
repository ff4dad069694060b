"""Chapter 5 metrics of a closed-loop run: the thesis' indices, the layers' counters, path errors.

Added to ``metrics.json`` (and to every Monte Carlo run) by
:mod:`chase.scenarios.analysis.extensions` for each fixed-wing UAV against its nearest
active target (keys carry ``uavN.`` with several UAVs):

- ``thesis_energy`` and ``thesis_energy_mean`` (J/kg): (5.30)-(5.34) as read
  in :func:`chase.scenarios.analysis.ch5.indices.thesis_energy`, the total per-sample sum
  and its mean, with ``v_max`` the airframe's top speed and ``u_max`` its
  largest acceleration bound, ``max |ux|, |uy|, |uz|``;
- ``thesis_score`` (5.35, averaged per step, in [0, 1]);
- ``wind_score`` (5.36, s) over the whole run and, with a ``[wind]`` gust,
  ``wind_score_gust`` over the gust window extended by :data:`WIND_RECOVERY`;
- ``time_out_of_range`` (s): how long the target was outside the tracking
  band ``[metrics] track_range`` (the complement of the engine's
  ``time_in_range``);
- ``safety_activations`` and ``adaptive_updates``: the counters of the
  safety and adaptive layers (0 without the layer);
- the pursuit of 5.8 (Figs. 5.6-5.13), from the logged tracks
  (:func:`pursuit_stats`): ``speed_max`` (m/s), the UAV's largest speed;
  ``frac_in_fov``, the fraction of the run's steps with the target in the
  nadir cone of ``[metrics] fov_half_angle`` (the engine's ``time_in_fov``
  over the duration); ``height_above_min`` (m), the least height of the UAV
  above the target, ``z_a - z_q``; ``alt_dip`` (m), how far the UAV descends
  from its start before it climbs back, ``min(z_a(0) - min z_a, z_a(end) -
  min z_a)`` (0 when it never descends, or never climbs after its lowest
  point); ``target_descent`` (m), the target's largest drop below the
  highest altitude it has reached so far (0 for a target that only climbs);
  ``dist_undulations``, how often the 3D range rises by at least
  :data:`UNDULATION` above its last low and falls back by as much (an
  undulating relative distance: the target opens the range, the UAV closes it);
- per target on a predefined path or Z manoeuvre (``targetJ.``):
  ``path_rms_error`` and ``path_max_error`` (m), the flown position against
  the reference at every sample.

The area under the relative distance (5.9), the control effort and the path
lengths are the engine's own ``dist_area``, ``control_effort`` and
``path_length`` (:mod:`chase.scenarios.analysis.metrics`).
"""
from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from chase.models.params import FixedWingParams
from chase.scenarios.analysis.ch3_4.metrics import opponent_track
from chase.scenarios.analysis.ch5.indices import thesis_energy, thesis_score, wind_score
from chase.scenarios.analysis.metrics import in_field_of_view, tracking_distance
from chase.scenarios.evaders import PathFollowing, predefined_path, z_manoeuvre
from chase.scenarios.sim.engine import ClosedLoopResult

WIND_RECOVERY = 10.0  # s after the gust counted by wind_score_gust: the tracker's recovery (5.7.3)
UNDULATION = 5.0  # m, rise and fall of the range that count as one undulation: half the 10 m desired height
# Per behaviour type with a reference path, the behaviour built from its params (each type its own params).
_REFERENCES: dict[str, Callable[[Any], PathFollowing]] = {"predefined_path": predefined_path,
                                                         "z_manoeuvre": z_manoeuvre}


def _applies(scenario: Any, result: ClosedLoopResult) -> bool:
    """Fixed-wing UAVs (a speed band and an acceleration box) and at least one target."""
    return bool(result.target_names) and all(isinstance(s.params, FixedWingParams) for s in scenario.uav)


def _uav(scenario: Any, result: ClosedLoopResult, i: int) -> dict[str, float]:
    air = scenario.uav[i].params
    u_max = max(abs(b) for box in (air.ux, air.uy, air.uz) for b in box)
    d = tracking_distance(result)[:, i]
    valid = np.isfinite(d)
    lo, hi = scenario.metrics.track_range
    out_of_range = valid & ((d < lo) | (d > hi))
    out: dict[str, float] = {"time_out_of_range": float(np.count_nonzero(out_of_range[:-1])) * result.dt_sim}
    if np.count_nonzero(valid) < 2:
        return out
    x_a, v_a = result.uav_pos[valid, i], result.uav_vel[valid, i]
    x_q, t = opponent_track(result, i, result.target_pos)[valid], result.t[valid]
    energy = thesis_energy(x_a, v_a, x_q, v_max=air.v_max, u_max=u_max)
    out.update(pursuit_stats(t, x_a, v_a, x_q, in_field_of_view(result, scenario.metrics.fov_half_angle)[valid, i]))
    out.update(thesis_energy=energy.total, thesis_energy_mean=energy.mean,
               thesis_score=thesis_score(x_a, v_a, x_q, v_max=air.v_max),
               wind_score=wind_score(t, x_a, v_a, x_q))
    if scenario.wind is not None:
        t0 = scenario.wind.t_start
        window = (t0, min(t0 + scenario.wind.duration + WIND_RECOVERY, float(t[-1])))
        if window[0] <= window[1]:
            out["wind_score_gust"] = wind_score(t, x_a, v_a, x_q, window)
    return out


def undulations(d: np.ndarray, amplitude: float = UNDULATION) -> int:
    """How often the range ``d`` (m) rises by ``amplitude`` above its running low and then falls by as much.

    A hysteresis count: from a low, a rise of ``amplitude`` arms a peak; a fall of ``amplitude``
    below the highest value since completes one undulation and starts a new low. NaN samples
    (no active target) are skipped.
    """
    count, low, high, rising = 0, math.inf, -math.inf, False
    for x in d[np.isfinite(d)]:
        if not rising:
            low = min(low, x)
            if x >= low + amplitude:
                rising, high = True, x
        else:
            high = max(high, x)
            if x <= high - amplitude:
                count, rising, low = count + 1, False, x
    return count


def pursuit_stats(t: np.ndarray, x_a: np.ndarray, v_a: np.ndarray, x_q: np.ndarray,
                  in_fov: np.ndarray) -> dict[str, float]:
    """``speed_max``, ``frac_in_fov``, ``height_above_min``, ``alt_dip``, ``target_descent`` and ``dist_undulations``.

    See the module docstring.

    ``x_a, v_a`` are the UAV's positions and velocities, ``x_q`` its target's positions
    (``(T, 3)``, m and m/s, finite), ``in_fov`` whether the target is in the camera cone at each
    sample; the fraction counts the steps ``0 .. T-2``, as ``time_in_fov`` does.
    """
    z = x_a[:, 2]
    low = float(z.min())
    steps = max(len(t) - 1, 1)
    return {"speed_max": float(np.linalg.norm(v_a, axis=1).max()),
            "frac_in_fov": float(np.count_nonzero(in_fov[:-1])) / steps,
            "height_above_min": float((z - x_q[:, 2]).min()),
            "alt_dip": max(min(float(z[0]) - low, float(z[-1]) - low), 0.0),
            "target_descent": float((np.maximum.accumulate(x_q[:, 2]) - x_q[:, 2]).max()),
            "dist_undulations": int(undulations(np.linalg.norm(x_a - x_q, axis=1)))}


def path_errors(scenario: Any, result: ClosedLoopResult, j: int) -> dict[str, float]:
    """RMS and largest distance (m) of target ``j`` from its behaviour's reference; ``{}`` without one."""
    behaviour = scenario.target[j].behaviour
    make = _REFERENCES.get(behaviour.type)
    if make is None:
        return {}
    follower = make(behaviour.params)
    ref = np.array([follower.reference.derivative(t - follower.gains.t_start, 0) for t in result.t])
    err = np.linalg.norm(result.target_pos[:, j] - ref, axis=1)
    return {"path_rms_error": float(np.sqrt(np.mean(err**2))), "path_max_error": float(err.max())}


def layer_counts(result: ClosedLoopResult, i: int) -> dict[str, int]:
    """UAV ``i``'s ``safety_activations`` and ``adaptive_updates`` (0 without the layer)."""
    counts = {"safety_activations": 0, "adaptive_updates": 0}
    counts.update(result.layer_counts[i] if result.layer_counts else {})
    return counts


def chapter5_metrics(scenario: Any, result: ClosedLoopResult) -> dict[str, float | int]:
    """The metrics of the module docstring that apply to ``scenario`` (``{}`` when none does)."""
    if not _applies(scenario, result):
        return {}
    nu = len(result.uav_names)
    per = [{**_uav(scenario, result, i), **layer_counts(result, i)} for i in range(nu)]
    out: dict[str, float | int] = dict(per[0]) if nu == 1 else {}
    if nu > 1:
        out.update({f"uav{i}.{k}": v for i, p in enumerate(per) for k, v in p.items()})
        for key in ("safety_activations", "adaptive_updates"):
            out[key] = sum(p[key] for p in per)
    for j in range(len(result.target_names)):
        out.update({f"target{j}.{k}": v for k, v in path_errors(scenario, result, j).items()})
    return out
