"""Gradient optimal control (Algorithm 6): reaches the IPOPT optimum, projects, descends
monotonically, warm starts, open-loop replay, validation and failure paths."""
from __future__ import annotations

import numpy as np
import pytest

from chase.models.discretise import zoh_matrices
from chase.ocp.horizon.nmpc import NMPC, NMPCParams
from chase.solvers.gradient_oc import GradientOC
from chase.solvers.params import GradientOCParams
from tests.support.canonical_problem import X0, circle_target


@pytest.fixture(scope="module")
def ipopt_canonical():
    return NMPC(NMPCParams()).solve(X0, circle_target(0.0))


def test_reaches_ipopt_cost_on_canonical_problem(ipopt_canonical):
    sol = GradientOC(GradientOCParams()).solve(X0, circle_target(0.0))
    assert sol.success, sol.status
    assert abs(sol.cost - ipopt_canonical.cost) <= 0.01 * ipopt_canonical.cost
    # the speed limit is only penalised: a small excess is the price
    assert sol.extra["max_speed_excess"] < 0.1
    assert np.all(sol.U >= -5.0) and np.all(sol.U <= 5.0)
    np.testing.assert_allclose(sol.u, ipopt_canonical.u, atol=1e-3)
    assert sol.iterations > 1 and sol.solve_time > 0
    F, G = zoh_matrices(3, 0.1)
    for k in range(20):  # the single-shooting plan is the ZOH rollout
        np.testing.assert_allclose(sol.X[k + 1], F @ sol.X[k] + G @ sol.U[k], atol=1e-9)


def test_unconstrained_matches_nmpc(rng):
    big = dict(N=10, dt=0.2, u_min=(-1e4,) * 3, u_max=(1e4,) * 3, v_max=1e5, w_pos=1.0, w_u=0.5, w_final=3.0)
    x0 = np.r_[rng.normal(0, 30, 3), rng.normal(0, 3, 3)]
    R = rng.normal(0, 20, (11, 3))
    ref = NMPC(NMPCParams(**big)).solve(x0, R)
    sol = GradientOC(GradientOCParams(**big, speed_penalty=0.0, eps=0.0, pg_tol=1e-9)).solve(x0, R)
    assert sol.success and ref.success
    np.testing.assert_allclose(sol.cost, ref.cost, rtol=1e-9)
    np.testing.assert_allclose(sol.U, ref.U, atol=1e-5)


def test_descent_is_monotone_and_projected():
    costs = []
    for n in (1, 2, 5, 20, 100):
        sol = GradientOC(GradientOCParams(max_iter=n, u_min=(-1.0, -2.0, -0.5), u_max=(1.0, 2.0, 0.5)))
        s = sol.solve(X0, circle_target(0.0))
        costs.append(s.extra["objective"])
        assert np.all(s.U >= [-1.0, -2.0, -0.5]) and np.all(s.U <= [1.0, 2.0, 0.5])
    assert all(b <= a for a, b in zip(costs, costs[1:]))
    assert costs[-1] < costs[0]


def test_warm_start_needs_fewer_iterations():
    F, G = zoh_matrices(3, 0.1)
    warm, cold = GradientOC(), GradientOC()
    x, n_warm, n_cold = X0.copy(), 0, 0
    for i in range(8):
        target = circle_target(0.1 * i)
        cold.reset()
        a, b = warm.solve(x, target), cold.solve(x, target)
        assert a.success and b.success
        n_warm, n_cold = n_warm + a.iterations, n_cold + b.iterations
        x = F @ x + G @ a.u
    assert n_warm < n_cold


def test_open_loop_plans_once_and_replays():
    F, G = zoh_matrices(3, 0.1)
    oc = GradientOC(GradientOCParams(N=5))
    first = oc.step_open_loop(X0, circle_target(0.0))
    assert first.iterations > 0 and first.extra["stage"] == 0
    x = F @ X0 + G @ first.u
    for k in range(1, 5):
        s = oc.step_open_loop(x, circle_target(0.1 * k))
        assert s.iterations == 0 and s.extra["stage"] == k
        np.testing.assert_array_equal(s.u, first.U[k])
        np.testing.assert_allclose(s.X[0], x, atol=1e-9)  # the plant follows the planned rollout
        x = F @ x + G @ s.u
    again = oc.step_open_loop(x, circle_target(0.5))  # plan used up: a new plan
    assert again.iterations > 0 and again.extra["stage"] == 0
    switched = oc.step_open_loop(x, (np.zeros(3), np.zeros(3)), replan=True)
    assert switched.iterations > 0 and switched.extra["stage"] == 0
    assert not np.allclose(switched.U, again.U)


def test_iteration_cap_returns_unsuccessful_solution():
    sol = GradientOC(GradientOCParams(max_iter=1)).solve(X0, circle_target(0.0))
    assert not sol.success and sol.status == "max_iter" and sol.iterations == 1
    assert np.all(np.isfinite(sol.U)) and sol.U.shape == (20, 3) and sol.X.shape == (21, 6)


@pytest.mark.parametrize("kwargs, match", [
    ({"N": 0}, "N"),
    ({"dt": 0.0}, "dt"),
    ({"dt": -1.0}, "dt"),
    ({"w_pos": -1.0}, "w_pos"),
    ({"w_u": -1.0}, "w_u"),
    ({"w_final": -1.0}, "w_final"),
    ({"u_max": (5.0, -6.0, 5.0)}, r"u_min\[1\]"),
    ({"speed_penalty": -1.0}, "speed_penalty"),
    ({"max_iter": 0}, "max_iter"),
    ({"eps": -1e-9}, "eps"),
    ({"armijo_c": 0.0}, "armijo_c"),
    ({"armijo_c": 1.0}, "armijo_c"),
    ({"armijo_beta": 1.5}, "armijo_beta"),
    ({"step_max": 0.0}, "step_max"),
])
def test_bad_parameters_rejected(kwargs, match):
    with pytest.raises(ValueError, match=match) as err:
        GradientOCParams(**kwargs)
    assert "\n" not in str(err.value)
