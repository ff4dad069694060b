"""The contract every evader behaviour keeps, and the helpers they share.

A behaviour maps what the evader knows to a desired world-frame acceleration
(m/s^2, shape ``(3,)``, East-North-Up). The same output drives the
point-mass agile target (through its ``saturate``) or the rigid-body quadrotor
(through :meth:`chase.models.QuadrotorController.from_acceleration`), so a behaviour
never integrates anything itself.
"""
from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from chase.solvers.observation import Observation

SPEED_EPS = 1e-9  # m/s: below this a velocity has no direction


class BehaviourBase(ABC):
    """An evader's decision rule.

    ``reset(rng)`` draws everything random for one run (seeded: never the global
    ``np.random``) and must be called before the first decision; the call
    ``behaviour(t, own_pos, own_vel, pursuers_pos, pursuers_vel)`` is then a
    pure function of its arguments, so runs replay exactly. ``command(obs)``
    is the same decision on the engine's :class:`~chase.solvers.observation.Observation`
    (the protocol of :mod:`chase.scenarios.sim.behaviours`): the pursuers are the
    observation's active opponents.
    """

    def reset(self, rng: np.random.Generator) -> None:
        """Draw this run's random choices; the default has none."""

    @abstractmethod
    def __call__(self, t: float, own_pos: np.ndarray, own_vel: np.ndarray,
                 pursuers_pos: np.ndarray, pursuers_vel: np.ndarray) -> np.ndarray:
        """Desired world-frame acceleration, m/s^2, shape (3,)."""

    def command(self, obs: Observation) -> np.ndarray:
        """:meth:`__call__` on an observation."""
        active = obs.opponent_active
        return self(obs.t, obs.position, obs.velocity, obs.opponent_pos[active], obs.opponent_vel[active])


def as_pursuers(pursuers_pos: np.ndarray, pursuers_vel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pursuer positions and velocities as ``(n, 3)`` float arrays (one ``(3,)`` or none allowed)."""
    pos, vel = (np.asarray(a, dtype=float) for a in (pursuers_pos, pursuers_vel))
    pos, vel = (a.reshape(0, 3) if a.size == 0 else np.atleast_2d(a) for a in (pos, vel))
    if pos.shape[1:] != (3,) or vel.shape != pos.shape:
        raise ValueError(f"pursuers_pos, pursuers_vel: must both have shape (n, 3), got {pos.shape}, {vel.shape}")
    return pos, vel


def nearest(own_pos: np.ndarray, pursuers_pos: np.ndarray) -> tuple[np.ndarray, float]:
    """Displacement ``d_uav = x_a - x_q`` (5.19a) to the nearest pursuer, and its norm (m).

    Returns a zero displacement and ``inf`` when there is no pursuer.
    """
    pos = np.asarray(pursuers_pos, dtype=float).reshape(-1, 3)
    if pos.shape[0] == 0:
        return np.zeros(3), float("inf")
    disp = pos - np.asarray(own_pos, dtype=float)
    dist = np.linalg.norm(disp, axis=1)
    k = int(np.argmin(dist))
    return disp[k], float(dist[k])


def unit(vector: np.ndarray, fallback: np.ndarray | None = None) -> np.ndarray:
    """``vector / |vector|`` (5.19b); ``fallback`` (default zero) when it has no direction."""
    vector = np.asarray(vector, dtype=float)
    norm = float(np.linalg.norm(vector))
    if norm < SPEED_EPS:
        return np.zeros_like(vector) if fallback is None else np.asarray(fallback, dtype=float)
    return vector / norm


def limit_speed(vel: np.ndarray, acc: np.ndarray, v_max: float, k_speed: float) -> np.ndarray:
    """Cap the acceleration along the velocity so the speed settles at or below ``v_max``.

    The thesis clips the integrated velocity (5.20b); a behaviour only outputs an
    acceleration, so the clip becomes a governor on its tangential part,
    ``a . e_v <= k_speed (v_max - |v|)``: it brakes above ``v_max`` and lets
    the speed approach ``v_max`` exponentially (rate ``k_speed``, 1/s) from
    below. With explicit steps of ``dt <= 1 / k_speed`` only the normal part
    ``a_n`` can push the speed past ``v_max``, by at most
    ``a_n^2 dt / (2 k_speed v_max)`` (a few mm/s at the thesis' numbers). It is
    dt-free, so it serves the rigid-body quadrotor, whose plant has no speed
    limit of its own; the point-mass model's ``saturate`` clips exactly.
    """
    vel = np.asarray(vel, dtype=float)
    acc = np.asarray(acc, dtype=float)
    speed = float(np.linalg.norm(vel))
    if speed < SPEED_EPS:
        return acc
    e_v = vel / speed
    along = float(acc @ e_v)
    cap = k_speed * (v_max - speed)
    return acc if along <= cap else acc + (cap - along) * e_v
