"""Flocking evasion of a quadrotor swarm (thesis 6.4.3, eqs. 6.30-6.31, corrected).

Each of the ``N_q`` targets is a point mass (6.30) whose desired acceleration
is a sum of flocking terms, vectorised over the swarm::

    a_i = k_v (v_goal_i - v_i)                                 goal (the facility), with damping
        + k_c (c - x_i)                                        cohesion toward the centroid c
        + k_s sum_j max(0, d_sep - |x_i - x_j|) n_ij           separation between members
        + k_e max(0, 1 - |c - x_am| / r_threat) n_ca           repulsion from the mean UAV position
        + k_r max(0, |x_i - c| - r_cluster) (c - x_i)/|c - x_i| stay inside the cluster radius

with ``n_ij`` the unit vector from ``x_j`` to ``x_i``, ``x_am`` the mean UAV
position (the thesis' simplification), ``c`` the mean target position,
``n_ca`` the unit vector from ``x_am`` to ``c`` and
``v_goal_i = v_cruise (g - x_i) / max(|g - x_i|, d_arrive)``: cruise toward
the goal ``g``, slowing down within ``d_arrive`` of it (no goal: hover,
``v_goal = 0``).

Why not (6.31) as printed: its desired position
``x_des_i = w1 x_am + sum_{j != i} w2 x_qj`` is a positive combination of the
UAVs' mean position and the other targets, so with ``w1 > 0`` every target is
pulled *toward* the UAVs, and ``- k_v (v_des - v)`` is negative damping. Here
the UAVs repel (the evasion the text describes), the other targets enter as
cohesion and separation, and the velocity term damps. The repulsion is one
acceleration for the whole swarm, from its centroid: a "coordinated movement"
(6.4.3) that moves the cluster without tearing it apart, which a per-member
repulsion does (members beside the UAV are pushed sideways, off the cluster).

The evasion acts in the horizontal plane by default (``evade_planar``): the
UAVs fly tens of metres above the swarm, and a 3-D repulsion would drive the
targets into the ground. The law outputs desired accelerations; the plant
(e.g. :class:`chase.models.AgileTarget` ``.saturate``) applies the limits.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from chase.models import _validate as val

# Distances below this (m) give no direction: coincident members push nowhere.
_EPS = 1e-9


@dataclass(frozen=True)
class SwarmParams:
    """Gains and radii of the flocking evasion; the thesis prints none, these keep a
    7-quadrotor swarm of chapter 6.6.2 (speed <= 7 m/s, ``|a| <= 2-5`` m/s^2) together."""

    k_v: float = 0.8  # 1/s, velocity-tracking (goal and damping) gain
    v_cruise: float = 4.0  # m/s, cruise speed toward the goal
    d_arrive: float = 20.0  # m, distance to the goal within which the swarm slows down
    k_c: float = 0.01  # 1/s^2, cohesion gain
    k_s: float = 0.5  # 1/s^2, separation gain
    d_sep: float = 6.0  # m, separation distance between members
    k_e: float = 3.0  # m/s^2, largest evasive acceleration (UAVs on top of the swarm)
    r_threat: float = 150.0  # m, distance to the mean UAV within which the swarm evades
    k_r: float = 0.1  # 1/s^2, containment gain outside the cluster radius
    r_cluster: float = 30.0  # m, cluster radius around the centroid
    evade_planar: bool = True  # evade in the horizontal plane only

    def __post_init__(self) -> None:
        for name in ("k_v", "v_cruise", "k_c", "k_s", "k_e", "k_r"):
            object.__setattr__(self, name, val.nonnegative(name, getattr(self, name)))
        for name in ("d_arrive", "d_sep", "r_threat", "r_cluster"):
            object.__setattr__(self, name, val.positive(name, getattr(self, name)))
        if not isinstance(self.evade_planar, bool):
            raise ValueError(f"evade_planar: must be true or false, got {self.evade_planar!r}")


def _unit(a: np.ndarray, norm: ArrayLike) -> np.ndarray:
    """``a / norm`` along the last axis, zero where ``norm`` vanishes (``norm`` may be one scalar norm)."""
    n = np.asarray(norm)
    safe = np.where(n > _EPS, n, 1.0)
    return np.where(n[..., None] > _EPS, a / safe[..., None], 0.0)


def swarm_accelerations(positions: ArrayLike, velocities: ArrayLike, uav_positions: ArrayLike,
                        params: SwarmParams, goal: ArrayLike | None = None) -> np.ndarray:
    """Desired accelerations of the swarm members (corrected 6.31), m/s^2.

    Parameters
    ----------
    positions, velocities : array_like
        Targets' positions (m) and velocities (m/s), ``(N_q, 3)``.
    uav_positions : array_like
        Tracking UAVs' positions, ``(N_u, 3)``, m; only their mean enters.
        ``N_u = 0`` switches the evasion off.
    params : SwarmParams
    goal : array_like, optional
        The protected facility ``(3,)``, m; ``None``: the swarm hovers in place.

    Returns
    -------
    numpy.ndarray
        ``(N_q, 3)`` desired accelerations (unsaturated).
    """
    x = np.asarray(positions, dtype=float)
    v = np.asarray(velocities, dtype=float)
    if x.ndim != 2 or x.shape[1] != 3 or v.shape != x.shape:
        raise ValueError(f"positions, velocities: must both have shape (N_q, 3), got {x.shape}, {v.shape}")
    uavs = np.asarray(uav_positions, dtype=float).reshape(-1, 3)
    p = params
    c = x.mean(axis=0)

    if goal is None:
        v_goal = np.zeros_like(x)
    else:
        to_goal = val.vector("goal", goal, 3) - x
        dist = np.linalg.norm(to_goal, axis=1)
        v_goal = p.v_cruise * to_goal / np.maximum(dist, p.d_arrive)[:, None]
    a = p.k_v * (v_goal - v) + p.k_c * (c - x)

    rel = x[:, None, :] - x[None, :, :]
    dist = np.linalg.norm(rel, axis=2)
    push = np.maximum(0.0, p.d_sep - dist)
    np.fill_diagonal(push, 0.0)
    a += p.k_s * np.sum(push[..., None] * _unit(rel, dist), axis=1)

    if uavs.shape[0] > 0:
        away = c - uavs.mean(axis=0)
        if p.evade_planar:
            away[2] = 0.0
        d_a = np.linalg.norm(away)
        a += p.k_e * max(0.0, 1.0 - d_a / p.r_threat) * _unit(away, d_a)

    inward = c - x
    d_c = np.linalg.norm(inward, axis=1)
    a += p.k_r * np.maximum(0.0, d_c - p.r_cluster)[:, None] * _unit(inward, d_c)
    return a
