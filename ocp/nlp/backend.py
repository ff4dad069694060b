"""The NLP backend of an Opti problem and its options for repeated solves.

Every OCP in :mod:`chase.ocp` is solved many times in a receding-horizon loop, so the
options here are chosen for that use: silent, bounded in iterations and time,
never raising on failure (``error_on_fail`` false), and warm-startable.

Backends:

- ``"ipopt"`` (default): interior point, robust, the reference.
- ``"fatrop"``: structure-exploiting interior point for OCPs. It detects the
  stage structure (``structure_detection='auto'``) and needs the ``equality``
  hint for every constraint row; it only works when the variables are declared
  stage by stage (``x0, u0, x1, u1, ...``) and each stage's constraints follow
  its dynamics. CasADi's interface passes it the primal guess only: ``lam_g0``
  is ignored (random and zero duals give bit-identical iterates). Known gap on
  the canonical NMPC: while an input bound and a state inequality (the speed
  limit) are active together, its inertia correction grows like ``1/mu`` and it
  stalls or stops off IPOPT's control by 1.5e-3; on those steps, and on a
  two-stage QP with one of each, it converges once either is dropped
  (benchmarks/README.md).
- ``"sqpmethod"``: CasADi's SQP with exact Hessian and a QP solver ``qpsol``
  (``"qrqp"`` and ``"qpoases"`` active set, ``"hpipm"`` interior point, ``"osqp"``
  ADMM). With a shifted primal-dual warm start it usually needs one iteration per step.
- ``"osqp"``: not an nlpsol plugin but the NMPC's own sequential QP on the
  ``osqp`` package (:mod:`chase.solvers.nmpc_osqp`, built by ``make_nmpc``); the other
  problems reject it.
- ``"gradient"``: not an nlpsol plugin either but the gradient method of thesis 7.3.2
  (:class:`chase.solvers.gradient_oc.GradientOC`, Algorithm 6 with the speed limit by an
  augmented Lagrangian) on the NMPC's problem, built by ``make_nmpc`` with its own descent
  options (``max_iter``, ``max_cpu_time`` and ``tol`` here do not apply); the other problems reject it.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

from chase.models._validate import positive

BACKENDS = ("ipopt", "fatrop", "sqpmethod", "osqp", "gradient")
QP_SOLVERS = ("qrqp", "hpipm", "osqp", "qpoases")


@dataclass(frozen=True)
class Backend:
    """An NLP solver plugin and its limits for one solve.

    Attributes
    ----------
    name : str
        ``"ipopt"``, ``"fatrop"``, ``"sqpmethod"``, or (NMPC only) ``"osqp"`` or ``"gradient"``.
    qpsol : str
        QP solver of ``sqpmethod``: ``"qrqp"``, ``"hpipm"``, ``"osqp"`` or ``"qpoases"``.
    max_iter : int
        Iteration cap per solve (>= 1).
    max_cpu_time : float
        CPU-time cap per solve in seconds (IPOPT only; the other plugins have no
        time limit and are bounded by ``max_iter``).
    tol : float
        Convergence tolerance (IPOPT/fatrop ``tol``, SQP ``tol_pr`` and ``tol_du``).
    options : Mapping
        Extra plugin options in CasADi's flat form (e.g. ``{"ipopt.mu_init": 1e-3}``),
        merged last so they override everything here.
    """

    name: str = "ipopt"
    qpsol: str = "qrqp"
    max_iter: int = 200
    max_cpu_time: float = 1.0  # s
    tol: float = 1e-8
    options: Mapping[str, Any] = field(default_factory=dict, hash=False)

    def __post_init__(self) -> None:
        if self.name not in BACKENDS:
            raise ValueError(f"backend.name: must be one of {', '.join(BACKENDS)}, got {self.name!r}")
        if self.qpsol not in QP_SOLVERS:
            raise ValueError(f"backend.qpsol: must be one of {', '.join(QP_SOLVERS)}, got {self.qpsol!r}")
        if isinstance(self.max_iter, bool) or not isinstance(self.max_iter, int) or self.max_iter < 1:
            raise ValueError(f"backend.max_iter: must be an integer >= 1, got {self.max_iter!r}")
        positive("backend.max_cpu_time", self.max_cpu_time)
        positive("backend.tol", self.tol)
        if not isinstance(self.options, Mapping):
            raise ValueError(f"backend.options: must be a mapping, got {type(self.options).__name__}")
        object.__setattr__(self, "options", MappingProxyType(dict(self.options)))


def as_backend(backend: Backend | str) -> Backend:
    """Accept a :class:`Backend` or a plugin name (``"sqpmethod:hpipm"`` selects the QP solver)."""
    if isinstance(backend, Backend):
        return backend
    if isinstance(backend, str):
        name, _, qpsol = backend.partition(":")
        return Backend(name=name, qpsol=qpsol or "qrqp")
    raise ValueError(f"backend: must be a Backend or a plugin name, got {backend!r}")


def _qp_options(backend: Backend) -> dict[str, Any]:
    """Quiet options for the QP solver inside ``sqpmethod``."""
    quiet: dict[str, dict[str, Any]] = {
        "qrqp": {"print_iter": False, "print_header": False, "print_info": False},
        # hpipm's default residuals leave the SQP step too inexact: on the canonical
        # NMPC problem the line search then fails; 1e-9 converges.
        "hpipm": {"hpipm": {"mode": "balance", "iter_max": 20, "res_g_max": 1e-9, "res_b_max": 1e-9,
                            "res_d_max": 1e-9, "res_m_max": 1e-9}},
        # polishing recovers the active-set solution; tighter ADMM tolerances only
        # cost time (measured: 1e-9 gave a 1.3 s worst step on the canonical loop)
        "osqp": {"osqp": {"verbose": False, "eps_abs": 1e-6, "eps_rel": 1e-6, "polish": True,
                          "max_iter": 4000},
                 "warm_start_primal": True, "warm_start_dual": True},
        # (its licence banner at construction is not an option: CompiledOpti silences it)
        "qpoases": {"printLevel": "none"},
    }
    return {**quiet[backend.qpsol], "error_on_fail": False, "print_time": False}


def solver_options(backend: Backend | str, equality: Sequence[bool] | None = None,
                   *, warm_start: bool = False) -> tuple[str, dict[str, Any]]:
    """The nlpsol plugin name and its options for repeated solves.

    Parameters
    ----------
    backend : Backend or str
        The backend choice.
    equality : sequence of bool, optional
        One flag per constraint row, true for equalities; required by fatrop's
        structure detection and ignored by the other plugins.
    warm_start : bool
        Build for a primal-dual initial guess: IPOPT's warm-start point with
        small bound pushes (so the guess is not pushed back into the interior)
        and the adaptive barrier update; a small initial barrier for fatrop
        (whose interface ignores the duals).
        Ignored by sqpmethod, which always uses the guess.

    Returns
    -------
    tuple of (str, dict)
        Arguments for ``casadi.nlpsol(name, plugin, nlp, options)``.
    """
    b = as_backend(backend)
    if b.name == "osqp":
        raise ValueError("backend.name: 'osqp' is the NMPC's own QP solver (chase.solvers.nmpc_osqp.make_nmpc), "
                         "not an nlpsol plugin; use ipopt, fatrop or sqpmethod:osqp here")
    if b.name == "gradient":
        raise ValueError("backend.name: 'gradient' is the NMPC's gradient method (chase.solvers.nmpc_osqp.make_nmpc), "
                         "not an nlpsol plugin; use ipopt, fatrop or sqpmethod here")
    common: dict[str, Any] = {"print_time": False, "error_on_fail": False, "expand": True}
    if b.name == "ipopt":
        opts = {**common, "ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.max_iter": b.max_iter,
                "ipopt.max_cpu_time": b.max_cpu_time, "ipopt.tol": b.tol}
        if warm_start:
            # Measured on the canonical NMPC closed loop: the adaptive barrier update
            # needs a third of the iterations of the monotone one from a shifted guess.
            opts.update({"ipopt.warm_start_init_point": "yes", "ipopt.warm_start_bound_push": 1e-9,
                         "ipopt.warm_start_slack_bound_push": 1e-9,
                         "ipopt.warm_start_mult_bound_push": 1e-9, "ipopt.mu_strategy": "adaptive"})
    elif b.name == "fatrop":
        if equality is None:
            raise ValueError("equality: fatrop needs one equality flag per constraint row")
        opts = {**common, "structure_detection": "auto", "equality": [bool(e) for e in equality],
                "fatrop.print_level": 0, "fatrop.max_iter": b.max_iter, "fatrop.tol": b.tol}
        if warm_start:
            # Measured on the canonical NMPC loop: 12 instead of 19 iterations per step and
            # 1 instead of 8 unconverged solves in 100; smaller or larger mu_init is worse.
            # (This fatrop build rejects warm_start_init_point.)
            opts.update({"fatrop.mu_init": 1e-5})
    else:
        opts = {**common, "qpsol": b.qpsol, "qpsol_options": _qp_options(b),
                "hessian_approximation": "exact", "max_iter": b.max_iter, "tol_pr": b.tol,
                "tol_du": b.tol, "print_header": False, "print_iteration": False,
                "print_status": False}
    opts.update(b.options)
    return b.name, opts
