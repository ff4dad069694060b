"""The rigid-body quadrotor as a target plant of the closed loop (thesis 5.2-5.3).

Every evader behaviour outputs a desired world-frame acceleration (:mod:`chase.scenarios.evaders`);
with ``model = "quadrotor"`` that acceleration is flown by the 12-state
rigid body of :mod:`chase.models.quadrotor` through the PD cascade of
:mod:`chase.models.quadrotor_control` instead of being applied to a point mass. The
attitude loop (roll and pitch at ``omega_n = 20 rad/s``) is designed for a
100 Hz controller, so one engine step of ``dt`` (0.1 s in chapter 5) is
flown as ``n = ceil(dt / inner_dt)`` inner steps of ``h = dt / n``: at each,
the cascade turns the held desired acceleration into rotor forces, and RK4
integrates the rigid body over ``h`` with the forces held.

The applied acceleration logged by the engine is the step's mean,
``(v(t + dt) - v(t)) / dt``, what the vehicle really did, so the attitude
lag and any thrust sag show in ``target_acc``.
"""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from chase.models import _validate as val
from chase.models.quadrotor import Quadrotor
from chase.models.quadrotor_control import QuadrotorController
from chase.scenarios.sim.agents import PositionVelocityState
from chase.scenarios.sim.params import QuadrotorTargetParams


class QuadrotorTarget:
    """The built vehicle and autopilot of a quadrotor target, once per agent.

    Attributes
    ----------
    params : QuadrotorTargetParams
    vehicle : chase.models.Quadrotor
        With one RK4 sub-step per call (the inner step is already short).
    autopilot : chase.models.QuadrotorController
    dim : int
        3.
    """

    dim = 3

    def __init__(self, params: QuadrotorTargetParams) -> None:
        self.params = params
        self.vehicle = Quadrotor(params.vehicle(), n_sub=1)
        self.autopilot = QuadrotorController(self.vehicle, params.gains())
        self._box = None if params.a_min is None else (np.asarray(params.a_min), np.asarray(params.a_max))

    def box(self, acc: ArrayLike) -> np.ndarray:
        """The desired acceleration clipped per axis to ``[a_min, a_max]`` (unchanged without a box)."""
        acc = np.asarray(acc, dtype=float)
        return acc.copy() if self._box is None else np.clip(acc, *self._box)


class QuadrotorAgent(PositionVelocityState):
    """The rigid-body plant: the :class:`~chase.scenarios.sim.agents.Agent` of a quadrotor target.

    Starts level (zero roll and pitch, yaw ``params.yaw``, zero body rates) at
    ``pos`` with velocity ``vel``: a consistent state of unaccelerated flight.

    Parameters
    ----------
    name : str
    model : QuadrotorTarget
    pos, vel : array_like
        Initial position (m) and velocity (m/s).
    project : None
        A quadrotor does not follow terrain; anything else is an error.
    """

    def __init__(self, name: str, model: QuadrotorTarget, pos: ArrayLike, vel: ArrayLike,
                 project: None = None) -> None:
        if project is not None:
            raise ValueError("model: a quadrotor target has no terrain projection")
        self.name = name
        self.model = model
        self.state = model.vehicle.hover_state(val.vector("pos", pos, 3), model.params.yaw)
        self.state[3:6] = val.vector("vel", vel, 3)

    def step(self, u: np.ndarray, dt: float) -> np.ndarray:
        """Fly the desired acceleration ``u`` (m/s^2) for ``dt`` s; returns the mean acceleration achieved."""
        acc = self.model.box(u)
        n = max(1, math.ceil(dt / self.model.params.inner_dt - 1e-9))
        h = dt / n
        v0 = self.state[3:6].copy()
        x = self.state
        autopilot, rk4, yaw = self.model.autopilot, self.model.vehicle.rk4, self.model.params.yaw
        for _ in range(n):
            forces = autopilot.from_acceleration(x, acc, yaw)
            x = np.asarray(rk4(x, forces, h), dtype=float).ravel()
        self.state = x
        return (x[3:6] - v0) / dt
