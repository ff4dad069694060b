"""BatchFunction replays an SX Function with numpy: same numbers as CasADi, column by column."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from chase.ocp.nlp.batch_eval import BatchFunction, correctly_rounded


def test_matches_casadi_on_many_operations(rng):
    x, p = ca.SX.sym("x", 3), ca.SX.sym("p", 2)
    exprs = [ca.sqrt(x[0] ** 2 + x[1] ** 2 + 1), ca.atan2(x[1], x[0]), ca.fmax(x[0], p[0]) - ca.fmin(x[1], p[1]),
             ca.exp(-x[2] ** 2) * ca.cos(x[0]) + ca.sin(x[1]) / (1 + x[2] ** 2), ca.fabs(x[0]) * ca.sign(x[1]),
             ca.if_else(x[0] > p[0], x[1], 0.0), ca.log(1 + x[2] ** 2) + ca.tanh(x[0]) + ca.power(2 + x[1] ** 2, p[1]),
             x[0] * 2 - x[1] / 3 + 4.0, ca.constpow(x[2], 3), 1 / (1 + x[0] ** 2)]
    f = ca.Function("f", [x, p], [ca.vertcat(*exprs), ca.dot(x, x)])
    X, P = rng.normal(size=(3, 500)), np.array([0.3, 1.7])
    g, h = BatchFunction(f)(X, P)
    np.testing.assert_allclose(g, np.asarray(f(X, P)[0]), rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(h, np.asarray(f(X, P)[1]), rtol=1e-14)
    assert g.shape == (len(exprs), 500)


def test_shared_and_per_column_inputs_and_mx(rng):
    x, p = ca.MX.sym("x", 2), ca.MX.sym("p", 2)
    f = ca.Function("f", [x, p], [x * p])
    X, P = rng.normal(size=(2, 7)), rng.normal(size=(2, 7))
    np.testing.assert_allclose(BatchFunction(f)(X, P)[0], X * P)
    np.testing.assert_allclose(BatchFunction(f)(X, P[:, 0])[0], X * P[:, :1])


def test_division_by_zero_propagates_silently():
    x = ca.SX.sym("x")
    out = BatchFunction(ca.Function("f", [x], [1 / x]))(np.array([0.0, 2.0]))[0]
    assert np.isinf(out[0, 0]) and out[0, 1] == 0.5


def test_correctly_rounded_functions_equal_casadi_bit_for_bit(rng):
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p", 2)
    exact = ca.Function("f", [x, p], [ca.vertcat(ca.sqrt(x[0] ** 2 + p[0]) / (x[1] - p[1]),
                                                 ca.fmax(2 * x[0], -x[1]) * p[1], 1 / x[0])])
    assert correctly_rounded(exact) and not correctly_rounded(ca.Function("g", [x], [ca.sin(x)]))
    for n in (1, 40):  # one column runs on numpy scalars, many on arrays
        X, P = rng.normal(size=(2, n)), rng.normal(size=2)
        X[0, 0] = 0.0  # 1/0: inf on both sides
        got = BatchFunction(exact)(X, P)[0]
        want = np.column_stack([np.asarray(exact(X[:, k], P)).ravel() for k in range(n)])
        assert np.array_equal(got, want, equal_nan=True)


def test_unsupported_operation_rejected():
    x = ca.SX.sym("x")
    with pytest.raises(ValueError, match="no numpy form"):
        BatchFunction(ca.Function("f", [x], [ca.erf(x)]))
