"""Non-manoeuvring targets: constant velocity, and climbing at a constant angle (thesis 5.8.2, scenario 1)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from chase.models import _validate as val
from chase.scenarios.evaders.base import BehaviourBase


@dataclass(frozen=True)
class ConstantVelocityParams:
    """A target holding one velocity (thesis 3.5.2's straight road)."""

    velocity: tuple[float, float, float] = (7.0, 0.0, 0.0)  # m/s, ENU
    k_v: float = 1.0  # 1/s, velocity-hold gain

    def __post_init__(self) -> None:
        object.__setattr__(self, "velocity", tuple(val.vector("velocity", self.velocity, 3).tolist()))
        val.positive("k_v", self.k_v)


@dataclass(frozen=True)
class ClimbParams:
    """A target climbing at ``climb_angle`` above the horizontal along ``heading``.

    The thesis gives no speed nor angle for its climbing quadrotor (5.8.2,
    scenario 1); these defaults stay inside the agile target's 7 m/s.
    """

    speed: float = 5.0  # m/s
    climb_angle: float = 0.26  # rad above the horizontal (about 15 degrees)
    heading: float = 0.0  # rad, counter-clockwise from East
    k_v: float = 1.0  # 1/s, velocity-hold gain

    def __post_init__(self) -> None:
        val.positive("speed", self.speed)
        val.in_range("climb_angle", self.climb_angle, -0.5 * math.pi, 0.5 * math.pi)
        val.finite("heading", self.heading)
        val.positive("k_v", self.k_v)

    @property
    def velocity(self) -> tuple[float, float, float]:
        """``speed [cos(gamma) cos(psi), cos(gamma) sin(psi), sin(gamma)]``, m/s."""
        c = math.cos(self.climb_angle)
        return (self.speed * c * math.cos(self.heading), self.speed * c * math.sin(self.heading),
                self.speed * math.sin(self.climb_angle))


class VelocityHold(BehaviourBase):
    """Hold a velocity: ``a = k_v (v_ref - v)`` (m/s^2); from rest it ramps up.

    The first-order hold lets the vehicle's acceleration limits shape the
    ramp-up, after which the target flies a straight line (or a straight climb).
    """

    def __init__(self, params: ConstantVelocityParams | ClimbParams | None = None) -> None:
        self.params = params or ConstantVelocityParams()
        self._v_ref = np.asarray(self.params.velocity, dtype=float)

    def __call__(self, t: float, own_pos: np.ndarray, own_vel: np.ndarray,
                 pursuers_pos: np.ndarray, pursuers_vel: np.ndarray) -> np.ndarray:
        """Desired acceleration, m/s^2, shape (3,)."""
        return self.params.k_v * (self._v_ref - np.asarray(own_vel, dtype=float))
