"""Sampling reference of the chapter 7 horizon problem against IPOPT on the canonical NMPC problem."""
from __future__ import annotations

import numpy as np
import pytest

from chase.models.discretise import zoh_matrices
from chase.ocp.horizon.cost import tracking_cost
from chase.ocp.horizon.nmpc import NMPC, NMPCParams
from chase.solvers.params import RandomShootingParams
from chase.solvers.random_shooting import RandomShooting, lifted_zoh, solve_random_shooting

X0 = np.array([100.0, -50.0, 0.0, 0.0, 10.0, 0.0])


def _target(t: float) -> tuple[np.ndarray, np.ndarray]:
    """The canonical target on ``[60 cos(0.1 t), 60 sin(0.1 t), 30]``: position and velocity."""
    return (np.array([60.0 * np.cos(0.1 * t), 60.0 * np.sin(0.1 * t), 30.0]),
            np.array([-6.0 * np.sin(0.1 * t), 6.0 * np.cos(0.1 * t), 0.0]))


@pytest.fixture(scope="module")
def ipopt():
    """IPOPT's optimum of the canonical problem (N 20, dt 0.1, |u_i| <= 5, |v| <= 20, weights 1, 0.1, 10)."""
    sol = NMPC(NMPCParams()).solve(X0, _target(0.0))
    assert sol.success
    return sol


def test_lifted_rollout_equals_stepping_the_zero_order_hold(rng):
    N, dt = 7, 0.3
    phi, gamma = lifted_zoh(N, dt)
    F, G = zoh_matrices(3, dt)
    x0, U = rng.standard_normal(6), rng.standard_normal((N, 3))
    x, expected = x0, [x0]
    for u in U:
        x = F @ x + G @ u
        expected.append(x)
    np.testing.assert_allclose((phi @ x0 + gamma @ U.ravel()).reshape(N + 1, 6), expected, atol=1e-12)


@pytest.mark.parametrize("seed", [0, 1])
def test_within_two_percent_of_the_ipopt_cost_and_never_below_it(ipopt, seed):
    """Over seeds 0-5 the default budget lands 0.8-1.1 % above IPOPT; 2 % leaves room for sampling noise."""
    sol = RandomShooting(rng=np.random.default_rng(seed)).solve(X0, _target(0.0))
    assert sol.success
    assert ipopt.cost * (1 - 1e-6) <= sol.cost <= 1.02 * ipopt.cost


def test_the_plan_is_feasible_and_its_cost_is_the_shared_tracking_cost():
    p = RandomShootingParams()
    sol = RandomShooting(p, rng=np.random.default_rng(3)).solve(X0, _target(0.0))
    R = np.array(_target(0.0)[0]) + np.outer(np.arange(p.N + 1) * p.dt, _target(0.0)[1])
    cost = float(tracking_cost(p.N, p.dt)(sol.X[:, :3].T, sol.U.T, R.T, p.weights.as_array()))
    assert sol.cost == pytest.approx(cost, rel=1e-12)
    assert np.all(sol.U >= np.array(p.u_min)) and np.all(sol.U <= np.array(p.u_max))
    assert np.linalg.norm(sol.X[1:, 3:], axis=1).max() <= p.v_max + 1e-6
    F, G = zoh_matrices(3, p.dt)
    np.testing.assert_allclose(sol.X[1:], sol.X[:-1] @ F.T + sol.U @ G.T, atol=1e-9)
    np.testing.assert_array_equal(sol.X[0], X0)
    np.testing.assert_array_equal(sol.u, sol.U[0])


def test_the_speed_limit_binds_and_only_the_penalty_enforces_it():
    loose = RandomShooting(RandomShootingParams(speed_penalty=0.0), rng=np.random.default_rng(0))
    sol = loose.solve(X0, _target(0.0))
    assert not sol.success and sol.extra["speed_excess"] > 0.1
    assert np.linalg.norm(sol.X[1:, 3:], axis=1).max() > 20.5


def test_reproducible_per_seed():
    a = RandomShooting(RandomShootingParams(n_iter=10), rng=np.random.default_rng(7)).solve(X0, _target(0.0))
    b = RandomShooting(RandomShootingParams(n_iter=10), rng=np.random.default_rng(7)).solve(X0, _target(0.0))
    c = RandomShooting(RandomShootingParams(n_iter=10), rng=np.random.default_rng(8)).solve(X0, _target(0.0))
    assert a.allclose(b, atol=0.0, rtol=0.0)
    assert not np.allclose(a.U, c.U)


def test_the_one_shot_function_is_a_cold_solve():
    p = RandomShootingParams(n_iter=5)
    a = solve_random_shooting(X0, *_target(0.0), np.random.default_rng(4), p)
    b = RandomShooting(p, rng=np.random.default_rng(4)).solve(X0, _target(0.0))
    assert a.allclose(b, atol=0.0, rtol=0.0)


def test_warm_start_from_the_shifted_plan_beats_a_cold_start_on_the_same_budget():
    p = RandomShootingParams(n_iter=5)
    solver = RandomShooting(p, rng=np.random.default_rng(0))
    x1 = solver.solve(X0, _target(0.0)).X[1]
    warm = solver.solve(x1, _target(p.dt))
    cold = RandomShooting(p, rng=np.random.default_rng(0)).solve(x1, _target(p.dt))
    assert warm.cost < 0.97 * cold.cost
    solver.reset()
    again = solver.solve(x1, _target(p.dt))
    assert again.cost > warm.cost


def test_a_predicted_trajectory_is_the_same_problem_as_its_position_velocity_pair():
    p = RandomShootingParams(n_iter=5)
    pos, vel = _target(0.0)
    R = pos + np.outer(np.arange(p.N + 1) * p.dt, vel)
    a = RandomShooting(p, rng=np.random.default_rng(2)).solve(X0, (pos, vel))
    b = RandomShooting(p, rng=np.random.default_rng(2)).solve(X0, R)
    assert a.allclose(b, atol=0.0, rtol=0.0)


@pytest.mark.parametrize("field, value", [
    ("n_samples", 1),
    ("n_elite", 500),
    ("n_iter", 0),
    ("smoothing", 0.0),
    ("smoothing", 1.5),
    ("std_init", 0.0),
    ("std_warm", -0.1),
    ("std_tol", -1.0),
    ("speed_penalty", float("nan")),
    ("N", 0),
])
def test_invalid_parameters_are_rejected_naming_the_field(field, value):
    with pytest.raises(ValueError, match=f"^{field}: ") as info:
        RandomShootingParams(**{field: value})
    assert "\n" not in str(info.value)


def test_a_generator_is_required():
    with pytest.raises(ValueError, match="^rng: "):
        RandomShooting(rng=np.random.RandomState(0))


@pytest.mark.parametrize("limits, field", [
    ({"u_min": [1.0, 1.0, 1.0], "u_max": [0.0, 0.0, 0.0]}, "u_min"),
    ({"u_max": [1.0, 1.0]}, "u_max"),
    ({"v_max": 0.0}, "v_max"),
])
def test_invalid_per_solve_limits_are_rejected_naming_the_field(rng, limits, field):
    with pytest.raises(ValueError, match=f"^{field}: "):
        RandomShooting(rng=rng).solve(X0, _target(0.0), **limits)


def test_per_solve_limits_override_the_params(rng):
    sol = RandomShooting(rng=rng).solve(X0, _target(0.0), u_min=[-1.0, -1.0, -1.0], u_max=[1.0, 1.0, 1.0])
    assert np.all(np.abs(sol.U) <= 1.0 + 1e-12) and np.abs(sol.U).max() > 0.5
