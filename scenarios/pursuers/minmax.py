"""The min-max tracker of chapter 3 as a closed-loop pursuer (thesis 3.2-3.4).

Each control update the pursuer solves the two-step min-max problem against
the nearest active target (as sensed) and holds the answer for ``dt_ctrl``;
the problem's own prediction interval ``dt`` (2 s by default) is separate
from the update interval. Three forms (``mode``):

- ``"2d"``: the planar tracker on the horizontal components (thesis 3.2,
  the altitude assumed fixed), the vertical channel closed by an altitude law
  of chapter 4 (:mod:`chase.scenarios.pursuers.altitude_channel`; ``"none"`` flies level);
- ``"moving_frame"``: the thesis' 2D-to-3D extension (3.24)-(3.26),
  Algorithm 2; with an altitude law, the law's ``u_z`` replaces the vertical
  component of ``D_Rm u_m`` (the thesis constrains it "to maintain a desired
  altitude above the target");
- ``"native3d"``: the target anywhere on a sphere, a 3D ``u`` (beyond the
  thesis); an altitude law, if given, overrides ``u_z`` the same way.

Backends: ``"opti"`` (:class:`chase.ocp.minmax.tracker.MinMaxTracker`: CasADi's SQP
with qpOASES, IPOPT where no SQP solve converges) or
``"sampling"`` (the thesis' own method, :mod:`chase.solvers.sampling`). Either is
built once per agent, for the airframe's switched-on limits, and warm-started
by the solver itself.
"""
from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Mapping
from typing import Any

import numpy as np

from chase.models import _validate as val
from chase.models.params import FixedWingParams
from chase.ocp.altitude.laws import vertical_command_to_uz
from chase.ocp.minmax.tracker import MinMaxTracker, TrackerParams
from chase.ocp.nlp.solution import Solution
from chase.scenarios.pursuers.altitude_channel import AltitudeChannel
from chase.scenarios.pursuers.params import TRACKER_BOUNDS, MinMaxPursuerParams
from chase.solvers import sampling
from chase.solvers.observation import Observation
from chase.solvers.sampling import SamplingTracker

# The tracker's state arguments: uav_pos, uav_vel, target_pos, target_vel.
TrackerState = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def tracker_airframe(airframe: FixedWingParams, mode: str) -> FixedWingParams:
    """The limits the tracker plans with: the airframe's, planar in ``"2d"`` mode."""
    return dataclasses.replace(airframe, dim=2 if mode == "2d" else 3)


def tracker_params(params: MinMaxPursuerParams, airframe: FixedWingParams) -> TrackerParams:
    """The :class:`chase.ocp.minmax.tracker.TrackerParams` of a pursuer on ``airframe``."""
    return TrackerParams(dt=params.dt, v_gmax=params.v_gmax, target_model=params.target_model, mode=params.mode,
                         uav=tracker_airframe(airframe, params.mode))


def build_tracker(params: MinMaxPursuerParams, airframe: FixedWingParams,
                  backend: str | None = None) -> MinMaxTracker | SamplingTracker:
    """The min-max solver of ``backend`` (default ``params.backend``), built once."""
    return sampling.build_tracker(tracker_params(params, airframe), backend or params.backend, params.sampling())


class MinMaxPursuer:
    """A UAV's controller: the min-max tracker plus its vertical channel.

    Parameters
    ----------
    params : MinMaxPursuerParams
    model : chase.models.FixedWing
        The UAV's model (its ``params`` are the limits planned with).
    dt_ctrl : float
        Control update interval, s.
    """

    def __init__(self, params: MinMaxPursuerParams, model: Any, dt_ctrl: float) -> None:
        self.params = params
        self.model = model
        airframe: FixedWingParams = model.params
        self.dim = int(model.dim)
        if self.dim == 2 and params.mode != "2d":
            raise ValueError(f"mode: {params.mode!r} needs a 3D UAV model (dim = 3)")
        if self.dim == 2 and params.altitude.law != "none":
            raise ValueError("altitude.law: a 2D UAV model has no vertical channel; use law = 'none'")
        self.plan_dt = params.dt
        self.dt_ctrl = val.positive("dt_ctrl", dt_ctrl)
        self.airframe = dataclasses.replace(airframe, dim=3)
        self.tracker = build_tracker(params, airframe)
        self._sampling: dict[int, MinMaxTracker | SamplingTracker] = {}
        self.altitude = None
        if self.dim == 3 and (params.mode == "2d" or params.altitude.law != "none"):
            self.altitude = AltitudeChannel(params.altitude, self.airframe, dt_ctrl)

    def tracker_inputs(self, obs: Observation) -> tuple[int, TrackerState] | None:
        """The nearest active target's index and the tracker's ``(uav_pos, uav_vel, target_pos, target_vel)``.

        Planar components in ``"2d"`` mode; ``None`` when no target is active.
        """
        j = obs.nearest_opponent()
        if j is None:
            return None
        d = 2 if self.params.mode == "2d" else 3
        p_a, v_a, p_g, v_g = (np.array(x[:d]) for x in (obs.position, obs.velocity, obs.opponent_pos[j],
                                                          obs.opponent_vel[j]))
        return j, (p_a, v_a, p_g, v_g)

    def _solver(self, bounds: Mapping[str, Any]) -> Any:
        """The tracker for this solve: the sampling backend is rebuilt (once per value) for an adapted ``n_sam``."""
        n_sam = bounds.get("n_sam")
        if self.params.backend != "sampling" or n_sam is None or int(n_sam) == self.params.n_sam:
            return self.tracker
        n_sam = int(n_sam)
        if n_sam not in self._sampling:
            self._sampling[n_sam] = build_tracker(dataclasses.replace(self.params, n_sam=n_sam), self.model.params)
        return self._sampling[n_sam]

    def solve(self, obs: Observation, time_limit: float | None = None,
              bounds: Mapping[str, Any] | None = None) -> Solution:
        """The command for ``obs``: world-frame acceleration (m/s^2, ``(3,)``).

        ``bounds`` (from an adaptive layer, thesis 5.6) may set the tracker's
        ``v_min``, ``v_max``, ``r_min`` (ignored without a curvature limit)
        and, for the sampling backend, ``n_sam``; other keys are ignored. The
        adapted band and radius are both planned with and flown: the command
        is saturated into them over ``dt_ctrl`` (:meth:`FixedWing.saturate`
        with the adapted limits, the airframe's box kept), and the tracker's
        own answer is ``extra["u_tracker"]``. Planning alone does not carry
        them to the aircraft: the tracker bounds the speed predicted ``dt``
        (2 s) ahead, ``|v + u dt|``, which a turning plan's normal
        acceleration lifts above a raised ``v_min`` while the aircraft holds
        its stall speed (``docs/deviations.md``, "Adaptive bounds are flown").
        ``time_limit`` is not passed on: the backends bound their own time
        (the SQP's iteration cap, IPOPT's ``max_cpu_time``, the fixed sample count), and the driver
        discards a solve that overruns its cap. With no active target the UAV
        flies straight and levels off. ``cost`` and ``extra`` are the
        tracker's; ``extra["tracker_solve_time"]`` excludes the altitude law.
        """
        inputs = self.tracker_inputs(obs)
        p_a, v_a = np.array(obs.position), np.array(obs.velocity)
        if inputs is None:
            u = np.zeros(3)
            if self.dim == 3:
                u[2] = vertical_command_to_uz(v_a, 0.0, self.dt_ctrl, self.airframe)
            return Solution(u=u, cost=math.nan, success=True, status="no_target", iterations=0, solve_time=0.0)
        j, state = inputs
        bounds = bounds or {}
        keys = TRACKER_BOUNDS if self.model.params.r_min is not None else TRACKER_BOUNDS[:2]
        adapted = {k: float(bounds[k]) for k in keys if k in bounds}
        sol = self._solver(bounds).solve(*state, bounds=adapted or None)
        d = state[0].size
        u = np.zeros(3)
        u[:d] = sol.u
        extra = dict(sol.extra, target=j, tracker_solve_time=sol.solve_time)
        if self.altitude is not None:
            start = time.perf_counter()
            u[2] = self.altitude(p_a, v_a, np.array(obs.opponent_pos[j]), np.array(obs.opponent_vel[j]), u[:2])
            extra["u_z_tracker"] = float(sol.u[2]) if d == 3 else math.nan
            sol = sol.replace(solve_time=sol.solve_time + time.perf_counter() - start)
        if adapted:
            extra["u_tracker"] = u.copy()
            u[:self.dim] = self.model.saturate(v_a[:self.dim], u[:self.dim], self.dt_ctrl, **adapted)
        return sol.replace(u=u, extra=extra)
