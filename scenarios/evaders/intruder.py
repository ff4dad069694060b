"""The chapter 7 intruder: head for the protected facility, evade the UAV inside a threat radius.

Thesis section 7.4, eqs. (7.14)-(7.16). The printed position control
(7.16), ``u_q = K_p (x_a - x_q) + K_d (v_a - v_q)``, is a PD law *toward* the
UAV: the "evasive" target chases its pursuer, and nothing takes it to the
facility it is meant to attack. Ours (``law="away"``) is the sum of

- a goal term, a velocity hold toward the facility ``x_f`` at the cruise
  speed: ``a_goal = (v_c e_f - v_q) / tau``, ``e_f = (x_f - x_q)/|x_f - x_q|``;
- inside the threat radius ``R`` of the nearest UAV, a PD law on the range
  ``d = |x_q - x_a|`` that pushes the intruder *away* from the UAV toward the
  safe range ``R``: with ``e = (x_q - x_a)/d`` and the range rate
  ``d_dot = e . (v_q - v_a)``,
  ``a_evade = max(0, K_p (R - d) - K_d d_dot) e``.
  The error ``R - d`` and its rate ``-d_dot`` are the P and D of (7.16) on the
  range; the ``max`` keeps the damping from ever pulling the intruder toward
  the UAV. The term is zero at ``d = R`` when the range is steady, so the
  command is continuous across the threat radius.

``law="printed"`` keeps the goal term and replaces ``a_evade`` by (7.16) as
printed inside the threat radius, to reproduce the thesis' behaviour.
(7.14)-(7.15)'s rigid-body equations are the plant's business: the output is a
desired world-frame acceleration (m/s^2, ``(3,)``), projected onto the limits by
the target model (``chase.models.AgileTarget.saturate``) or flown by the quadrotor's
position controller (``QuadrotorController.from_acceleration``). The behaviour is deterministic.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from chase.models import _validate as val
from chase.scenarios.evaders.base import BehaviourBase, as_pursuers, unit

LAWS = ("away", "printed")


@dataclass(frozen=True)
class IntruderParams:
    """Goal, threat radius and PD gains of the intruder (thesis 7.4; gains are ours).

    The thesis gives neither the facility position, nor a goal, nor the gains
    of (7.16); the facility default ``[40, 120, 0]`` m is ours. Its intruders start at
    ``|[2, 1, 2]| = 3 m/s`` (7.6.1), but its missions last 85-101 s (Table 7.1),
    while at 3 m/s the 7.6.1 intruders would reach the facility, 66-102 m away,
    within 22-34 s: the cruise speed is 2 m/s.
    """

    facility: tuple[float, float, float] = (40.0, 120.0, 0.0)  # m, protected facility x_f
    cruise_speed: float = 2.0  # m/s, speed toward the facility v_c
    tau: float = 2.0  # s, time constant of the velocity hold toward the facility
    threat_radius: float = 30.0  # m, R: the UAV is evaded inside it
    k_p: float = 0.2  # 1/s^2, K_p of (7.16)
    k_d: float = 0.6  # 1/s, K_d of (7.16)
    law: str = "away"  # "away" (ours) or "printed" ((7.16) as printed: toward the UAV)

    def __post_init__(self) -> None:
        object.__setattr__(self, "facility", tuple(val.vector("facility", self.facility, 3).tolist()))
        val.nonnegative("cruise_speed", self.cruise_speed)
        val.positive("tau", self.tau)
        val.positive("threat_radius", self.threat_radius)
        val.nonnegative("k_p", self.k_p)
        val.nonnegative("k_d", self.k_d)
        if self.law not in LAWS:
            raise ValueError(f"law: must be one of {', '.join(LAWS)}, got {self.law!r}")


class Intruder(BehaviourBase):
    """Facility-seeking, UAV-evading intruder of chapter 7 (a :class:`~chase.scenarios.evaders.base.BehaviourBase`).

    Parameters
    ----------
    params : IntruderParams
    """

    def __init__(self, params: IntruderParams) -> None:
        self.params = params
        self._facility = np.asarray(params.facility, dtype=float)

    def __call__(self, t: float, own_pos: np.ndarray, own_vel: np.ndarray,
                 pursuers_pos: np.ndarray, pursuers_vel: np.ndarray) -> np.ndarray:
        """Desired acceleration (m/s^2, ``(3,)``) at time ``t`` (s).

        Parameters
        ----------
        own_pos, own_vel : array_like, shape (3,)
            Intruder position (m) and velocity (m/s).
        pursuers_pos, pursuers_vel : array_like, shape (n, 3)
            The UAVs' positions and velocities; the nearest one is evaded.
        """
        p = self.params
        x_q, v_q = np.asarray(own_pos, dtype=float), np.asarray(own_vel, dtype=float)
        a = (p.cruise_speed * unit(self._facility - x_q) - v_q) / p.tau
        x_a, v_a = as_pursuers(pursuers_pos, pursuers_vel)
        if x_a.shape[0] == 0:
            return a
        ranges = np.linalg.norm(x_q - x_a, axis=1)
        j = int(np.argmin(ranges))
        d = float(ranges[j])
        if d >= p.threat_radius:
            return a
        if p.law == "printed":
            return a + p.k_p * (x_a[j] - x_q) + p.k_d * (v_a[j] - v_q)
        # Coincident with the UAV: flee along the relative velocity, else straight up.
        e = unit(x_q - x_a[j], unit(v_q - v_a[j], np.array([0.0, 0.0, 1.0])))
        d_dot = float(e @ (v_q - v_a[j]))
        return a + max(0.0, p.k_p * (p.threat_radius - d) - p.k_d * d_dot) * e
