"""Safety controller for collision avoidance, thesis section 5.5, eqs. (5.21)-(5.23).

A layer over any pursuer controller: while a target threatens to come closer
than ``d_safe``, the layer's command replaces the controller's and the
override is flagged and counted.

Reading of the garbled equations
--------------------------------
- (5.21): ``e_q = (x_a - x_q) / |x_a - x_q|`` points from the threat to the
  UAV, the escape direction; ``e_a = -e_q``.
- (5.22a) as printed, ``arccos(e_a . e_q)``, is always ``pi`` (the two are
  opposite by definition). We read the heading error as the angle between the
  UAV's velocity and the escape direction, ``theta = arccos(v_a . e_q / |v_a|)``
  in ``[0, pi]``: zero when already flying away, ``pi`` head-on.
- (5.22c) mixes a vector divided by ``dt`` with a scalar ``K_h theta``; we use
  the alternative law (5.23) the thesis gives next.
- (5.23c): ``u = K_p v_err + K_d (v_des - v_a)/dt + K_h theta`` with
  ``v_err = v_des - v_a`` (5.23b), ``v_des = e_q v_max`` (5.23a). Its "D" term is
  the P term again scaled by ``K_d / dt``, so the two fold into one gain
  ``k_p``; ``K_h theta`` is a scalar added to a vector, which we read as a
  lateral turn-away acceleration ``k_h theta n``, ``n`` the horizontal unit
  normal to the UAV's velocity on the side the threat will not be (see
  :func:`safety_command`). A fixed wing cannot brake below its stall speed,
  so without that lateral term (5.23) cannot avoid a head-on threat at all.

Trigger: the thesis switches on at ``|x_a - x_q| < d_safe``, which head-on at
the closing speeds of chapter 5 (17 m/s) leaves well under a second to turn.
We trigger on the predicted closest approach within ``lookahead`` seconds at
the current velocities, ``min_{0 <= tau <= T} |r + v_rel tau| < d_safe``;
``lookahead = 0`` is exactly the thesis' trigger.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from chase.models import _validate as val
from chase.ocp.nlp.solution import Solution
from chase.solvers.observation import Observation

_EPS = 1e-9  # m or m/s: below this a vector has no direction


@dataclass(frozen=True)
class SafetyParams:
    """Safe distance, trigger horizon and gains of the safety controller (thesis 5.5).

    The thesis gives no numbers. ``d_safe = 10 m`` is chapter 6's UAV-target
    minimum ``d_min`` (6.6.1); the gains turn the chapter 5 aircraft (5-10 m/s, normal box
    [-2, 5] m/s^2) at its limits whenever the threat is ahead.
    """

    d_safe: float = 10.0  # m
    lookahead: float = 3.0  # s, closest-approach horizon of the trigger; 0: distance only
    k_p: float = 1.0  # 1/s, velocity-error gain of (5.23c)
    k_h: float = 3.0  # m/s^2 per rad, lateral turn-away gain (K_h of (5.23c))
    turn_side: int = 1  # +1 left, -1 right: the turn when the geometry does not choose one

    def __post_init__(self) -> None:
        val.positive("d_safe", self.d_safe)
        val.nonnegative("lookahead", self.lookahead)
        val.nonnegative("k_p", self.k_p)
        val.nonnegative("k_h", self.k_h)
        if self.turn_side not in (-1, 1):
            raise ValueError(f"turn_side: must be 1 (left) or -1 (right), got {self.turn_side!r}")


@dataclass(frozen=True)
class SafetyCommand:
    """The outcome of :func:`safety_command`.

    Attributes
    ----------
    active : bool
        Whether the layer overrides the controller.
    u : numpy.ndarray
        The avoidance acceleration, m/s^2, shape (3,), before the airframe's
        saturation; zero when inactive.
    threat : int
        Index of the most threatening target (smallest predicted miss), -1 for none.
    separation : float
        Current distance to that target, m.
    miss_distance : float
        Its predicted closest approach within the lookahead, m.
    """

    active: bool
    u: np.ndarray = field(repr=False)
    threat: int
    separation: float
    miss_distance: float


def closest_approach(rel_pos: np.ndarray, rel_vel: np.ndarray, horizon: float) -> tuple[np.ndarray, np.ndarray]:
    """Closest approach of ``r(tau) = rel_pos + rel_vel tau`` over ``0 <= tau <= horizon``.

    Parameters
    ----------
    rel_pos, rel_vel : numpy.ndarray
        Relative positions (m) and velocities (m/s), shape ``(n, 3)``.
    horizon : float
        s.

    Returns
    -------
    distance, tau : numpy.ndarray
        ``(n,)``: the minimum of ``|r(tau)|`` (m) and where it is attained (s),
        ``tau* = clip(-(r . v) / |v|^2, 0, horizon)``.
    """
    vv = np.sum(rel_vel * rel_vel, axis=1)
    rv = np.sum(rel_pos * rel_vel, axis=1)
    tau = np.clip(-rv / np.where(vv > _EPS, vv, 1.0), 0.0, horizon) * (vv > _EPS)
    return np.linalg.norm(rel_pos + rel_vel * tau[:, None], axis=1), tau


def safety_command(uav_pos: np.ndarray, uav_vel: np.ndarray, threats_pos: np.ndarray, threats_vel: np.ndarray,
                   params: SafetyParams, v_max: float) -> SafetyCommand:
    """The collision-avoidance command of (5.23) as read in the module docstring.

    With the most threatening target (smallest predicted miss distance),
    ``e_q`` its escape direction (5.21b) and ``theta`` the heading error::

        u = k_p (v_max e_q - v_a) + s k_h theta n

    where ``n = [-v_y, v_x, 0] / |v_xy|`` is the UAV's horizontal left normal and
    ``s = sign(n . r_cpa)``, ``r_cpa`` the threat-to-UAV vector at the predicted
    closest approach: the UAV turns toward the side it will pass on, which
    widens the miss; ``s = turn_side`` when that is undecided (exactly head-on).

    Parameters
    ----------
    uav_pos, uav_vel : numpy.ndarray
        UAV position (m) and velocity (m/s), shape (3,).
    threats_pos, threats_vel : numpy.ndarray
        Targets to avoid, shape ``(n, 3)``; ``n = 0`` is never active.
    params : SafetyParams
    v_max : float
        The UAV's maximum speed, m/s (``v_des = e_q v_max``, 5.23a).
    """
    x_a, v_a = np.asarray(uav_pos, dtype=float), np.asarray(uav_vel, dtype=float)
    q_pos = np.asarray(threats_pos, dtype=float).reshape(-1, 3)
    q_vel = np.asarray(threats_vel, dtype=float).reshape(-1, 3)
    if q_pos.shape[0] == 0:
        return SafetyCommand(False, np.zeros(3), -1, math.inf, math.inf)
    rel, rel_v = x_a - q_pos, v_a - q_vel
    miss, tau = closest_approach(rel, rel_v, params.lookahead)
    i = int(np.argmin(miss))
    separation = float(np.linalg.norm(rel[i]))
    if miss[i] >= params.d_safe:
        return SafetyCommand(False, np.zeros(3), i, separation, float(miss[i]))
    speed = float(np.linalg.norm(v_a))
    e_v = v_a / speed if speed > _EPS else np.array([1.0, 0.0, 0.0])
    e_q = rel[i] / separation if separation > _EPS else np.array([0.0, 0.0, 1.0])
    theta = math.acos(float(np.clip(e_v @ e_q, -1.0, 1.0)))
    planar = math.hypot(e_v[0], e_v[1])
    left = np.array([-e_v[1], e_v[0], 0.0]) / planar if planar > _EPS else np.array([0.0, 1.0, 0.0])
    lateral = float(left @ (rel[i] + rel_v[i] * tau[i]))
    side = math.copysign(1.0, lateral) if abs(lateral) > 1e-6 * params.d_safe else float(params.turn_side)
    u = params.k_p * (v_max * e_q - v_a) + side * params.k_h * theta * left
    return SafetyCommand(True, u, i, separation, float(miss[i]))


class SafetyLayer:
    """A pursuer controller with the safety controller on top (thesis 5.5).

    While :func:`safety_command` is active, the layer returns its command,
    saturated by the airframe (``model.saturate``), as a successful one-stage
    plan (``status = "safety_override"``) without asking the wrapped controller:
    the override needs no solve, and the controller resumes from its own warm
    start when the threat has passed. Every returned solution carries
    ``extra["safety_active"]`` (bool), ``extra["safety_activations"]`` (the
    running count) and ``extra["miss_distance"]`` (m).

    Parameters
    ----------
    controller : object
        Any controller with ``solve(obs, time_limit=None) -> Solution`` and ``plan_dt``.
    params : SafetyParams
    model : object
        The UAV model: ``dim``, ``params.v_max`` and ``saturate(v, u, dt)``
        (e.g. :class:`chase.models.FixedWing`).
    dt : float
        Control interval used by the saturation, s.
    """

    def __init__(self, controller: Any, params: SafetyParams, model: Any, dt: float) -> None:
        self.controller = controller
        self.params = params
        self.model = model
        self.dt = val.positive("dt", dt)
        self.activations = 0

    @property
    def plan_dt(self) -> float:
        """The wrapped controller's stage length, s."""
        return self.controller.plan_dt

    def counts(self) -> dict[str, int]:
        """``{"safety_activations": n}``: the control updates the layer overrode so far."""
        return {"safety_activations": self.activations}

    def solve(self, obs: Observation, time_limit: float | None = None) -> Solution:
        """The wrapped controller's solution, or the avoidance command while a threat is near."""
        start = time.perf_counter()
        active = obs.opponent_active
        cmd = safety_command(obs.position, obs.velocity, obs.opponent_pos[active], obs.opponent_vel[active],
                             self.params, float(self.model.params.v_max))
        if not cmd.active:
            sol = self.controller.solve(obs, time_limit)
            return sol.replace(extra={**sol.extra, "safety_active": False,
                                      "safety_activations": self.activations, "miss_distance": cmd.miss_distance})
        self.activations += 1
        d = int(self.model.dim)
        u = np.zeros(3)
        u[:d] = self.model.saturate(np.asarray(obs.velocity)[:d], cmd.u[:d], self.dt)
        return Solution(u=u, cost=math.nan, success=True, status="safety_override", iterations=0,
                        solve_time=time.perf_counter() - start,
                        extra={"safety_active": True, "safety_activations": self.activations,
                               "miss_distance": cmd.miss_distance})
