"""What one agent knows when it decides: the input of every controller and behaviour."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, DTypeLike


def _frozen(a: ArrayLike, shape: tuple[int, ...], name: str, dtype: DTypeLike = float) -> np.ndarray:
    arr: np.ndarray = np.array(a, dtype=dtype)
    if arr.shape != shape:
        raise ValueError(f"{name}: must have shape {shape}, got {arr.shape}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class Observation:
    """One agent's view of the engagement at time ``t`` (East-North-Up, SI units).

    Attributes
    ----------
    t : float
        Simulation time, s.
    index : int
        The agent's own row in ``team_pos`` / ``team_vel``.
    team_pos, team_vel : numpy.ndarray
        True positions (m) and velocities (m/s) of the agent's own team,
        itself included, shape ``(n_team, 3)``.
    opponent_pos, opponent_vel : numpy.ndarray
        The opponents as sensed, shape ``(n_opp, 3)``: for a pursuer, the
        targets' estimates from the sensing model (the truth when sensing is
        perfect); for an evader, the pursuers' true states.
    opponent_active : numpy.ndarray
        ``(n_opp,)`` bool; a neutralised target is inactive and out of the mission.

    Arrays are read-only, so a controller cannot corrupt the engine's state.
    """

    t: float
    index: int
    team_pos: np.ndarray
    team_vel: np.ndarray
    opponent_pos: np.ndarray
    opponent_vel: np.ndarray
    opponent_active: np.ndarray

    def __post_init__(self) -> None:
        n, m = len(self.team_pos), len(self.opponent_pos)
        if not 0 <= self.index < n:
            raise ValueError(f"index: must be in [0, {n}), got {self.index!r}")
        object.__setattr__(self, "team_pos", _frozen(self.team_pos, (n, 3), "team_pos"))
        object.__setattr__(self, "team_vel", _frozen(self.team_vel, (n, 3), "team_vel"))
        object.__setattr__(self, "opponent_pos", _frozen(self.opponent_pos, (m, 3), "opponent_pos"))
        object.__setattr__(self, "opponent_vel", _frozen(self.opponent_vel, (m, 3), "opponent_vel"))
        object.__setattr__(self, "opponent_active", _frozen(self.opponent_active, (m,), "opponent_active", bool))

    @property
    def position(self) -> np.ndarray:
        """Own position, m, shape ``(3,)``."""
        return self.team_pos[self.index]

    @property
    def velocity(self) -> np.ndarray:
        """Own velocity, m/s, shape ``(3,)``."""
        return self.team_vel[self.index]

    def nearest_opponent(self) -> int | None:
        """Index of the closest active opponent, ``None`` when none is left."""
        active = np.flatnonzero(self.opponent_active)
        if active.size == 0:
            return None
        d = np.linalg.norm(self.opponent_pos[active] - self.position, axis=1)
        return int(active[np.argmin(d)])
