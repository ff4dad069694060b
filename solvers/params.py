"""Settings of the solvers whose modules need CasADi: the sampling reference, gradient OC, random
shooting and the team's QP safety filter.

Frozen and validated apart from the solvers, so that a scenario file is checked without CasADi; each
solver module re-exports its own. (The safety layer's and the adaptive layers' parameters stay beside
them: those modules are plain numpy.)
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from chase.models import _validate as val
from chase.models._validate import count, in_range, nonnegative, positive
from chase.models.params import FixedWingParams
from chase.ocp.horizon.tracking import TrackingProblem


@dataclass(frozen=True)
class SamplingParams:
    """Sample counts and descent settings of the sampling reference.

    Defaults follow the reference implementation: 100 samples per edge of the
    feasible set and ``n_sam = 1000`` interior points.
    """

    n_sam: int = 1000  # interior samples (the thesis' n_sam)
    n_edge: int | None = None  # boundary samples per edge or arc; None: n_sam // 10
    n_rays: int = 64  # boundary points by ray bisection (0: none)
    n_adversary: int = 72  # adversary grid: circle points (2D) or sphere points (3D)
    n_report: int = 720  # adversary grid (Newton-polished) for the reported cost
    max_iter: int = 50  # projected-gradient iterations
    armijo_c: float = 1e-4  # sufficient-decrease constant
    armijo_beta: float = 0.5  # backtracking factor
    step_tol: float = 1e-9  # m/s^2 (control units): stop when an accepted step is shorter
    feas_tol: float = 1e-9  # a control is feasible when every g <= feas_tol
    closed_form_inner: bool = False  # inner optimum by the problem's closed form (where it has one), not the grid
    boundary_polish: bool = False  # go on along the active constraints where the projected descent stalls
    bisect_rounds: int = 3  # rounds of the bisection to a constraint crossing (resolution 1/24^rounds)

    def __post_init__(self) -> None:
        count("n_sam", self.n_sam, 1)
        if self.n_edge is not None:
            count("n_edge", self.n_edge, 2)
        count("n_rays", self.n_rays, 0)
        count("n_adversary", self.n_adversary, 4)
        count("n_report", self.n_report, 8)
        count("max_iter", self.max_iter, 0)
        count("bisect_rounds", self.bisect_rounds, 1)
        for name in ("armijo_c", "armijo_beta"):
            value = getattr(self, name)
            if in_range(name, value, 0.0, 1.0, open_lo=True) == 1.0:
                raise ValueError(f"{name}: must be in (0, 1), got {value!r}")
        positive("step_tol", self.step_tol)
        positive("feas_tol", self.feas_tol)
        if not isinstance(self.closed_form_inner, bool):
            raise ValueError(f"closed_form_inner: must be True or False, got {self.closed_form_inner!r}")
        if not isinstance(self.boundary_polish, bool):
            raise ValueError(f"boundary_polish: must be True or False, got {self.boundary_polish!r}")

    @property
    def edge(self) -> int:
        """Boundary samples per edge or arc."""
        return self.n_edge if self.n_edge is not None else max(2, self.n_sam // 10)


EVADER_SAMPLING = SamplingParams(n_adversary=360, closed_form_inner=True, boundary_polish=True)
"""The sampling evader's defaults (:class:`chase.solvers.sampling.SamplingEvader`): Algorithm 1's samples,
the inner minimum in closed form where the problem has one (``kim``, (3.20)-(3.23)), a 360-direction
adversary grid where it has none (``flee``), and the boundary polish.

On the tests' 200 ``kim`` and 200 ``flee`` brute-force cases the evader is then at most 1.7e-5 below the
brute-force optimum (relative; ``kim`` never below it; the brute force's own resolution is about 6e-5),
against 9.0e-3 (``kim``) with Algorithm 1's 72-direction grid alone, 1.5e-3 with the closed form alone
(the descent stalled on the speed arc next to a box corner), and 4.0e-4 (``flee``) with the polish on
the 72-direction grid (8.8e-5 on 144 directions).
"""


@dataclass(frozen=True)
class GradientOCParams(TrackingProblem):
    """Options of the gradient method on top of the tracking problem (thesis 7.3.2, Algorithm 6).

    The method (:mod:`chase.solvers.gradient_oc`) is an augmented Lagrangian
    on the speed limit, each subproblem solved by projected (conjugate)
    gradient steps with Armijo's line search on the input box; it stops on
    first-order optimality of the constrained problem (7.10) with (7.8e) and
    the speed limit, the NMPC's problem.

    Attributes
    ----------
    max_iter : int
        Gradient steps per plan, summed over the outer iterations (>= 1).
    pg_tol : float
        Stationarity tolerance: the projected-gradient step of the Lagrangian
        ``|P(U - grad_U L) - U|_inf`` (m/s^2 per unit step, >= 0).
    feas_tol : float
        Feasibility and complementarity tolerance of the speed limit, in m/s
        (> 0): the returned plan exceeds ``v_max`` by at most this.
    penalty : float
        Initial penalty ``rho`` of the augmented Lagrangian, cost units per
        (m/s)^2 (> 0).
    penalty_growth : float
        Factor on ``rho`` when an outer iteration did not cut the violation
        to a quarter (> 1).
    penalty_max : float
        Largest ``rho`` (>= ``penalty``).
    max_outer : int
        Multiplier updates per plan (>= 1).
    armijo_c : float
        Sufficient-decrease constant ``c`` in (0, 1).
    armijo_beta : float
        Backtracking factor in (0, 1).
    step_max : float
        Largest step ``t`` along a search direction (> 0).
    """

    max_iter: int = 5000
    pg_tol: float = 1e-6  # m/s^2
    feas_tol: float = 1e-7  # m/s
    penalty: float = 10.0  # cost / (m/s)^2
    penalty_growth: float = 10.0
    penalty_max: float = 1e6  # cost / (m/s)^2
    max_outer: int = 50
    armijo_c: float = 1e-4
    armijo_beta: float = 0.5
    step_max: float = 1e3

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "max_iter", count("max_iter", self.max_iter, 1))
        object.__setattr__(self, "pg_tol", nonnegative("pg_tol", self.pg_tol))
        object.__setattr__(self, "feas_tol", positive("feas_tol", self.feas_tol))
        object.__setattr__(self, "penalty", positive("penalty", self.penalty))
        growth = positive("penalty_growth", self.penalty_growth)
        if growth <= 1.0:
            raise ValueError(f"penalty_growth: must be > 1, got {self.penalty_growth!r}")
        object.__setattr__(self, "penalty_growth", growth)
        top = positive("penalty_max", self.penalty_max)
        if self.penalty > top:
            raise ValueError(f"penalty: must be <= penalty_max ({top:g}), got {self.penalty!r}")
        object.__setattr__(self, "penalty_max", top)
        object.__setattr__(self, "max_outer", count("max_outer", self.max_outer, 1))
        for name in ("armijo_c", "armijo_beta"):
            value = in_range(name, getattr(self, name), 0.0, 1.0, open_lo=True)
            if value >= 1.0:
                raise ValueError(f"{name}: must be in (0, 1), got {value!r}")
            object.__setattr__(self, name, value)
        object.__setattr__(self, "step_max", positive("step_max", self.step_max))


@dataclass(frozen=True)
class RandomShootingParams(TrackingProblem):
    """Cross-entropy options on top of the tracking problem.

    Attributes
    ----------
    n_samples : int
        Candidates per iteration ``M`` (>= 2).
    n_elite : int
        Elite plans whose statistics the next iteration samples from (2 ..  n_samples).
    n_iter : int
        Iteration cap (>= 1).
    smoothing : float
        Weight in (0, 1] of the elite statistics in the new mean and spread (1: no memory).
    std_init : float
        Initial spread of a cold start, as a fraction of the box half-width (> 0).
    std_warm : float
        Initial spread of a warm start, same units (> 0).
    std_tol : float
        Stop once every entry's spread is below this, m/s^2 (>= 0).
    speed_penalty : float
        ``mu`` of the L1 speed-limit penalty, cost units per m/s (>= 0).
    """

    n_samples: int = 400
    n_elite: int = 20
    n_iter: int = 60
    smoothing: float = 0.7
    std_init: float = 0.5
    std_warm: float = 0.2
    std_tol: float = 1e-3  # m/s^2
    speed_penalty: float = 1e5

    def __post_init__(self) -> None:
        super().__post_init__()
        n = count("n_samples", self.n_samples, 2)
        object.__setattr__(self, "n_samples", n)
        elite = count("n_elite", self.n_elite, 2)
        if elite > n:
            raise ValueError(f"n_elite: must be <= n_samples ({n}), got {elite}")
        object.__setattr__(self, "n_elite", elite)
        object.__setattr__(self, "n_iter", count("n_iter", self.n_iter, 1))
        object.__setattr__(self, "smoothing", in_range("smoothing", self.smoothing, 0.0, 1.0, open_lo=True))
        object.__setattr__(self, "std_init", positive("std_init", self.std_init))
        object.__setattr__(self, "std_warm", positive("std_warm", self.std_warm))
        object.__setattr__(self, "std_tol", nonnegative("std_tol", self.std_tol))
        object.__setattr__(self, "speed_penalty", nonnegative("speed_penalty", self.speed_penalty))


@dataclass(frozen=True)
class SafetyFilterParams:
    """Safety distances, look-ahead and solver settings of the filter.

    Defaults: thesis 6.6.1 (6 m between UAVs, 10 m to a target, 0.2 s step).
    """

    dt: float = 0.2  # s, control step the command is held for
    steps: int = 1  # separations checked at dt, 2 dt, ..., steps dt
    d_min_uav: float = 6.0  # m, UAV-UAV separation
    d_min_target: float = 10.0  # m, UAV-target separation
    penalty: float = 1e2  # m/s^2, exact penalty rho on a violated separation row (20 x the box)
    uav: FixedWingParams = field(default_factory=FixedWingParams)  # box and normal limits
    eps: float = 1e-6  # OSQP absolute and relative tolerance (the polished solution is exact)
    max_iter: int = 20000  # OSQP iterations

    def __post_init__(self) -> None:
        val.positive("dt", self.dt)
        if isinstance(self.steps, bool) or not isinstance(self.steps, (int, np.integer)) or self.steps < 1:
            raise ValueError(f"steps: must be an integer >= 1, got {self.steps!r}")
        val.positive("d_min_uav", self.d_min_uav)
        val.positive("d_min_target", self.d_min_target)
        val.positive("penalty", self.penalty)
        if not isinstance(self.uav, FixedWingParams):
            raise ValueError(f"uav: must be FixedWingParams, got {type(self.uav).__name__}")
        val.positive("eps", self.eps)
        if isinstance(self.max_iter, bool) or not isinstance(self.max_iter, (int, np.integer)) or self.max_iter < 1:
            raise ValueError(f"max_iter: must be an integer >= 1, got {self.max_iter!r}")
