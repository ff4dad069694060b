"""Point-mass agile target: a 3D double integrator with per-axis acceleration
bounds and a speed band (``docs/models.md``), for evaders whose attitude loop is not of
interest (thesis chapters 5-7) and for fast Monte Carlo runs."""
from __future__ import annotations

import numpy as np

from chase.models.discretise import double_integrator, euler, zoh
from chase.models.params import AgileTargetParams


class AgileTarget:
    """Named CasADi Functions of the agile target (state ``[p, v]``, control ``a``)."""

    dim, nx, nu = 3, 6, 3

    def __init__(self, params: AgileTargetParams) -> None:
        self.params = params
        self.dynamics = double_integrator(3, name="agile_target")
        self.euler = euler(self.dynamics, name="agile_target_euler")
        self.zoh = zoh(3, name="agile_target_zoh")

    def saturate(self, v: np.ndarray, a: np.ndarray, dt: float) -> np.ndarray:
        """Clip per axis, then move the next-step speed into the band, the box winning."""
        p = self.params
        lo, hi = np.asarray(p.a_min), np.asarray(p.a_max)
        v = np.asarray(v, dtype=float)
        a = np.clip(np.asarray(a, dtype=float), lo, hi)
        v_next = v + a * dt
        speed = float(np.linalg.norm(v_next))
        if speed > p.v_max or (0 < speed < p.v_min):
            a = np.clip((v_next * (np.clip(speed, p.v_min, p.v_max) / speed) - v) / dt, lo, hi)
        return a
