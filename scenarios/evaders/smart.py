"""The smart evader of chapter 3 as a target behaviour (thesis 3.3, Algorithm 1).

Each decision the target solves the two-step max-min problem against the
nearest pursuer: it picks the acceleration that maximises the distance the
best-responding UAV (flying at its top speed ``v_amax``, 3.22) can achieve.
The target's own limits (speed, heading-frame box, turn rate) are its model's;
the answer is horizontal, and on terrain the model sets the altitude. Backend
``"opti"`` is :class:`chase.ocp.minmax.evader.EvaderMaximiser` (IPOPT, multi-start),
``"sampling"`` the thesis' Algorithm 1 (:mod:`chase.solvers.sampling`); either is
built once per target.
"""
from __future__ import annotations

import logging

import numpy as np

from chase.models.params import GroundTargetParams
from chase.ocp.minmax.evader import EvaderMaximiser, EvaderParams
from chase.scenarios.evaders.base import BehaviourBase, as_pursuers
from chase.scenarios.evaders.params import SmartEvaderParams
from chase.solvers import sampling
from chase.solvers.sampling import SamplingEvader

log = logging.getLogger(__name__)


def build_evader(params: SmartEvaderParams, target: GroundTargetParams) -> EvaderMaximiser | SamplingEvader:
    """The max-min solver of ``params.backend``, built once."""
    evader_params = EvaderParams(dt=params.dt, v_amax=params.v_amax, target=target, target_model=params.target_model)
    return sampling.build_evader(evader_params, params.backend, params.sampling())


class SmartEvader(BehaviourBase):
    """Evade the nearest pursuer by the max-min acceleration (3.16)-(3.23).

    Parameters
    ----------
    params : SmartEvaderParams
    target : GroundTargetParams
        The target's limits (its model's parameters).

    Attributes
    ----------
    failures : int
        Decisions whose solve reported ``success=False`` (its best iterate is
        still used when finite; otherwise the target coasts).
    """

    def __init__(self, params: SmartEvaderParams, target: GroundTargetParams) -> None:
        if not isinstance(target, GroundTargetParams):
            raise ValueError(f"model: the smart evader needs a ground target, got {type(target).__name__}")
        self.params = params
        self.target = target
        self.failures = 0
        self._solver = build_evader(params, target)

    def reset(self, rng: np.random.Generator) -> None:
        """Start a run: the counter is cleared and the solver forgets its warm start (no randomness)."""
        self.failures = 0
        if isinstance(self._solver, EvaderMaximiser):
            self._solver.reset()

    def __call__(self, t: float, own_pos: np.ndarray, own_vel: np.ndarray,
                 pursuers_pos: np.ndarray, pursuers_vel: np.ndarray) -> np.ndarray:
        """Desired acceleration, m/s^2, ``(3,)``, zero vertical component; zero with no pursuer."""
        pos, vel = as_pursuers(pursuers_pos, pursuers_vel)
        if pos.shape[0] == 0:
            return np.zeros(3)
        k = int(np.argmin(np.linalg.norm(pos - np.asarray(own_pos, dtype=float), axis=1)))
        sol = self._solver.solve(pos[k], vel[k], np.asarray(own_pos, dtype=float), np.asarray(own_vel, dtype=float))
        u = np.zeros(3)
        u[:2] = np.asarray(sol.u, dtype=float)[:2]
        if not sol.success:
            self.failures += 1
            log.debug("smart evader solve unsuccessful at t = %.3f s: %s", t, sol.status)
        return u if np.all(np.isfinite(u)) else np.zeros(3)
