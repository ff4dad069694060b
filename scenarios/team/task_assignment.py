"""Break-away task assignment (thesis 6.5, eqs. 6.32-6.33, Algorithm 4 corrected).

When a target leaves the swarm for the protected facility, the most suitable
UAV pursues it and the others keep tracking the cluster.

- Risk (6.32): ``R_i = exp(-k d_r(x_qi))`` with ``d_r`` the distance from target
  ``i`` to the facility, m; the closer, the riskier (``R`` in ``(0, 1]``).
- Break-away target: the one of *highest* risk. Algorithm 4 sorts the targets
  by risk in ascending order and takes the first, i.e. the *least* risky
  target: a bug; here the argmax.
- Suitability (6.33): ``S_j = w_pos F_pos + w_vel F_vel + w_int F_int`` for UAV
  ``j`` against the break-away target at distance ``d_j`` and bearing ``b_j``:
  proximity ``F_pos = exp(-d_j / d_ref)``, speed ``F_vel = min(1, |v_j| / v_ref)``
  and heading alignment ``F_int = (1 + cos(angle(v_j, b_j))) / 2``, each in
  ``[0, 1]``, so with ``w_pos + w_vel + w_int = 1`` also ``S`` is. The thesis
  leaves the three functions open ("some function of position, velocity and
  interception capability"); these are the simplest monotone choices. The UAV
  of highest suitability pursues (Algorithm 4 line 22 takes "the first after
  sorting" without saying the order; the highest is meant).
- Detection: target ``i`` has left the cluster toward the facility when its
  horizontal distance to the area centroid of the *other* targets (6.19,
  :mod:`chase.scenarios.team.cluster`) exceeds ``r_break`` and its velocity toward the
  facility exceeds ``v_toward``. Only detected targets are candidates.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from chase.models import _validate as val
from chase.scenarios.team.cluster import cluster_geometry
from chase.scenarios.team.spec import TaskAssignmentParams

# Weights must sum to one within this tolerance (as w1 + w2 + w3 = 1 of 6.4).
# Speeds (m/s) and distances (m) below this give no direction.
_EPS = 1e-9


@dataclass(frozen=True)
class Assignment:
    """Who pursues whom.

    Attributes
    ----------
    target : int
        Index of the break-away target (highest risk among the candidates).
    uav : int
        Index of the pursuing UAV (highest suitability).
    trackers : tuple of int
        The other UAVs, which keep tracking the cluster.
    risk : numpy.ndarray
        Risk (6.32) of every target, ``(N_q,)``.
    suitability : numpy.ndarray
        Suitability (6.33) of every UAV against ``target``, ``(N_u,)``.
    """

    target: int
    uav: int
    trackers: tuple[int, ...]
    risk: np.ndarray
    suitability: np.ndarray


def _rows(name: str, value: ArrayLike) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 2 or arr.shape[0] < 1 or arr.shape[1] != 3 or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: must be a finite array of shape (n, 3) with n >= 1, got shape {arr.shape}")
    return arr


def risk(target_pos: ArrayLike, params: TaskAssignmentParams) -> np.ndarray:
    """Risk ``R = exp(-k d_r)`` of each target (6.32), ``(N_q,)``."""
    x = _rows("target_pos", target_pos)
    d_r = np.linalg.norm(x - np.asarray(params.facility), axis=1)
    return np.exp(-params.k * d_r)


def suitability(uav_pos: ArrayLike, uav_vel: ArrayLike, target: ArrayLike,
                params: TaskAssignmentParams) -> np.ndarray:
    """Suitability ``S = w_pos F_pos + w_vel F_vel + w_int F_int`` of each UAV (6.33), ``(N_u,)``.

    Parameters
    ----------
    uav_pos, uav_vel : array_like
        UAV positions (m) and velocities (m/s), ``(N_u, 3)``.
    target : array_like
        Position of the target to pursue, ``(3,)``, m.
    params : TaskAssignmentParams
    """
    x, v = _rows("uav_pos", uav_pos), _rows("uav_vel", uav_vel)
    if v.shape != x.shape:
        raise ValueError(f"uav_vel: must have the shape of uav_pos {x.shape}, got {v.shape}")
    los = val.vector("target", target, 3) - x
    d = np.linalg.norm(los, axis=1)
    speed = np.linalg.norm(v, axis=1)
    cos = np.einsum("ij,ij->i", los, v) / np.maximum(d * speed, _EPS)
    f_pos = np.exp(-d / params.d_ref)
    f_vel = np.minimum(1.0, speed / params.v_ref)
    f_int = 0.5 * (1.0 + np.clip(cos, -1.0, 1.0))
    return params.w_pos * f_pos + params.w_vel * f_vel + params.w_int * f_int


def detect_breakaway(target_pos: ArrayLike, target_vel: ArrayLike, params: TaskAssignmentParams) -> np.ndarray:
    """Indices of the targets that have left the cluster toward the facility.

    A target is detected when its horizontal distance to the area centroid of
    the other targets exceeds ``r_break`` and its velocity component toward
    the facility exceeds ``v_toward``. A lone target has no cluster to leave.
    """
    x, v = _rows("target_pos", target_pos), _rows("target_vel", target_vel)
    if v.shape != x.shape:
        raise ValueError(f"target_vel: must have the shape of target_pos {x.shape}, got {v.shape}")
    n = x.shape[0]
    to_facility = np.asarray(params.facility) - x
    toward = np.einsum("ij,ij->i", v, to_facility) / np.maximum(np.linalg.norm(to_facility, axis=1), _EPS)
    found = []
    for i in range(n if n > 1 else 0):
        others = cluster_geometry(np.delete(x, i, axis=0)).centroid
        if np.linalg.norm(x[i, :2] - others) > params.r_break and toward[i] > params.v_toward:
            found.append(i)
    return np.array(found, dtype=int)


def assign_pursuit(uav_pos: ArrayLike, uav_vel: ArrayLike, target_pos: ArrayLike,
                   params: TaskAssignmentParams, candidates: ArrayLike | None = None) -> Assignment:
    """Algorithm 4, corrected: the riskiest candidate is pursued by the most suitable UAV.

    Parameters
    ----------
    uav_pos, uav_vel : array_like
        ``(N_u, 3)``, m and m/s.
    target_pos : array_like
        ``(N_q, 3)``, m.
    params : TaskAssignmentParams
    candidates : array_like of int, optional
        Target indices that may be chosen (e.g. from :func:`detect_breakaway`);
        all targets if omitted.

    Raises
    ------
    ValueError
        If ``candidates`` is empty or out of range.
    """
    x_q = _rows("target_pos", target_pos)
    r = risk(x_q, params)
    idx = np.arange(len(x_q)) if candidates is None else np.asarray(candidates, dtype=int).ravel()
    if idx.size == 0 or idx.min() < 0 or idx.max() >= len(x_q):
        raise ValueError(f"candidates: must be non-empty target indices in [0, {len(x_q) - 1}], got {idx.tolist()}")
    target = int(idx[np.argmax(r[idx])])
    s = suitability(uav_pos, uav_vel, x_q[target], params)
    uav = int(np.argmax(s))
    trackers = tuple(j for j in range(len(s)) if j != uav)
    return Assignment(target, uav, trackers, r, s)


def breakaway_assignment(uav_pos: ArrayLike, uav_vel: ArrayLike, target_pos: ArrayLike,
                         target_vel: ArrayLike, params: TaskAssignmentParams) -> Assignment | None:
    """Detect a break-away (:func:`detect_breakaway`) and assign its pursuit; ``None`` if there is none."""
    found = detect_breakaway(target_pos, target_vel, params)
    if found.size == 0:
        return None
    return assign_pursuit(uav_pos, uav_vel, target_pos, params, candidates=found)
