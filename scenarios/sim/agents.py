"""The plant side of an agent: a state vector, position/velocity views and ``step``.

Every model of ``models/`` used so far is a double integrator ``x = [p, v]``
driven by a world-frame acceleration, so one plant class serves them all: the
desired acceleration is projected onto the model's feasible set
(``model.saturate``) and integrated exactly by the model's zero-order hold. A
model with a rigid-body state (the quadrotor) only needs another class with
the same three members.
"""
from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

import numpy as np


class Agent(Protocol):
    """What the closed loop needs of a simulated vehicle."""

    name: str
    state: np.ndarray

    @property
    def position(self) -> np.ndarray:
        """Position, m, ``(3,)`` East-North-Up."""
        ...

    @property
    def velocity(self) -> np.ndarray:
        """Velocity, m/s, ``(3,)``."""
        ...

    def step(self, u: np.ndarray, dt: float) -> np.ndarray:
        """Advance ``dt`` seconds under the desired acceleration ``u`` (m/s^2, ``(3,)``);
        returns the acceleration actually applied, ``(3,)``."""
        ...


@runtime_checkable
class Drifting(Protocol):
    """A plant the air mass can carry (the wind of :mod:`chase.scenarios.sim.wind`)."""

    def drift(self, displacement: np.ndarray) -> None:
        """Move the position by ``displacement`` (m, ``(3,)``), the air-relative velocity untouched."""
        ...


class PositionVelocityState:
    """The ``position`` and ``velocity`` views of a plant whose ``state`` starts with ``[p, v]`` (3D, ENU)."""

    state: np.ndarray

    @property
    def position(self) -> np.ndarray:
        """Position, m, ``(3,)``."""
        return self.state[0:3].copy()

    @property
    def velocity(self) -> np.ndarray:
        """Velocity, m/s, ``(3,)``."""
        return self.state[3:6].copy()


class DoubleIntegratorAgent:
    """A double-integrator plant (fixed-wing UAV, ground or agile target).

    ``x_next = zoh(x, saturate(v, u, dt), dt)``, exact for a held acceleration,
    then the optional ``project`` (a ground target's terrain following). A 2D
    model flies at the constant altitude of its initial position.

    Parameters
    ----------
    name : str
    model : object
        Has ``dim``, ``zoh`` (``(x, u, dt) -> x_next``) and ``saturate(v, u, dt)``.
    pos, vel : array_like
        Initial position (m) and velocity (m/s), 3-vectors.
    project : callable, optional
        ``x -> x`` applied after each step and to the initial state.
    """

    def __init__(self, name: str, model: Any, pos: np.ndarray, vel: np.ndarray,
                 project: Callable[[np.ndarray], np.ndarray] | None = None) -> None:
        self.name = name
        self.model = model
        self.dim = int(model.dim)
        self.project = project
        pos, vel = np.asarray(pos, dtype=float), np.asarray(vel, dtype=float)
        self.altitude = float(pos[2])
        self.state = np.concatenate([pos[: self.dim], vel[: self.dim]])
        if project is not None:
            self.state = np.asarray(project(self.state), dtype=float)

    def _embed(self, a: np.ndarray, fill: float) -> np.ndarray:
        return a.copy() if self.dim == 3 else np.append(a, fill)

    @property
    def position(self) -> np.ndarray:
        return self._embed(self.state[: self.dim], self.altitude)

    @property
    def velocity(self) -> np.ndarray:
        return self._embed(self.state[self.dim:], 0.0)

    def step(self, u: np.ndarray, dt: float) -> np.ndarray:
        u_applied = np.asarray(self.model.saturate(self.state[self.dim:], np.asarray(u, dtype=float)[: self.dim], dt),
                               dtype=float)
        x = np.asarray(self.model.zoh(self.state, u_applied, dt), dtype=float).ravel()
        self.state = np.asarray(self.project(x), dtype=float) if self.project is not None else x
        return self._embed(u_applied, 0.0)

    def drift(self, displacement: np.ndarray) -> None:
        """Move the position by ``displacement`` (m, ``(3,)``), the velocity untouched.

        The air mass carrying the vehicle (wind, thesis 5.7.3): the velocity state
        is the air-relative one, which the wind does not change.
        """
        self.state[: self.dim] += np.asarray(displacement, dtype=float)[: self.dim]
