"""The horizon tracking problem of chapter 7 shared by the NMPC and gradient OC.

Both controllers of section 7.3 minimise the same discretised cost, thesis
eq. (7.10), over the 3D point-mass UAV (state ``[p, v]``, control ``u`` the
world-frame acceleration):

``J = sum_{k<N} (w_pos |p_k - r_k|^2 + w_u |u_k|^2) dt + w_final |p_N - r_N|^2``

with ``r_k`` the predicted target position at stage ``k`` (7.9), an input box
(7.8e) and a speed limit ``|v_k| <= v_max`` at stages ``1..N``. The thesis'
weight products ``w1 Q_p``, ``w2 R_u``, ``w3 Q_f`` are scalars here
(``w_pos``, ``w_u``, ``w_final``), adapted online by :mod:`chase.ocp.horizon.adaptive_weights`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from chase.models._validate import nonnegative, positive, stages, step, vector


@dataclass(frozen=True)
class TrackingWeights:
    """Scalar weights of eq. (7.10): position error, control effort, terminal error.

    Attributes
    ----------
    w_pos : float
        Stage position-error weight ``w1 Q_p`` on ``|p_k - r_k|^2 dt`` (>= 0).
    w_u : float
        Control-effort weight ``w2 R_u`` on ``|u_k|^2 dt`` (>= 0).
    w_final : float
        Terminal position-error weight ``w3 Q_f`` on ``|p_N - r_N|^2`` (>= 0).
    """

    w_pos: float = 1.0
    w_u: float = 0.1
    w_final: float = 10.0

    def __post_init__(self) -> None:
        for name in ("w_pos", "w_u", "w_final"):
            object.__setattr__(self, name, nonnegative(name, getattr(self, name)))

    def as_array(self) -> np.ndarray:
        """``[w_pos, w_u, w_final]``, the order of the ``weights`` parameter."""
        return np.array([self.w_pos, self.w_u, self.w_final])


def _box(name: str, value: ArrayLike) -> tuple[float, float, float]:
    x, y, z = vector(name, value, 3)
    return float(x), float(y), float(z)


@dataclass(frozen=True)
class TrackingProblem:
    """Horizon, limits and default weights of the tracking OCP (thesis 7.3, eq. 7.10).

    Defaults are the canonical NMPC problem of the benchmarks (``benchmarks/README.md``; N = 20,
    dt = 0.1 s, ``|u_i| <= 5`` m/s^2, ``|v| <= 20`` m/s, weights 1, 0.1, 10).

    Attributes
    ----------
    N : int
        Horizon length in stages (>= 1).
    dt : float
        Stage length in seconds (> 0).
    u_min, u_max : tuple of 3 floats
        World-frame acceleration box (m/s^2), ``u_min <= u_max`` per axis.
    v_max : float
        Speed limit (m/s, > 0), imposed at stages ``1..N``.
    w_pos, w_u, w_final : float
        Default weights of eq. (7.10), see :class:`TrackingWeights`.
    """

    N: int = 20
    dt: float = 0.1  # s
    u_min: tuple[float, float, float] = (-5.0, -5.0, -5.0)  # m/s^2
    u_max: tuple[float, float, float] = (5.0, 5.0, 5.0)  # m/s^2
    v_max: float = 20.0  # m/s
    w_pos: float = 1.0
    w_u: float = 0.1
    w_final: float = 10.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "N", stages("N", self.N))
        object.__setattr__(self, "dt", step("dt", self.dt))
        u_min, u_max = _box("u_min", self.u_min), _box("u_max", self.u_max)
        for i, (lo, hi) in enumerate(zip(u_min, u_max)):
            if lo > hi:
                raise ValueError(f"u_min[{i}]: must be <= u_max[{i}], got {lo:g} > {hi:g}")
        object.__setattr__(self, "u_min", u_min)
        object.__setattr__(self, "u_max", u_max)
        object.__setattr__(self, "v_max", positive("v_max", self.v_max))
        weights = TrackingWeights(self.w_pos, self.w_u, self.w_final)
        for name in ("w_pos", "w_u", "w_final"):
            object.__setattr__(self, name, getattr(weights, name))

    @property
    def weights(self) -> TrackingWeights:
        """The default weights as a :class:`TrackingWeights`."""
        return TrackingWeights(self.w_pos, self.w_u, self.w_final)


def constant_velocity(target_pos: ArrayLike, target_vel: ArrayLike, N: int, dt: float) -> np.ndarray:
    """Predicted target positions ``r_k = p + k dt v``, ``k = 0..N``, shape ``(N + 1, 3)`` (m)."""
    p, v = vector("target_pos", target_pos, 3), vector("target_vel", target_vel, 3)
    return p + np.outer(np.arange(N + 1) * positive("dt", dt), v)


def target_trajectory(target: ArrayLike | tuple[ArrayLike, ArrayLike], N: int, dt: float) -> np.ndarray:
    """Accept a predicted trajectory ``(N + 1, 3)`` or a ``(target_pos, target_vel)`` tuple.

    A tuple is read as position and velocity and predicted with constant
    velocity; anything else must already be the ``(N + 1, 3)`` trajectory.
    """
    if isinstance(target, tuple):
        if len(target) != 2:
            raise ValueError(f"target: a tuple must be (target_pos, target_vel), got {len(target)} items")
        return constant_velocity(target[0], target[1], N, dt)
    traj = np.asarray(target, dtype=float)
    if traj.shape != (N + 1, 3) or not np.all(np.isfinite(traj)):
        raise ValueError(f"target: must be a finite ({N + 1}, 3) trajectory or a (pos, vel) tuple, "
                         f"got shape {traj.shape}")
    return traj


def solve_limits(problem: TrackingProblem, u_min: ArrayLike | None = None, u_max: ArrayLike | None = None,
                 v_max: float | None = None) -> tuple[np.ndarray, np.ndarray, float]:
    """The input box (m/s^2, two 3-vectors) and speed limit (m/s) of one solve, validated.

    Each argument overrides the problem's value for this solve (e.g. adapted bounds); omitted, the
    problem's is used.
    """
    lo = vector("u_min", problem.u_min if u_min is None else u_min, 3)
    hi = vector("u_max", problem.u_max if u_max is None else u_max, 3)
    if np.any(lo > hi):
        raise ValueError(f"u_min: must be <= u_max, got {lo.tolist()} > {hi.tolist()}")
    return lo, hi, positive("v_max", problem.v_max if v_max is None else v_max)


def weights_array(weights: TrackingWeights | ArrayLike | None, default: TrackingWeights) -> np.ndarray:
    """``[w_pos, w_u, w_final]`` from a :class:`TrackingWeights`, a 3-vector, or the default (validated)."""
    if weights is None:
        return default.as_array()
    if isinstance(weights, TrackingWeights):
        return weights.as_array()
    return TrackingWeights(*vector("weights", weights, 3)).as_array()
