"""Point-mass agile target: a 3D double integrator with per-axis acceleration
bounds and a speed band (SPEC 2.4), for evaders whose attitude loop is not of
interest (thesis chapters 5-7) and for fast Monte Carlo runs."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from chase.models import _validate as val
from chase.models.discretise import double_integrator, euler, zoh


@dataclass(frozen=True)
class AgileTargetParams:
    """Limits of the agile target; defaults are thesis section 5.8.2's quadrotor."""

    a_min: tuple[float, float, float] = (-2.0, -2.0, -0.2)  # m/s^2, per world axis
    a_max: tuple[float, float, float] = (5.0, 2.0, 0.4)  # m/s^2, per world axis
    v_min: float = 0.0  # m/s, speed band lower bound (0: may hover)
    v_max: float = 7.0  # m/s, speed band upper bound

    def __post_init__(self) -> None:
        lo = val.vector("a_min", self.a_min, 3)
        hi = val.vector("a_max", self.a_max, 3)
        for i, axis in enumerate("xyz"):
            val.interval(f"a[{axis}]", (lo[i], hi[i]), contains_zero=True)
        object.__setattr__(self, "a_min", tuple(lo.tolist()))
        object.__setattr__(self, "a_max", tuple(hi.tolist()))
        v_min = val.nonnegative("v_min", self.v_min)
        v_max = val.positive("v_max", self.v_max)
        if v_min > v_max:
            raise ValueError(f"v_min: must be <= v_max ({v_max:g}), got {v_min:g}")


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
