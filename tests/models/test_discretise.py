"""Discretisations: Euler is thesis eq. (3.6), ZOH is exact, RK4 converges."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from chase.models import double_integrator, euler, euler_matrices, rk4, zoh, zoh_matrices


@pytest.mark.parametrize("dim", [2, 3])
def test_euler_equals_matrices_of_eq_3_6(dim, rng):
    dt = 0.7
    f, g = euler_matrices(dim, dt)
    eye, zero = np.eye(dim), np.zeros((dim, dim))
    # (3.6) written out by hand, not through the helper under test.
    assert np.array_equal(f, np.block([[eye, dt * eye], [zero, eye]]))
    assert np.array_equal(g, np.vstack([zero, dt * eye]))
    step = euler(double_integrator(dim))
    for _ in range(5):
        x, u = rng.normal(size=2 * dim), rng.normal(size=dim)
        assert np.array_equal(np.asarray(step(x, u, dt)).ravel(), f @ x + g @ u)


@pytest.mark.parametrize("dim", [2, 3])
def test_zoh_equals_fine_rk4(dim, rng):
    dt = 1.3
    fine = rk4(double_integrator(dim), n_sub=2000)
    exact = zoh(dim)
    f, g = zoh_matrices(dim, dt)
    for _ in range(5):
        x, u = rng.normal(size=2 * dim) * 10, rng.normal(size=dim)
        x_zoh = np.asarray(exact(x, u, dt)).ravel()
        np.testing.assert_allclose(x_zoh, np.asarray(fine(x, u, dt)).ravel(), atol=1e-9, rtol=0)
        np.testing.assert_allclose(x_zoh, f @ x + g @ u, atol=1e-12)


def test_rk4_fourth_order_on_a_nonlinear_oscillator():
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u")
    pendulum = ca.Function("pendulum", [x, u], [ca.vertcat(x[1], -ca.sin(x[0]) + u)], ["x", "u"], ["xdot"])
    reference = np.asarray(rk4(pendulum, 4096)([1.0, 0.0], 0.0, 2.0)).ravel()
    errors = [np.linalg.norm(np.asarray(rk4(pendulum, n)([1.0, 0.0], 0.0, 2.0)).ravel() - reference) for n in (8, 16)]
    # Halving the step divides the error by about 2^4.
    assert 12 < errors[0] / errors[1] < 20


def test_discretisations_have_named_io():
    step = rk4(double_integrator(3), 2)
    assert [step.name_in(i) for i in range(3)] == ["x", "u", "dt"]
    assert step.name_out(0) == "x_next"
    assert zoh(3).name_out(0) == "x_next"


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: euler_matrices(3, 0.0), "dt: must be > 0"),
        (lambda: zoh_matrices(3, -1.0), "dt: must be > 0"),
        (lambda: double_integrator(4), "dim: must be 2 or 3"),
        (lambda: rk4(double_integrator(2), 0), "n_sub: must be an integer >= 1"),
    ],
)
def test_bad_discretisation_arguments(call, match):
    with pytest.raises(ValueError, match=match):
        call()
