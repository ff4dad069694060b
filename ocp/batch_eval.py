"""Evaluate a scalar-expression ``casadi.Function`` over many columns at once with numpy.

CasADi's own evaluation of an SX Function on ``n`` columns runs its virtual
machine ``n`` times (about 40 ns per instruction and column here); the
sampling reference evaluates constraints on thousands of candidate controls
per solve, where that dominated its time. :class:`BatchFunction` reads the
Function's instruction list once and replays it with one numpy operation per
instruction over all columns, so the cost is set by numpy's kernels.
"""
from __future__ import annotations

from collections.abc import Callable

import casadi as ca
import numpy as np


def _where(cond: np.ndarray, x: np.ndarray) -> np.ndarray:
    return np.where(cond != 0, x, 0.0)


_UNARY: dict[int, Callable[[np.ndarray], np.ndarray]] = {
    ca.OP_ASSIGN: lambda x: x, ca.OP_NEG: np.negative, ca.OP_SQ: np.square, ca.OP_TWICE: lambda x: 2.0 * x,
    ca.OP_INV: lambda x: 1.0 / x, ca.OP_SQRT: np.sqrt, ca.OP_EXP: np.exp, ca.OP_LOG: np.log,
    ca.OP_SIN: np.sin, ca.OP_COS: np.cos, ca.OP_TAN: np.tan, ca.OP_ASIN: np.arcsin, ca.OP_ACOS: np.arccos,
    ca.OP_ATAN: np.arctan, ca.OP_SINH: np.sinh, ca.OP_COSH: np.cosh, ca.OP_TANH: np.tanh,
    ca.OP_FABS: np.abs, ca.OP_SIGN: np.sign, ca.OP_FLOOR: np.floor, ca.OP_CEIL: np.ceil,
    ca.OP_NOT: lambda x: (x == 0).astype(float),
}
_BINARY: dict[int, Callable[[np.ndarray, np.ndarray], np.ndarray]] = {
    ca.OP_ADD: np.add, ca.OP_SUB: np.subtract, ca.OP_MUL: np.multiply, ca.OP_DIV: np.divide,
    ca.OP_POW: np.power, ca.OP_CONSTPOW: np.power, ca.OP_FMIN: np.fmin, ca.OP_FMAX: np.fmax,
    ca.OP_ATAN2: np.arctan2, ca.OP_HYPOT: np.hypot, ca.OP_COPYSIGN: np.copysign, ca.OP_FMOD: np.fmod,
    ca.OP_LT: lambda a, b: (a < b).astype(float), ca.OP_LE: lambda a, b: (a <= b).astype(float),
    ca.OP_EQ: lambda a, b: (a == b).astype(float), ca.OP_NE: lambda a, b: (a != b).astype(float),
    ca.OP_AND: lambda a, b: ((a != 0) & (b != 0)).astype(float),
    ca.OP_OR: lambda a, b: ((a != 0) | (b != 0)).astype(float), ca.OP_IF_ELSE_ZERO: _where,
}


class BatchFunction:
    """``f`` evaluated column-wise over numpy arrays.

    Parameters
    ----------
    f : casadi.Function
        An SX Function (an MX one is expanded) with dense inputs and outputs.

    Calling it with one array per input, each of shape ``(numel,)`` (the same
    for every column) or ``(numel, n)`` (one column each), returns one array
    ``(numel, n)`` per output, like ``f`` called on ``n`` columns.
    """

    def __init__(self, f: ca.Function) -> None:
        f = f if f.is_a("SXFunction") else f.expand()
        for i in range(f.n_in()):
            if not f.sparsity_in(i).is_dense():
                raise ValueError(f"{f.name()}: input {i} must be dense")
        self.n_out, self.size_out = f.n_out(), [f.sparsity_out(i).nnz() for i in range(f.n_out())]
        self.size_in = [f.sparsity_in(i).nnz() for i in range(f.n_in())]
        self._work = f.sz_w()
        self._program = []
        for k in range(f.n_instructions()):
            op = f.instruction_id(k)
            if op == ca.OP_CONST:
                self._program.append((op, f.instruction_output(k)[0], f.instruction_constant(k)))
            elif op in (ca.OP_INPUT, ca.OP_OUTPUT):
                self._program.append((op, tuple(f.instruction_input(k)), tuple(f.instruction_output(k))))
            elif op in _UNARY or op in _BINARY:
                self._program.append((op, f.instruction_output(k)[0], tuple(f.instruction_input(k))))
            else:
                raise ValueError(f"{f.name()}: operation {op} has no numpy form")

    def __call__(self, *args: np.ndarray) -> list[np.ndarray]:
        if len(args) != len(self.size_in):
            raise ValueError(f"expected {len(self.size_in)} inputs, got {len(args)}")
        inputs = [np.asarray(a, dtype=float).reshape(size, -1) for a, size in zip(args, self.size_in)]
        n = max(a.shape[1] for a in inputs) if inputs else 1
        w: list = [None] * self._work
        out = [np.zeros((size, n)) for size in self.size_out]
        with np.errstate(all="ignore"):  # as CasADi: inf and nan propagate silently
            self._run(inputs, w, out)
        return out

    def _run(self, inputs: list[np.ndarray], w: list, out: list[np.ndarray]) -> None:
        for op, a, b in self._program:
            if op == ca.OP_CONST:
                w[a] = b
            elif op == ca.OP_INPUT:
                w[b[0]] = inputs[a[0]][a[1]]
            elif op == ca.OP_OUTPUT:
                out[b[0]][b[1]] = w[a[0]]
            elif op in _BINARY:
                w[a] = _BINARY[op](w[b[0]], w[b[1]])
            else:
                w[a] = _UNARY[op](w[b[0]])
