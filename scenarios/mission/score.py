"""Target selection by the decision score of thesis eqs. (7.1)-(7.6)."""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from chase.scenarios.mission.params import MissionParams


def decision_scores(uav_pos: ArrayLike, target_pos: ArrayLike, target_vel: ArrayLike, params: MissionParams,
                    active: ArrayLike | None = None) -> np.ndarray:
    """Decision score ``S_i`` of every target, eq. (7.5); ``+inf`` for inactive targets.

    ``d_i = |x_a - x_qi|`` (7.1), ``d_fi = |x_qi - x_f|`` (7.3),
    ``t_fi = d_fi / max(|v_qi|, speed_floor)`` (7.2, guarded: a hovering target
    gets a long but finite time), and
    ``S_i = w_d d_i / d_eng + w_f d_fi / d_fo + w_t t_fi / t_fo`` (7.4)-(7.5).

    Parameters
    ----------
    uav_pos : array_like, shape (3,)
        UAV position, m.
    target_pos, target_vel : array_like, shape (n, 3)
        Target positions (m) and velocities (m/s).
    params : MissionParams
    active : array_like of bool, shape (n,), optional
        Targets still in the mission (all when omitted).

    Returns
    -------
    numpy.ndarray, shape (n,)
        Dimensionless scores; lower means "track first".
    """
    q = np.atleast_2d(np.asarray(target_pos, dtype=float))
    v = np.atleast_2d(np.asarray(target_vel, dtype=float))
    d = np.linalg.norm(q - np.asarray(uav_pos, dtype=float), axis=1)
    d_f = np.linalg.norm(q - np.asarray(params.facility), axis=1)
    t_f = d_f / np.maximum(np.linalg.norm(v, axis=1), params.speed_floor)
    s = params.w_d * d / params.d_eng + params.w_f * d_f / params.d_fo + params.w_t * t_f / params.t_fo
    if active is not None:
        s = np.where(np.asarray(active, dtype=bool), s, np.inf)
    return s


def select_target(scores: ArrayLike) -> int | None:
    """``argmin_i S_i`` over the finite scores, eq. (7.6); ``None`` when no target is left.

    Ties go to the lowest index.
    """
    s = np.asarray(scores, dtype=float)
    finite = np.isfinite(s)
    if not finite.any():
        return None
    return int(np.argmin(np.where(finite, s, np.inf)))
