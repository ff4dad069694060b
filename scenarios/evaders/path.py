"""Predefined-path targets (thesis 5.8.1): feed-forward plus PD on a reference trajectory."""
from __future__ import annotations

import inspect
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Protocol

import numpy as np

from models import _validate as val
from models.min_snap import Trajectory, circle, diamond, helix, line, rectangle

from .base import BehaviourBase

SHAPES: Mapping[str, Callable[..., Trajectory]] = MappingProxyType({
    "helix": helix, "diamond": diamond, "circle": circle, "rectangle": rectangle, "line": line,
})


class Reference(Protocol):
    """A time-parametrised path: ``derivative(t, j)`` is ``d^j p / dt^j`` at ``t`` (s), shape (3,)."""

    def derivative(self, t: Any, order: int) -> np.ndarray:
        ...


@dataclass(frozen=True)
class PathGains:
    """Gains of the path follower, per unit mass.

    Defaults: ``omega_n = 2.5 rad/s``, ``zeta = 1``, those of
    :class:`models.CascadeGains`' position loop, which this loop replaces when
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
    """A ready shape of :mod:`models.min_snap` and the follower's gains.

    ``shape_options`` are the keyword arguments of the shape function (e.g.
    ``radius``, ``height``, ``turns``, ``speed`` for the helix). The defaults
    of the helix start at ``[5, 0, 0]``, the thesis' start (5.8.1).
    """

    shape: str = "helix"
    shape_options: Mapping[str, Any] = field(default_factory=dict)
    kp: float = PathGains.kp  # 1/s^2
    kd: float = PathGains.kd  # 1/s
    t_start: float = 0.0  # s

    def __post_init__(self) -> None:
        if self.shape not in SHAPES:
            raise ValueError(f"shape: must be one of {sorted(SHAPES)}, got {self.shape!r}")
        allowed = inspect.signature(SHAPES[self.shape]).parameters
        for key in self.shape_options:
            if key not in allowed:
                raise ValueError(f"shape_options.{key}: unknown for shape {self.shape!r}; allowed {sorted(allowed)}")
        object.__setattr__(self, "shape_options", MappingProxyType(dict(self.shape_options)))
        validate_gains(self.kp, self.kd, self.t_start)

    @property
    def gains(self) -> PathGains:
        """The follower's gains."""
        return PathGains(self.kp, self.kd, self.t_start)


def predefined_path(params: PathParams | None = None) -> PathFollowing:
    """A :class:`PathFollowing` target on the shape ``params.shape`` (helix, diamond, ...)."""
    params = params or PathParams()
    return PathFollowing(SHAPES[params.shape](**params.shape_options), params.gains)
