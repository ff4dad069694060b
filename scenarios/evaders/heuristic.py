"""Heuristic evasion of thesis section 5.4, eqs. (5.19)-(5.20), with its scripted episodes."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from chase.models import _validate as val
from chase.scenarios.evaders.base import BehaviourBase, as_pursuers, limit_speed, nearest, unit

PHASES = ("coast", "approach", "flee", "sidestep", "dive", "stall", "escape")


@dataclass(frozen=True)
class HeuristicEvasionParams:
    """Thresholds, gains and script of the heuristic evader (thesis 5.4).

    The distance regimes follow the text of 5.4 (the printed (5.20a) has
    thresholds 50/10/5 that contradict it). The thesis gives no magnitude for
    the dive and the climbing stall, nor a duration for the side-step (it acts
    "if the timer variable is equal to 200", one step of 0.1 s, too short to
    matter at 1.5 m/s^2); ours are below.
    """

    d_far: float = 50.0  # m: beyond it the evader coasts
    d_near: float = 20.0  # m: inside it the evader flees; between, it approaches
    a_approach: float = 2.0  # m/s^2, toward the UAV in the middle band
    a_flee: float = 4.0  # m/s^2, away from the UAV when near, and in the escape
    v_max: float = 7.0  # m/s, speed clip (5.20b), thesis 5.8.2's v_gmax
    k_speed: float = 2.0  # 1/s, gain of the speed governor (base.limit_speed)
    t_episode: float = 50.0  # s, start of the scripted dive-stall-escape episode
    dive_time: float = 4.0  # s
    a_dive: float = 4.0  # m/s^2, downward
    stall_time: tuple[float, float] = (6.0, 8.0)  # s, drawn uniformly at reset
    a_stall: float = 4.0  # m/s^2, upward (climbing stall)
    escape_time: float = 10.0  # s, flight away from the UAV at a_flee
    t_sidestep: float = 20.0  # s, start of the random side-step
    sidestep_time: float = 1.0  # s
    a_sidestep: float = 1.5  # m/s^2, along a seeded random unit vector

    def __post_init__(self) -> None:
        d_far = val.positive("d_far", self.d_far)
        d_near = val.positive("d_near", self.d_near)
        if d_near >= d_far:
            raise ValueError(f"d_near: must be < d_far ({d_far:g}), got {d_near:g}")
        for name in ("a_approach", "a_flee", "a_dive", "a_stall", "a_sidestep"):
            val.nonnegative(name, getattr(self, name))
        for name in ("v_max", "k_speed", "dive_time", "escape_time", "sidestep_time"):
            val.positive(name, getattr(self, name))
        for name in ("t_episode", "t_sidestep"):
            val.nonnegative(name, getattr(self, name))
        lo, hi = val.interval("stall_time", self.stall_time)
        val.positive("stall_time[0]", lo)
        object.__setattr__(self, "stall_time", (lo, hi))


class HeuristicEvasion(BehaviourBase):
    """The evasive quadrotor of thesis 5.4.

    With ``d_uav = x_a - x_q`` to the nearest pursuer (5.19a) and
    ``e_uav = d_uav / |d_uav|`` (5.19b), the desired acceleration is (5.20a,
    read from the text)::

        0                  if |d_uav| > d_far     (coast)
        a_approach e_uav   if d_near < |d_uav| <= d_far
        -a_flee e_uav      if |d_uav| <= d_near

    overridden, in order of precedence, by the scripted episode from
    ``t_episode``: a dive ``-a_dive e_z`` for ``dive_time``, a climbing stall
    ``+a_stall e_z`` for a duration drawn in ``stall_time``, an escape
    ``-a_flee e_uav`` for ``escape_time``; and by a side-step ``a_sidestep r``
    from ``t_sidestep`` for ``sidestep_time``, ``r`` a random unit vector
    (``randn`` normalised). The speed clip (5.20b) is applied by the governor
    :func:`~chase.scenarios.evaders.base.limit_speed`.
    """

    def __init__(self, params: HeuristicEvasionParams | None = None) -> None:
        self.params = params or HeuristicEvasionParams()
        self._stall_time: float | None = None
        self._sidestep_dir = np.zeros(3)

    def reset(self, rng: np.random.Generator) -> None:
        """Draw the stall duration and the side-step direction."""
        lo, hi = self.params.stall_time
        self._stall_time = float(rng.uniform(lo, hi))
        self._sidestep_dir = unit(rng.standard_normal(3), fallback=np.array([0.0, 1.0, 0.0]))

    @property
    def stall_time(self) -> float:
        """The drawn climbing-stall duration, s."""
        return self._require_reset()

    def _require_reset(self) -> float:
        if self._stall_time is None:
            raise RuntimeError("HeuristicEvasion: call reset(rng) before use")
        return self._stall_time

    @property
    def sidestep_direction(self) -> np.ndarray:
        """The drawn side-step unit vector."""
        self._require_reset()
        return self._sidestep_dir.copy()

    def phase(self, t: float, distance: float) -> str:
        """Which rule of the class docstring acts at time ``t`` (s) and range ``distance`` (m)."""
        p = self.params
        stall_time = self._require_reset()
        tau = t - p.t_episode
        if tau >= 0.0:
            ends = np.cumsum([p.dive_time, stall_time, p.escape_time])
            for name, end in zip(("dive", "stall", "escape"), ends):
                if tau < end:
                    return name
        if p.t_sidestep <= t < p.t_sidestep + p.sidestep_time:
            return "sidestep"
        if distance > p.d_far:
            return "coast"
        return "approach" if distance > p.d_near else "flee"

    def __call__(self, t: float, own_pos: np.ndarray, own_vel: np.ndarray,
                 pursuers_pos: np.ndarray, pursuers_vel: np.ndarray) -> np.ndarray:
        """Desired acceleration (m/s^2, shape (3,)) of the evader at time ``t`` (s)."""
        p = self.params
        pos, _ = as_pursuers(pursuers_pos, pursuers_vel)
        d_uav, dist = nearest(own_pos, pos)
        e_uav = unit(d_uav)
        phase = self.phase(t, dist)
        if phase == "coast":
            acc = np.zeros(3)
        elif phase == "approach":
            acc = p.a_approach * e_uav
        elif phase in ("flee", "escape"):
            acc = -p.a_flee * e_uav
        elif phase == "dive":
            acc = np.array([0.0, 0.0, -p.a_dive])
        elif phase == "stall":
            acc = np.array([0.0, 0.0, p.a_stall])
        else:
            acc = p.a_sidestep * self._sidestep_dir
        return limit_speed(own_vel, acc, p.v_max, p.k_speed)
