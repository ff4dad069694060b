"""A named, bounded symbolic constraint ``lb <= expr <= ub``."""
from __future__ import annotations

from typing import Any, NamedTuple

import casadi as ca


class Constraint(NamedTuple):
    """``lb <= expr <= ub``; bounds may be numbers or symbols (``opti.parameter``)."""

    name: str
    lb: Any
    expr: Any
    ub: Any

    def bounded(self, opti: ca.Opti) -> Any:
        """The constraint as an Opti expression, for ``opti.subject_to``."""
        return opti.bounded(self.lb, self.expr, self.ub)

    def violation(self) -> Any:
        """``max(0, lb - expr, expr - ub)``: zero when satisfied."""
        return ca.fmax(0, ca.fmax(self.lb - self.expr, self.expr - self.ub))
