"""Baseline pursuers: pure pursuit and pure proportional navigation.

Both are classical guidance laws, not optimal controllers; they give every
scenario a cheap, deterministic pursuer and exercise the engine. Each aims at
the nearest active target, holds a commanded planar speed along its own
velocity, and projects the result onto the airframe's feasible set with the
model's ``saturate``, so it never asks the plant for the impossible.

The lateral law acts in the horizontal plane, where the airframe's turn
limits live; a separate vertical channel either holds ``z_target +
altitude_offset`` (a camera carrier) or, without an offset, flies the line
of sight's elevation down (or up) to the target (an interceptor). A 3D law
would turn in the plane of velocity and line of sight, i.e. loop vertically
once the target is behind, which the point-mass envelope does not forbid but
no fixed wing would fly.
"""
from __future__ import annotations

import math
import time
from abc import ABC, abstractmethod
from typing import Any, Generic, TypeVar

import numpy as np

from chase.models import _validate as val
from chase.ocp.nlp.solution import Solution
from chase.scenarios.pursuers.params import ProportionalNavigationParams, PurePursuitParams, PursuitParams
from chase.solvers.observation import Observation


def _unit(a: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(a))
    return a / n if n > 1e-12 else np.zeros_like(a)


def pursuit_turn(r: np.ndarray, v: np.ndarray, gain: float) -> np.ndarray:
    """Pure pursuit's lateral acceleration ``k_psi |v| e n``.

    ``e`` is the angle between the velocity ``v`` and the line of sight ``r``,
    ``n`` the unit normal to ``v`` toward ``r`` (to the left when ``r`` is
    straight behind): a turn rate ``k_psi e`` that points ``v`` at the target.
    """
    vh, rh = _unit(v), _unit(r)
    e = math.atan2(float(np.linalg.norm(np.cross(vh, rh))), float(np.dot(vh, rh)))
    n = _unit(rh - np.dot(rh, vh) * vh)
    if not n.any():
        n = _unit(np.array([-vh[1], vh[0], 0.0]))
    return gain * float(np.linalg.norm(v)) * e * n


_P = TypeVar("_P", bound=PursuitParams)


class _Pursuer(ABC, Generic[_P]):
    """The common frame of both laws: target choice, speed and altitude holds, projection.

    Generic in its parameters, which each law extends with its own.
    """

    def __init__(self, params: _P, model: Any, dt: float) -> None:
        self.params = params
        self.model = model
        self.plan_dt = val.positive("dt", dt)
        self.speed = params.speed if params.speed is not None else float(model.params.v_max)

    def _climb_rate(self, r: np.ndarray, speed: float) -> float:
        """Commanded vertical speed (m/s) toward the target ``r`` away.

        Offset hold: ``dz / (2 tau_z)`` with ``dz = r_z + offset``, so that
        ``u_z = 2/tau_z (v_z,cmd - v_z)`` is the critically damped PD
        ``dz / tau_z^2 - 2 v_z / tau_z``. Intercept: the line of sight's slope
        ``|v_xy| r_z / |r_xy|``, within ``+-|v_xy| tan(fpa_max)``.
        """
        p = self.params
        if p.altitude_offset is not None:
            return (r[2] + p.altitude_offset) / (2.0 * p.tau_z)
        limit = speed * math.tan(p.fpa_max)
        slope = speed * r[2] / max(math.hypot(r[0], r[1]), 1e-9)
        return float(np.clip(slope, -limit, limit))

    @abstractmethod
    def lateral(self, r: np.ndarray, v_rel: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The law's acceleration normal to ``v`` for line of sight ``r``, relative velocity ``v_rel``."""

    def solve(self, obs: Observation, time_limit: float | None = None) -> Solution:
        """Guidance command for ``obs``; coasts when no target is left. ``time_limit`` is not needed."""
        start = time.perf_counter()
        p = self.params
        v = np.array(obs.velocity)
        j = obs.nearest_opponent()
        a = np.zeros(3)
        speed = math.hypot(v[0], v[1])
        if j is not None:
            r = obs.opponent_pos[j] - obs.position
            v_rel = obs.opponent_vel[j] - v
            planar = np.array([1.0, 1.0, 0.0])
            a = self.lateral(r * planar, v_rel * planar, v * planar)
            a[2] = 2.0 / p.tau_z * (self._climb_rate(r, speed) - v[2])
        a[:2] += (self.speed - speed) / p.tau_speed * _unit(v[:2])
        d = self.model.dim
        u = np.zeros(3)
        u[:d] = self.model.saturate(v[:d], a[:d], self.plan_dt)
        return Solution(u=u, cost=math.nan, success=True, status="guidance", iterations=0,
                        solve_time=time.perf_counter() - start)


class PurePursuit(_Pursuer[PurePursuitParams]):
    """Pure (velocity) pursuit: :func:`pursuit_turn` points the velocity at the target."""

    def lateral(self, r: np.ndarray, v_rel: np.ndarray, v: np.ndarray) -> np.ndarray:
        return pursuit_turn(r, v, self.params.heading_gain)


class ProportionalNavigation(_Pursuer[ProportionalNavigationParams]):
    """Pure proportional navigation (PPN).

    ``a_lat = N |v| (Omega x v/|v|)``, LOS rate ``Omega = (r x v_rel) / |r|^2``
    (Zarchan, *Tactical and Strategic Missile Guidance*, ch. 2): normal to the
    pursuer's own velocity, so it steers without changing speed. Behind the
    beam (``r . v <= 0``) nulling the LOS rate can settle on flying away from
    the target, so there the law hands over to :func:`pursuit_turn` until the
    target is ahead again.
    """

    def lateral(self, r: np.ndarray, v_rel: np.ndarray, v: np.ndarray) -> np.ndarray:
        r2 = float(np.dot(r, r))
        if r2 < 1e-12:
            return np.zeros(3)
        if float(np.dot(r, v)) <= 0:
            return pursuit_turn(r, v, self.params.heading_gain)
        omega = np.cross(r, v_rel) / r2
        return self.params.gain * float(np.linalg.norm(v)) * np.cross(omega, _unit(v))
