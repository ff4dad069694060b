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
- per target on a predefined path or Z manoeuvre (``targetJ.``):
  ``path_rms_error`` and ``path_max_error`` (m), the flown position against
  the reference at every sample.

The area under the relative distance (5.9), the control effort and the path
lengths are the engine's own ``dist_area``, ``control_effort`` and
``path_length`` (:mod:`chase.scenarios.analysis.metrics`).
"""
from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from chase.scenarios.analysis.ch3_4.metrics import opponent_track
from chase.scenarios.analysis.ch5.indices import thesis_energy, thesis_score, wind_score
from chase.scenarios.analysis.metrics import tracking_distance
from chase.scenarios.evaders import PathFollowing, predefined_path, z_manoeuvre
from chase.scenarios.sim.engine import ClosedLoopResult

WIND_RECOVERY = 10.0  # s after the gust counted by wind_score_gust: the tracker's recovery (5.7.3)
# Per behaviour type with a reference path, the behaviour built from its params (each type its own params).
_REFERENCES: dict[str, Callable[[Any], PathFollowing]] = {"predefined_path": predefined_path,
                                                         "z_manoeuvre": z_manoeuvre}


def _applies(scenario: Any, result: ClosedLoopResult) -> bool:
    """Fixed-wing UAVs (a speed band and an acceleration box) and at least one target."""
    return bool(result.target_names) and all(s.model == "fixed_wing" for s in scenario.uav)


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
    out.update(thesis_energy=energy.total, thesis_energy_mean=energy.mean,
               thesis_score=thesis_score(x_a, v_a, x_q, v_max=air.v_max),
               wind_score=wind_score(t, x_a, v_a, x_q))
    if scenario.wind is not None:
        t0 = scenario.wind.t_start
        window = (t0, min(t0 + scenario.wind.duration + WIND_RECOVERY, float(t[-1])))
        if window[0] <= window[1]:
            out["wind_score_gust"] = wind_score(t, x_a, v_a, x_q, window)
    return out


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
