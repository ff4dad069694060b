"""Target behaviours: the evader side's counterpart of a controller.

A behaviour maps an :class:`~chase.solvers.observation.Observation` (own state, the
pursuers' true states) to a desired world-frame acceleration in m/s^2, shape
``(3,)``; the plant projects it onto the target model's limits. Later chapters
add the smart evader, the quadrotor heuristics and the swarm laws here and in
the registry.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from chase.solvers.observation import Observation


class Behaviour(Protocol):
    """What the closed loop needs of a target's decision law."""

    def command(self, obs: Observation) -> np.ndarray:
        """Desired world-frame acceleration, m/s^2, ``(3,)``."""
        ...


@dataclass(frozen=True)
class ConstantVelocityParams:
    """No parameters: the target keeps its initial velocity."""


class ConstantVelocity:
    """Zero commanded acceleration: straight, unaccelerated motion (thesis 3.5.2)."""

    def __init__(self, params: ConstantVelocityParams) -> None:
        self.params = params

    def command(self, obs: Observation) -> np.ndarray:
        """Always ``0``."""
        return np.zeros(3)
