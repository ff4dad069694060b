"""The net-carrying projectile flown inside the mission loop (thesis 7.5, 7.6.3).

Like :func:`chase.models.projectile.simulate_engagement`, but stepped by the mission:
each mission update advances the projectile from the previous update to the
current one, in sub-steps of at most ``dt_max``, with the guidance
(:func:`chase.models.projectile.pn_guidance`) sampled at every sub-step. The target
is only known at the updates, so within an interval its state is interpolated
linearly between the two updates. The net deploys at the first sub-step
sample inside ``capture_radius``; with ``dt_max = 0.02 s`` and closing speeds
below 30 m/s the relative motion per sub-step (< 0.6 m) is well inside the
2 m radius, so a pass through the sphere is not stepped over.
"""
from __future__ import annotations

import math

import casadi as ca
import numpy as np

from chase.models import _validate as val
from chase.models.params import ProjectileParams
from chase.models.projectile import launch, pn_guidance, projectile_step

IN_FLIGHT, NET, MISS = "in_flight", "net", "miss"


class NetProjectile:
    """At most one projectile in flight; guidance and step built once as one Function.

    Parameters
    ----------
    params : ProjectileParams
    dt_max : float
        Largest sub-step, s.
    flight_time_max : float
        A projectile still flying after this long has missed, s.
    open_time : float
        A projectile whose range grew at every sub-step for this long has missed, s.
    """

    def __init__(self, params: ProjectileParams, dt_max: float, flight_time_max: float, open_time: float) -> None:
        self.params = params
        self.dt_max = val.positive("dt_max", dt_max)
        self.flight_time_max = val.positive("flight_time_max", flight_time_max)
        self.open_time = val.positive("open_time", open_time)
        x_p, x_t, h = ca.SX.sym("x_p", 6), ca.SX.sym("x_target", 6), ca.SX.sym("dt")
        x_next = projectile_step(params)(x_p, pn_guidance(params)(x_p, x_t), h)
        self._step = ca.Function("net_projectile_step", [x_p, x_t, h], [x_next], ["x_p", "x_target", "dt"],
                                 ["x_next"])
        self.state: np.ndarray | None = None
        self.flight_time = 0.0
        self.range = math.inf
        self._opening = 0.0

    @property
    def in_flight(self) -> bool:
        return self.state is not None

    def launch(self, uav_state: np.ndarray, target_state: np.ndarray) -> None:
        """Launch from the UAV's state at the target (:func:`chase.models.projectile.launch`)."""
        self.state = launch(uav_state[:3], uav_state[3:], target_state[:3], self.params, target_state[3:])
        self.flight_time, self._opening = 0.0, 0.0
        self.range = float(np.linalg.norm(target_state[:3] - uav_state[:3]))

    def cancel(self) -> None:
        """Drop the projectile (its target left the mission otherwise)."""
        self.state = None

    def advance(self, target_from: np.ndarray, target_to: np.ndarray, dt: float) -> str:
        """Fly ``dt`` seconds while the target moves from ``target_from`` to ``target_to`` (states ``(6,)``).

        Returns
        -------
        str
            ``"net"`` (deployed within ``capture_radius``; the projectile is
            spent), ``"miss"`` (range opening for ``open_time`` or flight longer
            than ``flight_time_max``; spent) or ``"in_flight"``.
        """
        if self.state is None:
            raise ValueError("advance: no projectile in flight")
        if dt <= 0.0:
            return IN_FLIGHT
        n = max(1, math.ceil(dt / self.dt_max - 1e-9))
        h = dt / n
        x = self.state
        for i in range(n):
            x_t = target_from + (i / n) * (target_to - target_from)
            x = np.asarray(self._step(x, x_t, h)).ravel()
            r = float(np.linalg.norm(target_from[:3] + ((i + 1) / n) * (target_to[:3] - target_from[:3]) - x[:3]))
            self.flight_time += h
            self._opening = self._opening + h if r > self.range else 0.0
            self.range = r
            if r <= self.params.capture_radius:
                self.state = None
                return NET
            if self._opening >= self.open_time - 1e-9 or self.flight_time >= self.flight_time_max - 1e-9:
                self.state = None
                return MISS
        self.state = x
        return IN_FLIGHT
