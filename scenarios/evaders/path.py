"""Predefined-path targets (thesis 5.8.1): feed-forward plus PD on a reference trajectory."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal, Protocol

import numpy as np

from chase.models import _validate as val
from chase.models.min_snap import Trajectory, circle, diamond, helix
from chase.scenarios.evaders.base import BehaviourBase

SHAPES = ("helix", "circle", "diamond")


class Reference(Protocol):
    """A time-parametrised path: ``derivative(t, j)`` is ``d^j p / dt^j`` at ``t`` (s), shape (3,)."""

    def derivative(self, t: Any, order: int) -> np.ndarray:
        ...


@dataclass(frozen=True)
class PathGains:
    """Gains of the path follower, per unit mass.

    Defaults: ``omega_n = 2.5 rad/s``, ``zeta = 1``, those of
    :class:`chase.models.CascadeGains`' position loop, which this loop replaces when
    it drives the rigid-body quadrotor; at the 0.1 s step of thesis 5.8 the
    sampled point-mass loop is still well damped (``kd dt = 0.5``).
    """

    kp: float = 6.25  # 1/s^2
    kd: float = 5.0  # 1/s
    t_start: float = 0.0  # s: simulation time at which the reference starts

    def __post_init__(self) -> None:
        validate_gains(self.kp, self.kd, self.t_start)


def validate_gains(kp: float, kd: float, t_start: float) -> None:
    """One-line ``ValueError`` naming ``kp``, ``kd`` or ``t_start`` when out of range."""
    val.positive("kp", kp)
    val.positive("kd", kd)
    val.finite("t_start", t_start)


class PathFollowing(BehaviourBase):
    """Follow a reference: ``a = p_r'' + kd (p_r' - v) + kp (p_r - p)``, thesis (5.4c), (5.13).

    Evaluated at the reference time ``t - t_start``; the output is the desired
    acceleration (m/s^2, shape (3,)), so the error dynamics are
    ``e'' + kd e' + kp e = 0`` on the point mass and the outer loop of the
    cascade on the rigid-body quadrotor. Before the start and after the end of
    the reference the target holds its first or last point.
    """

    def __init__(self, reference: Reference, gains: PathGains | None = None) -> None:
        self.reference = reference
        self.gains = gains or PathGains()

    def __call__(self, t: float, own_pos: np.ndarray, own_vel: np.ndarray,
                 pursuers_pos: np.ndarray, pursuers_vel: np.ndarray) -> np.ndarray:
        """Desired acceleration, m/s^2, shape (3,)."""
        g = self.gains
        tau = float(t) - g.t_start
        pos, vel, acc = (self.reference.derivative(tau, j) for j in range(3))
        return acc + g.kd * (vel - np.asarray(own_vel, dtype=float)) + g.kp * (pos - np.asarray(own_pos, dtype=float))


@dataclass(frozen=True)
class PathParams:
    """A ready shape of :mod:`chase.models.min_snap` and the follower's gains (flat, for scenario tables).

    ``size`` is the radius of the helix and the circle and the centre-to-vertex
    distance of the diamond; ``height`` is the climb over the whole path
    (helix, diamond; the circle is flat); ``turns`` applies to the helix. The
    defaults start at ``[5, 0, 0]``, the thesis' start (5.8.1), and climb, as
    its targets do ("steadily flying upward").
    """

    shape: Literal["helix", "circle", "diamond"] = "helix"
    centre: tuple[float, float, float] = (0.0, 0.0, 0.0)  # m
    size: float = 5.0  # m
    height: float = 5.0  # m
    turns: float = 2.0  # helix only
    speed: float = 2.0  # m/s, cruise speed of the time allocation
    accel: float = 2.0  # m/s^2, start/stop of the time allocation
    kp: float = PathGains.kp  # 1/s^2
    kd: float = PathGains.kd  # 1/s
    t_start: float = 0.0  # s

    def __post_init__(self) -> None:
        if self.shape not in SHAPES:
            raise ValueError(f"shape: must be one of {sorted(SHAPES)}, got {self.shape!r}")
        object.__setattr__(self, "centre", tuple(val.vector("centre", self.centre, 3).tolist()))
        for name in ("size", "turns", "speed", "accel"):
            val.positive(name, getattr(self, name))
        val.finite("height", self.height)
        validate_gains(self.kp, self.kd, self.t_start)

    def trajectory(self) -> Trajectory:
        """The minimum-snap reference of the shape."""
        if self.shape == "helix":
            return helix(self.centre, self.size, self.height, self.turns, self.speed, accel=self.accel)
        if self.shape == "circle":
            return circle(self.centre, self.size, self.speed, accel=self.accel)
        return diamond(self.centre, self.size, self.height, self.speed, accel=self.accel)


def predefined_path(params: PathParams | None = None) -> PathFollowing:
    """A :class:`PathFollowing` target on the shape ``params.shape`` (helix, circle, diamond)."""
    params = params or PathParams()
    return PathFollowing(params.trajectory(), PathGains(params.kp, params.kd, params.t_start))
