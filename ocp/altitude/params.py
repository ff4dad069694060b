"""Settings of the altitude problems: the (6.16) horizon OCP and the multi-target altitude of 6.4.2.

Frozen and validated apart from the Opti problems they configure, so that a scenario file is checked
without CasADi; :mod:`chase.ocp.altitude.problem` and :mod:`chase.ocp.altitude.multi_target` re-export them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from chase.models import _validate as val
from chase.ocp.nlp.backend import Backend, as_backend

MIDDLE_TERMS = ("fpa", "printed")


@dataclass(frozen=True)
class AltitudeParams:
    """Horizon, limits and weights of the altitude problem.

    Defaults: the vertical box and FPA limit of chapter 4 (4.4); the thesis
    prints no values for ``lambda_a, lambda_v``, ours make the FPA term matter
    within a few hundred metres of the target and weigh 1 m/s of climb like
    1 m of altitude error.

    Attributes
    ----------
    N : int
        Horizon length in stages (>= 1).
    dt : float
        Stage length, s (> 0).
    uz : tuple of float
        Vertical acceleration box ``(lo, hi)``, m/s^2, containing 0.
    sigma_max : float
        FPA limit, rad, in ``(0, pi/2)``.
    lambda_a : float
        Weight of the middle term, m^2 (>= 0).
    lambda_v : float
        Weight of ``v_z^2``, s^2 (>= 0).
    w_band : float
        Penalty on the band slack, per m and per m^2 (> 0).
    middle_term : str
        ``"fpa"`` (default) or ``"printed"``, see the module docstring.
    backend : Backend or str
        ``"ipopt"`` or ``"sqpmethod"`` with ``qrqp`` or ``osqp``; see
        :mod:`chase.ocp.nlp.backend`. The default is IPOPT with ``tol = 1e-10``: without a
        control penalty (6.16) is nearly flat along the timing of the braking
        manoeuvre, and at ``1e-8`` IPOPT stops up to ``1e-3`` m/s^2 away from
        the optimum there. The slacks are declared after the stages, which the
        structure-exploiting fatrop and hpipm cannot take (30-odd variables do
        not need them).
    """

    N: int = 10
    dt: float = 1.0  # s
    uz: tuple[float, float] = (-2.0, 3.0)  # m/s^2
    sigma_max: float = 0.06  # rad
    lambda_a: float = 1e4  # m^2
    lambda_v: float = 1.0  # s^2
    w_band: float = 1e3  # 1/m, 1/m^2 (cost units m^2)
    middle_term: str = "fpa"
    backend: Backend | str = Backend(tol=1e-10)

    def __post_init__(self) -> None:
        object.__setattr__(self, "N", val.stages("N", self.N))
        object.__setattr__(self, "dt", val.step("dt", self.dt))
        object.__setattr__(self, "uz", val.interval("uz", self.uz, contains_zero=True))
        sigma = val.in_range("sigma_max", self.sigma_max, 0.0, math.pi / 2, open_lo=True)
        if sigma >= math.pi / 2:
            raise ValueError(f"sigma_max: must be in (0, pi/2), got {self.sigma_max!r}")
        object.__setattr__(self, "sigma_max", sigma)
        for name in ("lambda_a", "lambda_v"):
            object.__setattr__(self, name, val.nonnegative(name, getattr(self, name)))
        object.__setattr__(self, "w_band", val.positive("w_band", self.w_band))
        if self.middle_term not in MIDDLE_TERMS:
            raise ValueError(f"middle_term: must be one of {', '.join(MIDDLE_TERMS)}, got {self.middle_term!r}")
        backend = as_backend(self.backend)
        if backend.name == "fatrop" or (backend.name == "sqpmethod" and backend.qpsol == "hpipm"):
            chosen = backend.name if backend.name == "fatrop" else "sqpmethod:hpipm"
            raise ValueError("backend: must be ipopt or sqpmethod with qrqp or osqp (the band slacks "
                             f"break the stage structure fatrop and hpipm need), got {chosen}")
        object.__setattr__(self, "backend", backend)


@dataclass(frozen=True)
class MultiTargetAltitudeParams:
    """Settings of one UAV's multi-target altitude problem (thesis 6.6.2).

    Attributes
    ----------
    n_targets : int
        Target slots (``>= 1``); fewer targets are passed with a mask.
    f_c : float
        This UAV's focal length, m (6.6.2: 0.05, 0.06, 0.07).
    rho_lim : float
        Worst admissible off-vertical angle, rad (70 deg).
    pr_ratio : float
        ``p_rmax / p_rlim`` (30), used when ``p_rlim`` is ``None``.
    p_rlim : float or None
        A fixed calibration constant instead of ``p_rmax / pr_ratio``.
    f_ref : float or None
        The focal length, m, whose ``p_rmax = f_ref / h_min`` (6.27) sets ``p_rlim = p_rmax / pr_ratio``
        when ``p_rlim`` is ``None``: one calibration for the whole team (Algorithm 3 takes ``p_rlim`` as a
        single input beside the per-UAV ``f_ci``), so ``f_c`` stays in ``J_x``. ``None``: this UAV's own
        ``f_c``, which then cancels out of ``J_x``.
    lookahead : float
        ``T``, s.
    uz : tuple of float
        Vertical acceleration box, m/s^2, containing 0.
    w_band : float
        Exact penalty on the band slack, per m and per m^2 (far above the
        band's multiplier, ``|dJ_h/dh|``, of order 1e-3..1 per m).
    band_checks : int
        Points along the look-ahead at which the band holds (1: at ``T`` only, as printed).
    dz_floor : float
        Smoothing of ``dz`` in ``tan^2 = l^2 / (dz^2 + dz_floor^2)``, m.
    backend : Backend or str
        NLP backend (IPOPT by default).
    """

    n_targets: int = 7
    f_c: float = 0.05  # m
    rho_lim: float = math.radians(70.0)  # rad
    pr_ratio: float = 30.0
    p_rlim: float | None = None
    f_ref: float | None = None  # m
    lookahead: float = 2.0  # s
    uz: tuple[float, float] = (-2.0, 2.0)  # m/s^2
    w_band: float = 100.0  # 1/m, 1/m^2 (J_h is dimensionless)
    band_checks: int = 1
    dz_floor: float = 0.01  # m
    backend: Backend | str = field(default_factory=lambda: Backend(tol=1e-10))

    def __post_init__(self) -> None:
        if isinstance(self.n_targets, bool) or not isinstance(self.n_targets, (int, np.integer)) \
                or self.n_targets < 1:
            raise ValueError(f"n_targets: must be an integer >= 1, got {self.n_targets!r}")
        val.positive("f_c", self.f_c)
        rho = val.in_range("rho_lim", self.rho_lim, 0.0, math.pi / 2, open_lo=True)
        if rho >= math.pi / 2:
            raise ValueError(f"rho_lim: must be in (0, pi/2), got {self.rho_lim!r}")
        if val.finite("pr_ratio", self.pr_ratio) <= 1.0:
            raise ValueError(f"pr_ratio: must be > 1, got {self.pr_ratio!r}")
        if self.p_rlim is not None:
            val.positive("p_rlim", self.p_rlim)
        if self.f_ref is not None:
            val.positive("f_ref", self.f_ref)
        val.positive("lookahead", self.lookahead)
        object.__setattr__(self, "uz", val.interval("uz", self.uz, contains_zero=True))
        val.positive("w_band", self.w_band)
        if isinstance(self.band_checks, bool) or not isinstance(self.band_checks, (int, np.integer)) \
                or self.band_checks < 1:
            raise ValueError(f"band_checks: must be an integer >= 1, got {self.band_checks!r}")
        val.positive("dz_floor", self.dz_floor)
        object.__setattr__(self, "backend", as_backend(self.backend))
