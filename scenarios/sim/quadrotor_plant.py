"""The rigid-body quadrotor as a target plant of the closed loop (thesis 5.2-5.3, SPEC 2.3-2.4).

Every evader behaviour outputs a desired world-frame acceleration (SPEC 2.4);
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
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from chase.models import _validate as val
from chase.models.quadrotor import Quadrotor, QuadrotorParams
from chase.models.quadrotor_control import CascadeGains, QuadrotorController

INNER_DT_MAX = 0.01  # s: the attitude loop's design rate is 100 Hz


@dataclass(frozen=True)
class QuadrotorTargetParams:
    """Table ``[target]`` with ``model = "quadrotor"``: vehicle, attitude loop and inner rate.

    The vehicle fields are :class:`chase.models.QuadrotorParams` (the thesis' 0.18 kg
    frame of 5.2), the loop fields :class:`chase.models.CascadeGains`' attitude part
    (its position gains are unused: the behaviour is the outer loop).
    ``compensate_tilt`` defaults to True here, unlike the thesis' ``u1 = m (g + a_z)``:
    a behaviour's acceleration command has no position loop behind it to
    correct the sag of ``g (1 - cos(tilt))``, 0.8 m/s^2 at 4 m/s^2 sideways.
    ``a_min`` / ``a_max`` optionally box the desired acceleration per world
    axis before the cascade (thesis 5.8.2 gives the target's limits that way);
    unset, the cascade's tilt and rotor limits are the only ones.
    """

    mass: float = 0.18  # kg
    arm: float = 0.086  # m
    inertia: tuple[float, float, float] = (2.5e-4, 2.32e-4, 3.738e-4)  # kg m^2
    drag_ratio: float = 0.01  # m
    f_max: float = 2.5  # N per rotor
    g: float = 9.81  # m/s^2
    kp_att: tuple[float, float, float] = (400.0, 400.0, 100.0)  # 1/s^2, roll, pitch, yaw
    kd_att: tuple[float, float, float] = (36.0, 36.0, 18.0)  # 1/s, roll, pitch, yaw
    tilt_max: float = 0.6  # rad, desired roll and pitch clip
    compensate_tilt: bool = True  # thrust / (cos(roll) cos(pitch)); False: the thesis' u1
    yaw: float = 0.0  # rad, held heading (the behaviours command only a translation)
    inner_dt: float = INNER_DT_MAX  # s, longest inner step of the cascade and RK4
    a_min: tuple[float, float, float] | None = None  # m/s^2, per world axis; None: no box
    a_max: tuple[float, float, float] | None = None  # m/s^2, per world axis; None: no box

    def __post_init__(self) -> None:
        self.vehicle()
        self.gains()
        val.finite("yaw", self.yaw)
        val.in_range("inner_dt", self.inner_dt, 0.0, INNER_DT_MAX, open_lo=True)
        if (self.a_min is None) != (self.a_max is None):
            raise ValueError("a_min: give both a_min and a_max, or neither")
        if self.a_min is not None:
            lo, hi = val.vector("a_min", self.a_min, 3), val.vector("a_max", self.a_max, 3)
            for i, axis in enumerate("xyz"):
                val.interval(f"a[{axis}]", (lo[i], hi[i]), contains_zero=True)

    def vehicle(self) -> QuadrotorParams:
        """The physical parameters (validated by :class:`chase.models.QuadrotorParams`)."""
        return QuadrotorParams(mass=self.mass, arm=self.arm, inertia=self.inertia, drag_ratio=self.drag_ratio,
                               f_max=self.f_max, g=self.g)

    def gains(self) -> CascadeGains:
        """The attitude loop (validated by :class:`chase.models.CascadeGains`)."""
        return CascadeGains(kp_att=self.kp_att, kd_att=self.kd_att, tilt_max=self.tilt_max,
                            compensate_tilt=self.compensate_tilt)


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


class QuadrotorAgent:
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

    @property
    def position(self) -> np.ndarray:
        return self.state[0:3].copy()

    @property
    def velocity(self) -> np.ndarray:
        return self.state[3:6].copy()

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
