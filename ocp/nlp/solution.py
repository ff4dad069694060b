"""The typed result every problem in :mod:`ocp` and :mod:`solvers` returns."""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

FALLBACK_FROM = "fallback_from"
"""Key of :attr:`Solution.extra` set when a problem's own backend failed and its fallback backend
solved instead: the failed backend and its status (``"sqpmethod: Search_Direction_Becomes_Too_Small"``).
The receding-horizon driver counts a converged such solve as a ``backend`` fallback, not as a failed solve.
"""


@dataclass(frozen=True)
class Solution:
    """Result of one optimal-control solve (``docs/models.md``, "Problems").

    Attributes
    ----------
    u : numpy.ndarray
        The control to apply now (first stage), shape ``(nu,)``.
    cost : float
        Objective value at the returned iterate (for min-max problems the
        true worst case over the adversary, not the epigraph variable).
    success : bool
        Whether the solver reports convergence; ``False`` still carries the
        best iterate found, never raises.
    status : str
        The solver's return status (e.g. IPOPT's ``Solve_Succeeded``).
    iterations : int
        Solver iterations (IPOPT iterations, gradient steps, ...).
    solve_time : float
        Wall time of the solve in seconds.
    U, X : numpy.ndarray or None
        Control plan ``(N, nu)`` and state plan ``(N + 1, nx)`` where the
        problem has a horizon.
    extra : dict
        Problem-specific outputs, e.g. ``theta`` (worst-case target heading)
        for the min-max tracker, or constraint violation.
    """

    u: np.ndarray
    cost: float
    success: bool
    status: str
    iterations: int
    solve_time: float
    U: np.ndarray | None = None
    X: np.ndarray | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def replace(self, **changes: Any) -> Solution:
        """A copy with some fields changed (e.g. the driver marking a fallback)."""
        return replace(self, **changes)

    def allclose(self, other: Solution, *, atol: float = 1e-6, rtol: float = 1e-6) -> bool:
        """Whether two solutions agree in control, plans and cost (for tests)."""
        pairs = [(self.u, other.u), (self.U, other.U), (self.X, other.X)]
        for a, b in pairs:
            if (a is None) != (b is None):
                return False
            if a is not None and b is not None and not np.allclose(a, b, atol=atol, rtol=rtol):
                return False
        return bool(np.isclose(self.cost, other.cost, atol=atol, rtol=rtol))

    def to_json(self) -> dict[str, Any]:
        """The JSON output of ``chase solve`` (``chase solve --help``)."""
        out: dict[str, Any] = {
            "u": np.asarray(self.u, dtype=float).tolist(),
            "cost": float(self.cost),
            "success": bool(self.success),
            "status": str(self.status),
            "iterations": int(self.iterations),
            "solve_time": float(self.solve_time),
        }
        if self.U is not None:
            out["U"] = np.asarray(self.U, dtype=float).tolist()
        if self.X is not None:
            out["X"] = np.asarray(self.X, dtype=float).tolist()
        for key, value in self.extra.items():
            out[key] = np.asarray(value).tolist() if isinstance(value, np.ndarray) else value
        return out
