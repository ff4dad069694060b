"""One stage's control problem, described for any solver (Opti or the sampling reference).

Every Opti problem of the toolkit (tracker, evader, altitude, cooperative)
exposes a :class:`StageProblem`, because all of them are compared against the
sampling reference of :mod:`chase.solvers.sampling`, which needs only this
description: a cost, an optional adversary, constraints ``g <= 0`` and a
bounding box of the controls.

The adversary variable ``w`` is a unit direction: ``(cos theta, sin theta)``
on the circle (``nw = 2``) or a point of the unit sphere (``nw = 3``);
``nw = 0`` means no adversary.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from chase.ocp.nlp.batch_eval import BatchFunction, correctly_rounded
from chase.ocp.nlp.layout import Layout

OUTER = ("min", "max")
INNER = {"min": "max", "max": "min"}


@dataclass(frozen=True)
class StageProblem:
    """``outer_u inner_w cost(u, w, p)`` subject to ``constraints(u, p) <= 0``.

    Attributes
    ----------
    name : str
        Short name, for logs.
    nu, nw : int
        Control size; adversary direction size (2, 3, or 0 for none).
    layout : Layout
        Names of the entries of the parameter vector ``p``.
    cost : casadi.Function
        ``(u, w, p) -> J`` (scalar); called with ``k`` columns in ``u``/``w`` it
        evaluates ``k`` cases (CasADi's automatic map).
    outer : str
        ``"min"`` (a pursuer) or ``"max"`` (an evader).
    inner : str or None
        The adversary's goal, the opposite of ``outer``; ``None`` without adversary.
    constraints : casadi.Function
        ``(u, p) -> g``, feasible where every ``g <= 0``.
    box : casadi.Function
        ``p -> (u_lb, u_ub)``, a box containing the feasible set (for sampling).
    closed_form : casadi.Function or None
        ``(u, p) -> (J_inner, w_inner)``: the inner optimum and the adversary's
        choice in closed form, where one exists (smoothed as the Opti form is).
    lift : casadi.Function or None
        ``(u, p) -> (base, k, a)`` with ``J_inner = base + k |a|`` (``a``
        includes the smoothing as an extra entry): the closed form split at its
        norm so the NLP can lift ``|a|`` into a variable ``tau >= |a|`` (a
        second-order cone). Requires ``sign * k >= 0``. The smoothed norm itself
        has curvature ``~1/eps`` at ``a = 0``, where Newton steps overshoot.
    cost_batch : callable or None
        Numpy version of ``cost`` on a batch: ``(U (nu, n, 1), W (nw, 1, m), p)
        -> (n, m)``, from the same formula; faster than the Function for
        thousands of samples.
    boundary : callable or None
        ``(p, n_edge) -> (m, nu)`` points on (or near) the boundary of the
        feasible set, ``n_edge`` per edge or arc; candidates, filtered by ``constraints``.
    """

    name: str
    nu: int
    nw: int
    layout: Layout
    cost: ca.Function
    outer: str
    inner: str | None
    constraints: ca.Function
    box: ca.Function
    closed_form: ca.Function | None = None
    lift: ca.Function | None = None
    cost_batch: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray] | None = None
    boundary: Callable[[np.ndarray, int], np.ndarray] | None = None
    _batch: dict[str, BatchFunction | None] = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.outer not in OUTER:
            raise ValueError(f"outer: must be 'min' or 'max', got {self.outer!r}")
        if self.inner not in (INNER[self.outer], None):
            raise ValueError(f"inner: must be {INNER[self.outer]!r} or None for outer {self.outer!r}, "
                             f"got {self.inner!r}")
        if self.nw not in (0, 2, 3) or (self.nw == 0) != (self.inner is None):
            raise ValueError(f"nw: must be 2 or 3 with an adversary and 0 without, got {self.nw!r}")
        np_ = self.layout.size
        if self.cost.n_in() != 3 or self.cost.size_in(0) != (self.nu, 1) or self.cost.size_in(2) != (np_, 1):
            raise ValueError(f"cost: must be a Function (u[{self.nu}], w[{self.nw}], p[{np_}]) -> J")
        if self.constraints.n_in() != 2 or self.constraints.size_in(0) != (self.nu, 1):
            raise ValueError(f"constraints: must be a Function (u[{self.nu}], p[{np_}]) -> g")
        if self.box.n_in() != 1 or self.box.n_out() != 2:
            raise ValueError(f"box: must be a Function p[{np_}] -> (u_lb, u_ub)")

    def sample_boundary(self, p: np.ndarray, n_edge: int) -> np.ndarray:
        """:attr:`boundary` at ``p``: ``(m, nu)`` candidates for multi-start solves.

        Raises ``ValueError`` for a problem without a boundary sampler.
        """
        if self.boundary is None:
            raise ValueError(f"{self.name}: the problem has no boundary sampler")
        return self.boundary(p, n_edge)

    @property
    def sign(self) -> float:
        """``+1`` for a minimiser, ``-1`` for a maximiser: ``phi = sign J`` is always minimised."""
        return 1.0 if self.outer == "min" else -1.0

    def violation(self, u: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Largest constraint violation ``max(0, max g)`` of each control, ``u`` of shape ``(n, nu)``.

        Evaluated by numpy over all rows at once (:class:`~chase.ocp.nlp.batch_eval.BatchFunction`).
        """
        u = np.atleast_2d(np.asarray(u, dtype=float))
        constraints = self._batch.get("constraints")
        if constraints is None:  # built on first use (never cached as None, unlike the box)
            constraints = self._batch["constraints"] = BatchFunction(self.constraints)
        g = constraints(u.T, np.asarray(p, dtype=float))[0]
        return np.maximum(g.max(axis=0), 0.0) if g.size else np.zeros(u.shape[0])

    def bounding_box(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(u_lb, u_ub)`` as 1-D arrays.

        By numpy where that gives CasADi's values bit for bit (no DM conversions).
        """
        if "box" not in self._batch:
            self._batch["box"] = BatchFunction(self.box) if correctly_rounded(self.box) else None
        box = self._batch["box"]
        if box is not None:
            lb, ub = box(np.asarray(p, dtype=float))
            return lb.ravel(), ub.ravel()
        lb, ub = self.box(p)
        return np.asarray(lb, dtype=float).ravel(), np.asarray(ub, dtype=float).ravel()

    def phi_batch(self, u: np.ndarray, w: np.ndarray, p: np.ndarray) -> np.ndarray:
        """``sign J`` for every control (rows of ``u``, ``(n, nu)``) against every direction (rows of ``w``).

        Returns ``(n, m)``; uses :attr:`cost_batch` when given, else the Function.
        """
        u = np.atleast_2d(np.asarray(u, dtype=float))
        w = np.atleast_2d(np.asarray(w, dtype=float))
        n, m = u.shape[0], w.shape[0]
        if self.cost_batch is not None:
            return self.sign * np.broadcast_to(self.cost_batch(u.T[:, :, None], w.T[:, None, :], p), (n, m))
        uu = np.repeat(u, m, axis=0).T
        ww = np.tile(w, (n, 1)).T if self.nw else np.zeros((0, n * m))
        return self.sign * np.asarray(self.cost(uu, ww, p), dtype=float).reshape(n, m)
