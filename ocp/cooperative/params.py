"""Settings of one UAV's cooperative tracker (thesis 6.3, 6.6.1).

Frozen and validated apart from the Opti problem they configure, so that a scenario file is checked
without CasADi; :mod:`chase.ocp.cooperative.problem` re-exports them.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from chase.models import _validate as val
from chase.models.params import FixedWingParams
from chase.ocp.nlp.backend import Backend, as_backend

_SUM_TOL = 1e-9


def _chapter6_uav() -> FixedWingParams:
    """Thesis 6.6.1's UAVs: speed 5-20 m/s, accelerations within 5 m/s^2, r_min 10 m (chapter 5's)."""
    return FixedWingParams(dim=3, v_min=5.0, v_max=20.0, ux=(-5.0, 5.0), uy=(-5.0, 5.0), uz=(-2.0, 2.0),
                           r_min=10.0)


def combination_weights(name: str, value: ArrayLike) -> np.ndarray:
    w = val.vector(name, value, 3)
    if np.any(w < 0):
        raise ValueError(f"{name}: each weight must be >= 0, got {w.tolist()}")
    if abs(float(w.sum()) - 1.0) > _SUM_TOL:
        raise ValueError(f"{name}: w1 + w2 + w3 must equal 1 (6.4), got {float(w.sum()):g}")
    return w


@dataclass(frozen=True)
class CooperativeParams:
    """Settings of one UAV's cooperative tracker (thesis 6.3, 6.6.1).

    Defaults from thesis 6.6.1 (3 UAVs, 6 m between UAVs, 10 m to the target,
    ``k_a = 2``, target speed <= 5 m/s) and 6.6.2 (focal lengths 50, 60, 70
    mm); the thesis prints no weights, ``lambda_a``, ``lambda_v`` (those of
    :class:`chase.ocp.altitude.problem.AltitudeParams`) or ``d_warn_target``.
    """

    n_uav: int = 3  # N_u, UAVs in the team
    index: int = 0  # this UAV, 0-based (the thesis' i - 1)
    w1: float = 0.5  # weight of J_tr (6.3)
    w2: float = 0.3  # weight of J_avd
    w3: float = 0.2  # weight of J_alt
    dt: float = 2.0  # s, prediction interval (the min-max tracker's, thesis 3.2.2)
    v_gmax: float = 5.0  # m/s, target's assumed top speed
    d_min_uav: float = 6.0  # m, hard UAV-UAV separation
    d_min_target: float = 10.0  # m, hard UAV-target separation
    d_warn_target: float = 20.0  # m, where the UAV-target term starts to grow
    k_a: float = 2.0  # avoidance gain of (6.10b)
    a_ref: float = 5.0  # m/s^2, available acceleration normalising J_uu
    k_spread: float = 1.0  # weight of the angular-spread term inside J_avd
    z_offset: float = 200.0  # m, desired height above the target (6.16: z_d = z_q + 200)
    h_band: float = 20.0  # m, altitude error at which J_alt's first term is 1
    lambda_a: float = 1e4  # m^2, FPA term weight of (6.16)
    lambda_v: float = 1.0  # s^2, vertical-speed weight of (6.16)
    focal_lengths: tuple[float, ...] = (0.05, 0.06, 0.07)  # m, the team's cameras, one per UAV (6.6.2)
    uav: FixedWingParams = field(default_factory=_chapter6_uav)
    eps: float = 1e-3  # m, m/s: smoothing of norms and max(0, .)
    # The normalised cost has gradients of order 1e-2, which IPOPT's gradient-based
    # scaling leaves alone: 1e-10 gives the min-max tracker's accuracy in u (1e-8 m/s^2).
    backend: Backend | str = field(default_factory=lambda: Backend(tol=1e-10))

    def __post_init__(self) -> None:
        if isinstance(self.n_uav, bool) or not isinstance(self.n_uav, (int, np.integer)) or self.n_uav < 1:
            raise ValueError(f"n_uav: must be an integer >= 1, got {self.n_uav!r}")
        if isinstance(self.index, bool) or not isinstance(self.index, (int, np.integer)) \
                or not 0 <= self.index < self.n_uav:
            raise ValueError(f"index: must be an integer in [0, {self.n_uav - 1}], got {self.index!r}")
        combination_weights("w1, w2, w3", (self.w1, self.w2, self.w3))
        for name in ("dt", "v_gmax", "d_min_uav", "d_min_target", "a_ref", "h_band", "eps"):
            val.positive(name, getattr(self, name))
        if val.finite("d_warn_target", self.d_warn_target) <= self.d_min_target:
            raise ValueError(f"d_warn_target: must be > d_min_target ({self.d_min_target:g}), "
                             f"got {self.d_warn_target!r}")
        for name in ("k_a", "k_spread", "lambda_a", "lambda_v"):
            val.nonnegative(name, getattr(self, name))
        val.finite("z_offset", self.z_offset)
        f_c = np.asarray(self.focal_lengths, dtype=float).ravel()
        if f_c.size != self.n_uav:
            raise ValueError(f"focal_lengths: must have n_uav = {self.n_uav} entries, got {f_c.size}")
        for k, value in enumerate(f_c):
            val.positive(f"focal_lengths[{k}]", value)
        object.__setattr__(self, "focal_lengths", tuple(f_c.tolist()))
        if not isinstance(self.uav, FixedWingParams) or self.uav.dim != 3:
            raise ValueError(f"uav: must be FixedWingParams with dim=3, got {self.uav!r}")
        object.__setattr__(self, "backend", as_backend(self.backend))

    @property
    def weights(self) -> np.ndarray:
        """``[w1, w2, w3]``."""
        return np.array([self.w1, self.w2, self.w3])

    @property
    def focal_length(self) -> float:
        """This UAV's camera focal length, m."""
        return self.focal_lengths[self.index]
