"""Chapter 7's horizon controllers as engine pursuers: NMPC, gradient optimal control, random shooting.

All three minimise the same cost, thesis eq. (7.10) (:mod:`chase.ocp.horizon.tracking`), over
the same horizon, from the same observation, so that a comparison between them
compares solvers and nothing else (the comparison of thesis 7.6.2):

- ``nmpc``: :class:`chase.ocp.horizon.nmpc.NMPC` (Opti; backend ``ipopt``, ``fatrop`` or
  ``sqpmethod[:qrqp|hpipm|osqp]``) or, for backend ``osqp``, the condensed
  sequential QPs of :mod:`chase.solvers.nmpc_osqp` (for ``gradient``, the gradient method below at its
  default options); warm started from the shifted previous solution;
- ``gradient``: :class:`chase.solvers.gradient_oc.GradientOC` (Algorithm 6). In
  ``mode = "receding"`` it re-plans at every control update, warm started,
  exactly like the NMPC; in ``mode = "open_loop"`` it plans once per engagement
  and flies the plan open loop, re-planning only at a target switch or when
  the plan is used up (the thesis' "optimal control" read as an offline plan);
- ``random_shooting``: :class:`chase.solvers.random_shooting.RandomShooting`
  (cross-entropy), the sampling reference and the driver's reference fallback.

The target is the observation's nearest active opponent; inside a mission the
pursuer sees only the tracked target (:class:`chase.scenarios.mission.Mission`), so
it is that one. It is predicted at constant velocity from its observed state
(7.9's ``r_k = p_q + k dt v_q``). A change of target resets the warm start: the
shifted plan chased the previous target. With ``adaptive`` the weights follow
:func:`chase.ocp.horizon.adaptive_weights.adapt_weights` on the current distance (the
adaptive ``Q_p, R_u, Q_f`` of 7.8).

Limits left unset come from the airframe (:class:`chase.models.FixedWingParams`):
the world-frame box is ``|u_x|, |u_y| <= a`` with ``a`` the smallest magnitude
of the body-frame box (``ux``, ``uy``), so the box holds in the body frame for
every heading along the axes, ``u_z`` in ``uz``; the speed limit is ``v_max``.
The plant projects every command onto the full envelope (speed band,
curvature) anyway; the horizon problem is the thesis' point-mass model.

That model has no stall speed: to reach a target behind it, the optimal plan of
a point mass is to brake and reverse. A fixed wing at its minimum speed cannot
brake, and the plant's projection of a pure braking command is no acceleration
at all, so the UAV would fly on, away from the target, for good (seen in the
ch7-compare campaign). Hence the turn-around rule: when the first control
would take the planar speed below ``v_min`` over one stage and the target lies
behind (``r . v < 0`` in the horizontal plane), the horizontal command becomes
the airframe's largest normal acceleration toward the target's side, holding
the speed; the vertical command is kept. ``extra["turn_around"]`` marks it.
"""
from __future__ import annotations

import dataclasses
import math
import time
from abc import ABC, abstractmethod
from typing import Any

import numpy as np

from chase.ocp.horizon.adaptive_weights import adapt_weights
from chase.ocp.horizon.nmpc import NMPCParams
from chase.ocp.horizon.tracking import TrackingWeights
from chase.ocp.nlp.backend import as_backend
from chase.ocp.nlp.solution import Solution
from chase.scenarios.pursuers.params import (
    GradientPursuerParams,
    HorizonParams,
    NMPCPursuerParams,
    RandomShootingPursuerParams,
)
from chase.solvers.gradient_oc import GradientOC
from chase.solvers.nmpc_osqp import make_nmpc
from chase.solvers.observation import Observation
from chase.solvers.params import GradientOCParams, RandomShootingParams
from chase.solvers.random_shooting import RandomShooting


class HorizonPursuer(ABC):
    """Target choice, prediction, weights and warm-start resets shared by the three pursuers.

    Parameters
    ----------
    params : HorizonParams
    model : object
        The UAV's model (its ``params`` give the limits left unset).
    """

    def __init__(self, params: HorizonParams, model: Any) -> None:
        self.params = params
        self.model = model
        self.problem = params.problem(model)
        self.plan_dt = params.dt
        self._base = TrackingWeights(params.w_pos, params.w_u, params.w_final)
        self._target: int | None = None

    @abstractmethod
    def plan(self, t: float, x0: np.ndarray, target: tuple[np.ndarray, np.ndarray], weights: TrackingWeights,
             switched: bool) -> Solution:
        """The solver's plan from ``x0`` against the predicted ``target``; ``switched`` at a new target."""

    def weights(self, distance: float) -> TrackingWeights:
        """The weights for the current UAV-target distance (m)."""
        p = self.params
        return adapt_weights(distance, self._base, e_ref=p.e_ref, gain=p.adapt_gain) if p.adaptive else self._base

    def solve(self, obs: Observation, time_limit: float | None = None) -> Solution:
        """Plan against the nearest active target; coast (``u = 0``) when none is left.

        ``time_limit`` is enforced by the driver (a late solve counts as a
        timeout); IPOPT's own cap is ``max_cpu_time``.
        """
        j = obs.nearest_opponent()
        if j is None:
            self._target = None
            return Solution(u=np.zeros(3), cost=math.nan, success=True, status="no_target", iterations=0,
                            solve_time=0.0)
        switched = j != self._target
        self._target = j
        x0 = np.concatenate([obs.position, obs.velocity])
        target = (np.array(obs.opponent_pos[j]), np.array(obs.opponent_vel[j]))
        w = self.weights(float(np.linalg.norm(target[0] - obs.position)))
        sol = self.plan(obs.t, x0, target, w, switched)
        u = self.turn_around(np.array(obs.velocity), sol.u, target[0] - obs.position)
        extra = {**sol.extra, "target": j, "weights": w.as_array(), "turn_around": u is not None}
        return sol.replace(u=sol.u if u is None else u, extra=extra)

    def turn_around(self, v: np.ndarray, u: np.ndarray, r: np.ndarray) -> np.ndarray | None:
        """The turn that replaces a braking command below the stall speed with the target behind, or ``None``.

        Parameters
        ----------
        v : (3,) m/s
            UAV velocity.
        u : (3,) m/s^2
            The plan's first control.
        r : (3,) m
            Line of sight to the target.
        """
        p = self.model.params
        speed = float(np.hypot(v[0], v[1]))
        if speed < 1e-9 or not hasattr(p, "v_min"):
            return None
        t = np.array([v[0], v[1]]) / speed
        left = np.array([-t[1], t[0]])
        if speed + float(u[:2] @ t) * self.plan_dt >= p.v_min or float(r[:2] @ t) >= 0.0:
            return None
        limit = self.model.normal_accel_limit(v)
        a_n = min(p.uy[1], limit) if float(r[:2] @ left) >= 0.0 else max(p.uy[0], -limit)
        return np.array([*(a_n * left), u[2]])


class NMPCPursuer(HorizonPursuer):
    """The NMPC of thesis 7.3.1 (:func:`chase.solvers.nmpc_osqp.make_nmpc`) in the receding-horizon loop."""

    def __init__(self, params: NMPCPursuerParams, model: Any) -> None:
        super().__init__(params, model)
        backend = dataclasses.replace(as_backend(params.backend), max_iter=params.max_iter,
                                      max_cpu_time=params.max_cpu_time)
        self.nmpc = make_nmpc(NMPCParams(**self.problem, backend=backend, soft_terminal=params.soft_terminal,
                                         terminal_penalty=params.terminal_penalty))

    def plan(self, t: float, x0: np.ndarray, target: tuple[np.ndarray, np.ndarray], weights: TrackingWeights,
             switched: bool) -> Solution:
        if switched:
            self.nmpc.reset()
        return self.nmpc.solve(x0, target, weights)


class GradientPursuer(HorizonPursuer):
    """:class:`chase.solvers.gradient_oc.GradientOC`, receding horizon or open loop per engagement."""

    def __init__(self, params: GradientPursuerParams, model: Any) -> None:
        super().__init__(params, model)
        self.mode = params.mode
        self.gradient = GradientOC(GradientOCParams(**self.problem, max_iter=params.max_iter, pg_tol=params.pg_tol,
                                                    feas_tol=params.feas_tol, penalty=params.penalty))
        self._open: tuple[float, Solution] | None = None

    def plan(self, t: float, x0: np.ndarray, target: tuple[np.ndarray, np.ndarray], weights: TrackingWeights,
             switched: bool) -> Solution:
        if self.mode == "receding":
            if switched:
                self.gradient.reset()
            return self.gradient.solve(x0, target, weights)
        start = time.perf_counter()
        if self._open is not None and not switched:
            t0, plan = self._open
            # The slack keeps a stage boundary that rounding puts just short of t in the next stage.
            k = int(math.floor((t - t0) / self.plan_dt + 1e-9))
            if plan.U is not None and plan.X is not None and k < len(plan.U):  # a gradient plan has both
                return plan.replace(u=plan.U[k].copy(), U=plan.U[k:].copy(), X=plan.X[k:].copy(), iterations=0,
                                    solve_time=time.perf_counter() - start, extra={**plan.extra, "stage": k})
        plan = self.gradient.step_open_loop(x0, target, weights, replan=True)
        self._open = (t, plan)
        return plan


class RandomShootingPursuer(HorizonPursuer):
    """:class:`chase.solvers.random_shooting.RandomShooting` in the receding-horizon loop."""

    def __init__(self, params: RandomShootingPursuerParams, model: Any, rng: np.random.Generator) -> None:
        super().__init__(params, model)
        self.sampler = RandomShooting(RandomShootingParams(
            **self.problem, n_samples=params.n_samples, n_elite=params.n_elite, n_iter=params.n_iter,
            std_init=params.std_init, std_warm=params.std_warm, speed_penalty=params.speed_penalty), rng=rng)

    def plan(self, t: float, x0: np.ndarray, target: tuple[np.ndarray, np.ndarray], weights: TrackingWeights,
             switched: bool) -> Solution:
        if switched:
            self.sampler.reset()
        return self.sampler.solve(x0, target, weights)
