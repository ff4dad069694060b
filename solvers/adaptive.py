"""Adaptive optimisation of the tracker's bounds, thesis section 5.6, eqs. (5.24)-(5.29).

Two adapters map the engagement to new bounds for the next solve of the
tracker -- ``v_min, v_max, r_min`` (the keys of
:meth:`chase.ocp.minmax.tracker.MinMaxTracker.solve`'s ``bounds``) and the
sampling reference's ``n_sam`` -- without rebuilding any Opti problem: the
tracker takes bounds as parameters.

- :class:`HeuristicAdaptive` (5.24)-(5.25) steps the values by distance:
  slower, wider turns and more samples near the target, faster, tighter turns
  and fewer samples far from it.
- :class:`PDAdaptive` (5.26)-(5.29) computes the velocity the UAV requires
  to close at top speed and raises the floor of the speed band to its speed.

:class:`AdaptiveLayer` puts either in front of a controller and shows it the
engagement as the controller's tracker sees it (planar in the min-max
tracker's ``"2d"`` mode). The min-max pursuer flies the adapted band and
radius as well as planning with them
(:meth:`chase.scenarios.pursuers.minmax.MinMaxPursuer.solve`).

Why these readings, measured on ``chase mc ch5-adaptive --runs 4 --quick``
with the previous ones (``docs/deviations.md``, "Adaptive optimisation,
measured"):

- the heuristic, fed the 3D range while the altitude law holds the UAV about
  10 m above the target (9.6-11.9 m on average) and the safety layer keeps
  it beyond 10 m, was in its ``d < 10`` branch in 0 % of the solves and in
  ``d > 20`` in 65-75 %, where the envelope's clamps leave only
  ``v_min = 6 m/s``: a band edge the tracker applied to the speed predicted
  2 s ahead, which a turning plan satisfies with its normal acceleration
  alone. The aircraft held 5.0-5.3 m/s in 77-88 % of the samples with and
  without the layer, and none of its differences from the original was
  significant (the score's was 0.00002);
- the PD adapter re-centred a band of the original's 5 m/s width on the
  planar speed of ``v_ap``. With the target behind, ``v_ap = v_a + u_ap
  t_pred`` is a point mass reversing through zero speed (1-3 m/s), and the
  band collapsed to ``[5, 5] m/s`` in 42-85 % of the solves. A band that pins
  the predicted speed at the current one leaves a turn only what braking pays
  for: the turn rate with the target more than 30 deg off the nose fell from
  0.31-0.45 rad/s to 0.01-0.05 rad/s (3 of 4 runs; 0.32 in the fourth), the
  UAV flew on away from the target, and the energy rose by 21 J/kg and the
  area by 91 m s.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from chase.models import _validate as val
from chase.models._validate import count
from chase.ocp.nlp.solution import Solution
from chase.solvers.observation import Observation

TRACKER_KEYS = ("v_min", "v_max", "r_min")
"""The adapters' keys that :meth:`chase.ocp.minmax.tracker.MinMaxTracker.solve` takes as ``bounds``."""


def _clamp_limits(v_stall: float, v_max_limit: float) -> None:
    val.positive("v_stall", v_stall)
    val.positive("v_max_limit", v_max_limit)
    if v_stall > v_max_limit:
        raise ValueError(f"v_stall: must be <= v_max_limit ({v_max_limit:g}), got {v_stall:g}")


def _initial_band(v_min: float, v_max: float, r_min: float) -> tuple[float, float, float]:
    v_min, v_max = val.positive("v_min", v_min), val.positive("v_max", v_max)
    if v_min > v_max:
        raise ValueError(f"v_min: must be <= v_max ({v_max:g}), got {v_min:g}")
    return v_min, v_max, val.positive("r_min", r_min)


def _speed_band(v_min: float, v_max: float, v_stall: float, v_max_limit: float) -> tuple[float, float]:
    """``v_max`` into ``[v_stall, v_max_limit]``, then ``v_min`` into ``[v_stall, v_max]``."""
    v_max = min(max(v_max, v_stall), v_max_limit)
    return min(max(v_min, v_stall), v_max), v_max


@dataclass(frozen=True)
class HeuristicAdaptiveParams:
    """Distance thresholds, steps and clamps of the heuristic adaptation (5.24)-(5.25).

    The clamps replace (5.25): ``v_min >= -10`` is meaningless for a fixed wing
    (it must never fly below its stall speed ``v_stall``, thesis gives none:
    ours is one step below chapter 5's 5 m/s); ``v_max <= 20`` becomes the
    airframe limit ``v_max_limit`` (set it to the plant's ``v_max``); ``r_min >= 1``
    and ``n_sam >= 50`` are kept, with upper clamps so that a long close
    phase cannot step them without bound; and always ``v_min <= v_max``.
    """

    d_near: float = 10.0  # m: closer, slow down and widen the turns
    d_far: float = 20.0  # m: farther, speed up and tighten the turns
    dv: float = 1.0  # m/s, step of v_min and v_max
    dr: float = 0.5  # m, step of r_min
    dn: int = 50  # samples, step of n_sam
    v_stall: float = 4.0  # m/s, lower clamp of v_min and v_max
    v_max_limit: float = 20.0  # m/s, upper clamp of v_max (5.25b)
    r_min_floor: float = 1.0  # m, (5.25c)
    r_min_ceiling: float = 100.0  # m
    n_sam_min: int = 50  # (5.25d)
    n_sam_max: int = 5000
    cumulative: bool = True  # step the current values (True) or offset the initial ones, as printed (False)

    def __post_init__(self) -> None:
        d_near, d_far = val.positive("d_near", self.d_near), val.positive("d_far", self.d_far)
        if d_near > d_far:
            raise ValueError(f"d_near: must be <= d_far ({d_far:g}), got {d_near:g}")
        for name in ("dv", "dr"):
            val.nonnegative(name, getattr(self, name))
        _clamp_limits(self.v_stall, self.v_max_limit)
        floor = val.positive("r_min_floor", self.r_min_floor)
        ceiling = val.positive("r_min_ceiling", self.r_min_ceiling)
        if floor > ceiling:
            raise ValueError(f"r_min_floor: must be <= r_min_ceiling ({ceiling:g}), got {floor:g}")
        count("dn", self.dn, 0)
        if count("n_sam_min", self.n_sam_min, 1) > count("n_sam_max", self.n_sam_max, 1):
            raise ValueError(f"n_sam_min: must be <= n_sam_max ({self.n_sam_max}), got {self.n_sam_min}")
        if not isinstance(self.cumulative, bool):
            raise ValueError(f"cumulative: must be True or False, got {self.cumulative!r}")


class HeuristicAdaptive:
    """Step ``v_min, v_max, r_min, n_sam`` by the UAV-target distance ``d``, (5.24)-(5.25).

    ::

        d < d_near:  v_min - dv, v_max - dv, r_min + dr, n_sam + dn
        d > d_far:   v_min + dv, v_max + dv, r_min - dr, n_sam - dn
        otherwise:   unchanged (the printed ``v_min v_max`` in the middle row is a typo)

    then the clamps of :class:`HeuristicAdaptiveParams`. With ``cumulative``
    each update steps the current (clamped) values, which is what makes the
    clamps of (5.25) bite; without it, as (5.24) prints, the result is the
    initial values offset by one step.

    ``d`` is the distance between the positions the update is given; behind
    an :class:`AdaptiveLayer` over the planar min-max tracker that is the
    horizontal range the tracker closes. The thresholds (10 m, 20 m) are then
    reachable on both sides: the 3D range of chapter 5's engagement, the UAV
    held above the target and kept beyond ``d_safe = 10 m`` by the safety
    layer, never fell below 10 m.

    Parameters
    ----------
    params : HeuristicAdaptiveParams
    v_min, v_max, r_min : float
        The tracker's own speed band (m/s) and turn radius (m): the initial values.
    n_sam : int
        The sampling reference's initial number of samples.
    """

    def __init__(self, params: HeuristicAdaptiveParams, v_min: float, v_max: float, r_min: float,
                 n_sam: int = 1000) -> None:
        self.params = params
        v_min, v_max, r_min = _initial_band(v_min, v_max, r_min)
        self.initial = {"v_min": v_min, "v_max": v_max, "r_min": r_min, "n_sam": count("n_sam", n_sam, 1)}
        self.reset()

    def reset(self) -> None:
        """Back to the initial values."""
        self._current = dict(self.initial)

    def update(self, uav_pos: np.ndarray, uav_vel: np.ndarray, target_pos: np.ndarray,
               target_vel: np.ndarray) -> dict[str, Any]:
        """The bounds for the next solve: ``{"v_min", "v_max", "r_min", "n_sam"}``."""
        p = self.params
        d = float(np.linalg.norm(np.asarray(target_pos, dtype=float) - np.asarray(uav_pos, dtype=float)))
        step = -1 if d < p.d_near else (1 if d > p.d_far else 0)
        base = self._current if p.cumulative else self.initial
        v_min, v_max = _speed_band(base["v_min"] + step * p.dv, base["v_max"] + step * p.dv,
                                   p.v_stall, p.v_max_limit)
        self._current = {
            "v_min": v_min,
            "v_max": v_max,
            "r_min": min(max(base["r_min"] - step * p.dr, p.r_min_floor), p.r_min_ceiling),
            "n_sam": int(min(max(base["n_sam"] - step * p.dn, p.n_sam_min), p.n_sam_max)),
        }
        return dict(self._current)


@dataclass(frozen=True)
class PDAdaptiveParams:
    """Gains, prediction time and clamps of the PD adaptation (5.26)-(5.29).

    The thesis gives no numbers; ``u_max`` is chapter 5's largest acceleration
    bound (5 m/s^2), ``t_pred`` a few control steps. ``v_max_limit`` is the
    ``v_a_max`` of (5.26b) and (5.29b), the airframe's top speed (set it to
    the plant's ``v_max``) and the top of the adapted band; ``v_stall`` the
    lowest floor the band may get.
    """

    k_p: float = 1.0  # 1/s, velocity error to acceleration, (5.27b)
    k_d: float = 0.2  # s, derivative gain of (5.27b) and feed-forward gain of (5.27a)
    t_pred: float = 1.0  # s, t_prd of (5.26), (5.29a)
    u_max: float = 5.0  # m/s^2, u_a_max of (5.28)
    v_stall: float = 4.0  # m/s, lower clamp of the band's floor
    v_max_limit: float = 20.0  # m/s, v_a_max of (5.26b) and (5.29b), the top of the band

    def __post_init__(self) -> None:
        val.nonnegative("k_p", self.k_p)
        val.nonnegative("k_d", self.k_d)
        val.positive("t_pred", self.t_pred)
        val.positive("u_max", self.u_max)
        _clamp_limits(self.v_stall, self.v_max_limit)


def _clip_norm(x: np.ndarray, limit: float) -> np.ndarray:
    """``x / |x| * limit`` when ``|x| > limit``, else ``x``: (5.28), (5.29b)."""
    n = float(np.linalg.norm(x))
    return x * (limit / n) if n > limit else x


class PDAdaptive:
    """Predictive PD adaptation (5.26)-(5.29): the speed the UAV requires becomes the floor of its band.

    With ``e`` the unit vector from the UAV to the target::

        v_des  = v_max_limit e                                         (5.26b)
        v_rpr  = v_q - v_a                                             (5.26e)
        v_err  = v_des - v_a + k_d v_rpr                               (5.27a)
        u_req  = k_p (v_err + k_d (v_err - v_err_prev) / t_pred)       (5.27b)
        u_ap   = u_req clipped to norm u_max                           (5.28)
        v_ap   = v_a + u_ap t_pred, clipped to norm v_max_limit        (5.29)

    The tracker's band becomes ``[clip(|v_ap,xy|, v_stall, v_max_limit),
    v_max_limit]``, ``r_min`` stays the tracker's own.

    Readings: (5.26b)'s ``e_uav`` is (5.19b)'s, which points from the target to
    the UAV; a pursuer's desired velocity points the other way, at the target.
    (5.26e) adds ``v_r t_pr``, a distance, to a velocity; we keep the relative
    velocity ``v_q - v_a``, the feed-forward of the target's motion. (5.26c-d)
    define a predicted distance that no later equation uses. On the first
    update ``v_err_prev = v_err`` (no derivative kick).

    The thesis says the PD "computes the required velocity and acceleration"
    and adjusts the tracking parameters with them, but not which parameter
    takes which: we read ``v_ap``, "the required velocity ... constrained to
    the maximum velocity", as the band's two edges, the speed the UAV must at
    least fly and the ``v_a_max`` it may not exceed. A fixed wing cannot fly
    the point-mass answer ``|v_ap| < v_stall`` (reversing through zero speed
    while the target is behind); the floor then stays at ``v_stall``, the band
    open to the top, so that the tracker keeps the turn it needs. ``u_ap`` is
    returned for the log but drives nothing: the tracker is warm-started from
    its own previous solution, and the layer adapts bounds, not the command.

    Parameters
    ----------
    params : PDAdaptiveParams
    v_min, v_max, r_min : float
        The tracker's own speed band (m/s) and turn radius (m).
    """

    def __init__(self, params: PDAdaptiveParams, v_min: float, v_max: float, r_min: float) -> None:
        self.params = params
        v_min, v_max, r_min = _initial_band(v_min, v_max, r_min)
        self.initial = {"v_min": v_min, "v_max": v_max, "r_min": r_min}
        self.reset()

    def reset(self) -> None:
        """Forget the previous velocity error."""
        self._v_err_prev: np.ndarray | None = None

    def update(self, uav_pos: np.ndarray, uav_vel: np.ndarray, target_pos: np.ndarray,
               target_vel: np.ndarray) -> dict[str, Any]:
        """The bounds for the next solve.

        Returns
        -------
        dict
            ``v_min, v_max, r_min`` (tracker bounds, m/s and m), ``u_ap``
            (m/s^2) and ``v_ap`` (m/s), arrays of the input's length.
        """
        p = self.params
        x_a, v_a = np.asarray(uav_pos, dtype=float), np.asarray(uav_vel, dtype=float)
        x_q, v_q = np.asarray(target_pos, dtype=float), np.asarray(target_vel, dtype=float)
        los = x_q - x_a
        dist = float(np.linalg.norm(los))
        e = los / dist if dist > 1e-9 else np.zeros_like(los)
        v_err = p.v_max_limit * e - v_a + p.k_d * (v_q - v_a)
        prev = v_err if self._v_err_prev is None else self._v_err_prev
        self._v_err_prev = v_err
        u_ap = _clip_norm(p.k_p * (v_err + p.k_d * (v_err - prev) / p.t_pred), p.u_max)
        v_ap = _clip_norm(v_a + u_ap * p.t_pred, p.v_max_limit)
        v_min, v_max = _speed_band(math.hypot(v_ap[0], v_ap[1]), p.v_max_limit, p.v_stall, p.v_max_limit)
        return {"v_min": v_min, "v_max": v_max, "r_min": self.initial["r_min"], "u_ap": u_ap, "v_ap": v_ap}


class AdaptiveLayer:
    """A controller whose bounds an adapter sets before every solve.

    The adapter sees the nearest active target as the wrapped controller's
    tracker does: through the controller's ``tracker_inputs(obs)`` when it
    has one (the min-max pursuer: planar components in ``"2d"`` mode, where
    the band is a planar speed band and the altitude is another law's), else
    the 3D observation. The controller must accept ``solve(obs, time_limit,
    bounds=mapping)`` with the adapter's keys (it takes the ones it uses:
    :data:`TRACKER_KEYS` for the min-max tracker, ``n_sam`` for the sampling
    reference). The bounds used are returned in ``extra["adaptive_bounds"]``.
    With no target left the controller is called without bounds.

    Parameters
    ----------
    controller : object
        ``solve(obs, time_limit=None, bounds=None) -> Solution`` and
        ``plan_dt``; optionally ``tracker_inputs(obs) -> (j, (x_a, v_a, x_q,
        v_q)) | None``.
    adapter : HeuristicAdaptive or PDAdaptive
    """

    def __init__(self, controller: Any, adapter: HeuristicAdaptive | PDAdaptive) -> None:
        self.controller = controller
        self.adapter = adapter
        self.updates = 0

    @property
    def plan_dt(self) -> float:
        """The wrapped controller's stage length, s."""
        return self.controller.plan_dt

    def counts(self) -> dict[str, int]:
        """``{"adaptive_updates": n}``: the solves the adapter set bounds for so far."""
        return {"adaptive_updates": self.updates}

    def _engagement(self, obs: Observation) -> tuple[Any, ...] | None:
        """``(x_a, v_a, x_q, v_q)`` of the nearest active target as the tracker sees it; ``None`` without one."""
        view = getattr(self.controller, "tracker_inputs", None)
        if view is not None:
            inputs = view(obs)
            return None if inputs is None else tuple(inputs[1])
        j = obs.nearest_opponent()
        return None if j is None else (obs.position, obs.velocity, obs.opponent_pos[j], obs.opponent_vel[j])

    def solve(self, obs: Observation, time_limit: float | None = None) -> Solution:
        """Adapt, then solve."""
        state = self._engagement(obs)
        if state is None:
            return self.controller.solve(obs, time_limit)
        bounds: Mapping[str, Any] = self.adapter.update(*state)
        self.updates += 1
        sol = self.controller.solve(obs, time_limit, bounds=bounds)
        return sol.replace(extra={**sol.extra, "adaptive_bounds": dict(bounds)})
