"""Swarm targets in the engine: the flocking evasion of each member, and a member that breaks away.

- ``swarm`` (:class:`SwarmMember`): the corrected flocking law of thesis
  6.4.3 (:func:`chase.scenarios.evaders.flocking.swarm_accelerations`) evaluated over the
  current members of the swarm, this target's row taken. Every member sees
  the true states of the others (its team in the observation) and of the
  UAVs.
- ``breakaway`` (:class:`BreakawayMember`): a member until ``t_break``, then
  it leaves the swarm and heads for the protected facility at ``v_break``
  (thesis 6.5: "breaks away from its cluster and accelerates with high speed
  towards a protected facility"), ``a = k_break (v_goal - v)`` with
  ``v_goal = v_break (g - x) / max(|g - x|, d_arrive)``.

Membership is shared through a :class:`SwarmRoster` in the closed loop's
build context: a break-away target registers its departure time when it is
built, so from ``t_break`` the remaining members flock without it (their
centroid does not follow it) whatever order they decide in.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from chase.models import _validate as val
from chase.scenarios.evaders.flocking import SwarmParams, swarm_accelerations
from chase.solvers.observation import Observation

ROSTER_KEY = "swarm"
"""Key of the :class:`SwarmRoster` in ``BuildContext.shared``."""


@dataclass
class SwarmRoster:
    """Who belongs to the swarm when: ``leaves[j]`` is the time (s) target ``j`` leaves it."""

    leaves: dict[int, float] = field(default_factory=dict)

    def members(self, t: float, n: int) -> np.ndarray:
        """Indices of the targets in the swarm at time ``t`` (s), out of ``n``."""
        return np.array([j for j in range(n) if t < self.leaves.get(j, np.inf)], dtype=int)


@dataclass(frozen=True)
class SwarmBehaviourParams(SwarmParams):
    """Table ``[target.behaviour]`` with ``type = "swarm"``: the flocking gains and the swarm's goal."""

    goal: tuple[float, float, float] | None = None  # m, where the swarm heads; none: it hovers

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.goal is not None:
            object.__setattr__(self, "goal", tuple(val.vector("goal", self.goal, 3).tolist()))


@dataclass(frozen=True)
class BreakawayParams(SwarmBehaviourParams):
    """Table ``[target.behaviour]`` with ``type = "breakaway"``: a member, then a dash for the facility."""

    t_break: float = 20.0  # s, when it leaves the swarm
    facility: tuple[float, float, float] = (400.0, 300.0, 0.0)  # m, where it heads
    v_break: float = 6.0  # m/s, its speed toward the facility
    k_break: float = 1.0  # 1/s, velocity-tracking gain of the dash

    def __post_init__(self) -> None:
        super().__post_init__()
        val.nonnegative("t_break", self.t_break)
        object.__setattr__(self, "facility", tuple(val.vector("facility", self.facility, 3).tolist()))
        val.positive("v_break", self.v_break)
        val.positive("k_break", self.k_break)


class SwarmMember:
    """One target of the swarm (see the module docstring).

    Parameters
    ----------
    params : SwarmBehaviourParams
    roster : SwarmRoster
        Shared by every target of the closed loop.
    """

    def __init__(self, params: SwarmBehaviourParams, roster: SwarmRoster) -> None:
        self.params, self.roster = params, roster

    def command(self, obs: Observation) -> np.ndarray:
        """Desired acceleration (m/s^2, ``(3,)``) from the flock of current members."""
        members = self.roster.members(obs.t, len(obs.team_pos))
        a = swarm_accelerations(obs.team_pos[members], obs.team_vel[members], obs.opponent_pos, self.params,
                                self.params.goal)
        return a[int(np.flatnonzero(members == obs.index)[0])]


class BreakawayMember(SwarmMember):
    """A member until ``t_break``, then a dash for the facility; registers its departure on the roster."""

    params: BreakawayParams

    def __init__(self, params: BreakawayParams, roster: SwarmRoster, index: int) -> None:
        super().__init__(params, roster)
        roster.leaves[int(index)] = params.t_break

    def command(self, obs: Observation) -> np.ndarray:
        """The swarm's law before ``t_break``, the dash after."""
        p = self.params
        if obs.t < p.t_break:
            return super().command(obs)
        to_goal = np.asarray(p.facility) - obs.position
        v_goal = p.v_break * to_goal / max(float(np.linalg.norm(to_goal)), p.d_arrive)
        return p.k_break * (v_goal - obs.velocity)
