"""Evaluate a scalar-expression ``casadi.Function`` over many columns at once with numpy.

CasADi's own evaluation of an SX Function on ``n`` columns runs its virtual
machine ``n`` times (about 40 ns per instruction and column here); the
sampling reference evaluates constraints on thousands of candidate controls
per solve, where that dominated its time. :class:`BatchFunction` reads the
Function's instruction list once and compiles it into one generated Python
function with one numpy operation per instruction over all columns, so the
cost is set by numpy's kernels (and, for a few columns, by the operation count).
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


_CORRECTLY_ROUNDED = {ca.OP_CONST, ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_ASSIGN, ca.OP_ADD, ca.OP_SUB, ca.OP_MUL,
                      ca.OP_DIV, ca.OP_NEG, ca.OP_SQ, ca.OP_TWICE, ca.OP_INV, ca.OP_SQRT, ca.OP_FABS, ca.OP_FMIN,
                      ca.OP_FMAX}


def correctly_rounded(f: ca.Function) -> bool:
    """Whether every operation of ``f`` is a correctly rounded IEEE one (arithmetic, sqrt, abs, min, max).

    Then :class:`BatchFunction` and CasADi's own evaluation agree bit for bit,
    so callers may pick whichever is faster for the batch at hand.
    """
    f = f if f.is_a("SXFunction") else f.expand()
    return all(f.instruction_id(k) in _CORRECTLY_ROUNDED for k in range(f.n_instructions()))


# Plain operators on these (the same IEEE operation as the ufunc) also run on numpy
# scalars, where they are several times faster than a ufunc call.
_INFIX = {ca.OP_ADD: "({} + {})", ca.OP_SUB: "({} - {})", ca.OP_MUL: "({} * {})", ca.OP_DIV: "({} / {})",
          ca.OP_NEG: "(-{})", ca.OP_SQ: "({0} * {0})", ca.OP_TWICE: "(2.0 * {})", ca.OP_INV: "(1.0 / {})",
          ca.OP_ASSIGN: "{}"}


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
        lines: list[str] = []
        env: dict = {}
        for k in range(f.n_instructions()):
            op = f.instruction_id(k)
            if op == ca.OP_CONST:
                env[f"c{k}"] = f.instruction_constant(k)
                lines.append(f"w{f.instruction_output(k)[0]} = c{k}")
            elif op == ca.OP_INPUT:
                (i, row), (slot,) = f.instruction_input(k), f.instruction_output(k)[:1]
                lines.append(f"w{slot} = inputs[{i}][{row}]")
            elif op == ca.OP_OUTPUT:
                (slot,), (o, row) = f.instruction_input(k)[:1], f.instruction_output(k)
                lines.append(f"out[{o}][{row}] = w{slot}")
            elif op in _INFIX:
                args = [f"w{a}" for a in f.instruction_input(k)[:2 if op in _BINARY else 1]]
                lines.append(f"w{f.instruction_output(k)[0]} = " + _INFIX[op].format(*args))
            elif op in _BINARY:
                a, b = f.instruction_input(k)[:2]
                env.setdefault(f"b{op}", _BINARY[op])
                lines.append(f"w{f.instruction_output(k)[0]} = b{op}(w{a}, w{b})")
            elif op in _UNARY:
                env.setdefault(f"u{op}", _UNARY[op])
                lines.append(f"w{f.instruction_output(k)[0]} = u{op}(w{f.instruction_input(k)[0]})")
            else:
                raise ValueError(f"{f.name()}: operation {op} has no numpy form")
        # One generated function runs the whole instruction list: no per-instruction
        # dispatch in Python, the same numpy operations in the same order.
        source = "def _run(inputs, out):\n" + "".join(f"    {line}\n" for line in lines) + "    return None\n"
        exec(compile(source, f"<batch {f.name()}>", "exec"), env)
        self._run = env["_run"]

    def __call__(self, *args: np.ndarray) -> list[np.ndarray]:
        if len(args) != len(self.size_in):
            raise ValueError(f"expected {len(self.size_in)} inputs, got {len(args)}")
        inputs = [np.asarray(a, dtype=float).reshape(size, -1) for a, size in zip(args, self.size_in)]
        n = max(a.shape[1] for a in inputs) if inputs else 1
        # A single column (a parameter vector, one point) enters as numpy scalars, not 1-element arrays.
        columns = [list(a[:, 0]) if a.shape[1] == 1 else a for a in inputs]
        out = [np.zeros((size, n)) for size in self.size_out]
        with np.errstate(all="ignore"):  # as CasADi: inf and nan propagate silently
            self._run(columns, out)
        return out
