"""Ballistic fall of a neutralised target (thesis 7.7: "the captured quadrotor has fallen to the ground")."""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from chase.models import _validate as val


def ballistic_fall(state: ArrayLike, dt: float, *, g: float = 9.81, ground: float = 0.0) -> np.ndarray:
    """Advance a falling target ``dt`` seconds: drag-free ballistic flight, at rest once on the ground.

    ``p+ = p + v dt - g dt^2 / 2 e_z``, ``v+ = v - g dt e_z``, exact; if the
    trajectory meets ``z = ground`` within the step, the state stops at the
    contact point with zero velocity (the net holds the wreck).

    Parameters
    ----------
    state : array_like, shape (6,)
        ``[p (m), v (m/s)]``, East-North-Up.
    dt : float
        Step, s (>= 0).
    g : float
        Gravity, m/s^2.
    ground : float
        Ground height, m.

    Returns
    -------
    numpy.ndarray, shape (6,)
    """
    x = val.vector("state", state, 6)
    dt = val.nonnegative("dt", dt)
    g = val.positive("g", g)
    p, v = x[:3], x[3:]
    if p[2] <= ground and v[2] <= 0.0:
        return np.concatenate([[p[0], p[1], ground], np.zeros(3)])
    z_next = p[2] + v[2] * dt - 0.5 * g * dt**2
    if z_next > ground:
        return np.concatenate([p + v * dt - [0.0, 0.0, 0.5 * g * dt**2], v - [0.0, 0.0, g * dt]])
    # First root of ground = z + v_z s - g s^2 / 2 with s >= 0.
    s = (v[2] + math.sqrt(v[2] ** 2 + 2.0 * g * max(p[2] - ground, 0.0))) / g
    return np.concatenate([[p[0] + v[0] * s, p[1] + v[1] * s, ground], np.zeros(3)])
