"""Gradient optimal control (thesis 7.3.2, Algorithm 6) on the NMPC's constrained problem (7.8e, 7.10 and the
speed limit): IPOPT's first-order optimum where the box and the speed limit are active, an exactly met speed
limit, the stopping measures it reports, projection, warm starts, open-loop replay, validation and failures."""
from __future__ import annotations

import numpy as np
import pytest

from chase.models.discretise import zoh_matrices
from chase.ocp.horizon.nmpc import NMPC, NMPCParams
from chase.ocp.nlp.backend import solver_options
from chase.solvers.gradient_oc import GradientOC
from chase.solvers.nmpc_osqp import make_nmpc
from chase.solvers.params import GradientOCParams
from tests.support.canonical_problem import X0, circle_target

U_TOL = 1e-3  # m/s^2: first control against IPOPT's (both stop at first-order points of the same problem)
SPEED_TOL = 1e-6  # m/s: the plan's speed above v_max
ACTIVE_TOL = 1e-6  # m/s, m/s^2: a limit within this of its bound at IPOPT's optimum is active


@pytest.fixture(scope="module")
def ipopt_canonical():
    return NMPC(NMPCParams()).solve(X0, circle_target(0.0))


def speed_excess(sol, v_max: float = 20.0) -> float:
    """Largest planned speed above ``v_max`` (m/s, 0 when within), from the returned state plan."""
    return float(max(0.0, np.linalg.norm(sol.X[1:, 3:], axis=1).max() - v_max))


def test_reaches_ipopt_on_canonical_problem(ipopt_canonical):
    p = GradientOCParams()
    sol = GradientOC(p).solve(X0, circle_target(0.0))
    assert sol.success and sol.status == "converged", sol.status
    assert sol.extra["projected_gradient"] <= p.pg_tol and sol.extra["violation"] <= p.feas_tol
    np.testing.assert_allclose(sol.u, ipopt_canonical.u, atol=U_TOL)
    np.testing.assert_allclose(sol.U, ipopt_canonical.U, atol=U_TOL)
    assert sol.cost == pytest.approx(ipopt_canonical.cost, rel=1e-6)
    assert speed_excess(sol) <= SPEED_TOL and sol.extra["max_speed_excess"] == pytest.approx(speed_excess(sol))
    assert np.all(sol.U >= -5.0) and np.all(sol.U <= 5.0)
    assert sol.iterations > 1 and sol.solve_time > 0 and sol.extra["backend"] == "gradient"
    F, G = zoh_matrices(3, 0.1)
    for k in range(20):  # the single-shooting plan is the ZOH rollout
        np.testing.assert_allclose(sol.X[k + 1], F @ sol.X[k] + G @ sol.U[k], atol=1e-9)


def constrained_states(n: int, seed: int = 7310) -> list[tuple[np.ndarray, np.ndarray]]:
    """``n`` UAV states ``x0 (6,)`` and target trajectories ``(N + 1, 3)`` of the canonical problem.

    The UAV flies at 15-19.5 m/s of its 20 m/s limit toward a target 80-200 m away within 1 rad of its
    heading, running away at up to 6 m/s: the optimal plan accelerates at the box until the speed
    limit stops it, turning with what is left.
    """
    rng = np.random.default_rng(seed)
    states = []
    for _ in range(n):
        heading, climb = rng.uniform(-np.pi, np.pi), rng.uniform(-0.3, 0.3)
        direction = np.array([np.cos(heading) * np.cos(climb), np.sin(heading) * np.cos(climb), np.sin(climb)])
        x0 = np.r_[rng.normal(0.0, 50.0, 3), rng.uniform(15.0, 19.5) * direction]
        bearing = heading + rng.uniform(-1.0, 1.0)
        away = np.array([np.cos(bearing), np.sin(bearing), rng.uniform(-0.2, 0.2)])
        target_pos = x0[:3] + rng.uniform(80.0, 200.0) * away
        target_vel = rng.uniform(0.0, 6.0) * away / np.linalg.norm(away)
        states.append((x0, target_pos + np.outer(np.arange(21) * 0.1, target_vel)))
    return states


def test_first_control_matches_ipopt_where_the_box_and_the_speed_limit_are_active():
    """20 seeded states; IPOPT (the NMPC, cold) is the reference on the same constrained problem."""
    nmpc, gradient = NMPC(NMPCParams()), GradientOC(GradientOCParams())
    for i, (x0, R) in enumerate(constrained_states(20)):
        nmpc.reset()
        gradient.reset()  # cold, as the reference: each state is a problem of its own
        ref, sol = nmpc.solve(x0, R), gradient.solve(x0, R)
        assert ref.success, (i, ref.status)
        speeds = np.linalg.norm(ref.X[1:, 3:], axis=1)
        # Both limits active at the optimum: a stage at the speed limit and a control at the box.
        assert speeds.max() >= 20.0 - ACTIVE_TOL, (i, speeds.max())
        assert np.abs(ref.U).max() >= 5.0 - ACTIVE_TOL, (i, np.abs(ref.U).max())
        assert sol.extra["multipliers"].max() > 0.0, i  # the method sees the speed limit bind
        assert sol.success and sol.status == "converged", (i, sol.status, sol.iterations)
        assert np.abs(sol.u - ref.u).max() <= U_TOL, (i, sol.u, ref.u)
        assert speed_excess(sol) <= SPEED_TOL, (i, speed_excess(sol))
        assert np.all(sol.U >= -5.0) and np.all(sol.U <= 5.0)


def test_unconstrained_matches_nmpc(rng):
    big = dict(N=10, dt=0.2, u_min=(-1e4,) * 3, u_max=(1e4,) * 3, v_max=1e5, w_pos=1.0, w_u=0.5, w_final=3.0)
    x0 = np.r_[rng.normal(0, 30, 3), rng.normal(0, 3, 3)]
    R = rng.normal(0, 20, (11, 3))
    ref = NMPC(NMPCParams(**big)).solve(x0, R)
    sol = GradientOC(GradientOCParams(**big, pg_tol=1e-9)).solve(x0, R)
    assert sol.success and ref.success
    assert not np.any(sol.extra["multipliers"])  # the far speed limit never binds
    np.testing.assert_allclose(sol.cost, ref.cost, rtol=1e-9)
    np.testing.assert_allclose(sol.U, ref.U, atol=1e-5)


def test_descent_is_monotone_and_projected():
    """Without an active speed limit the merit is the cost (7.10), and every Armijo step lowers it.

    The box is wide enough (20 m/s^2) that the optimum is not one projection away.
    """
    costs = []
    for n in (1, 2, 5, 20, 100):
        oc = GradientOC(GradientOCParams(max_iter=n, u_min=(-20.0, -20.0, -20.0), u_max=(20.0, 20.0, 20.0),
                                         v_max=1e3))
        s = oc.solve(X0, circle_target(0.0))
        costs.append(s.cost)
        assert np.all(s.U >= -20.0) and np.all(s.U <= 20.0)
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
        np.testing.assert_allclose(a.u, b.u, atol=U_TOL)  # the same optimum from either start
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
    assert sol.extra["projected_gradient"] > GradientOCParams().pg_tol  # what was reached is reported
    assert np.all(np.isfinite(sol.U)) and sol.U.shape == (20, 3) and sol.X.shape == (21, 6)


def test_infeasible_speed_limit_is_reported_not_hidden():
    """At 30 m/s against a 20 m/s limit no box control brakes in time: the plan cannot be feasible."""
    x0 = np.r_[0.0, 0.0, 0.0, 30.0, 0.0, 0.0]
    sol = GradientOC(GradientOCParams(max_iter=300)).solve(x0, circle_target(0.0))
    assert not sol.success and sol.extra["violation"] > 1.0
    assert np.all(sol.U >= -5.0) and np.all(sol.U <= 5.0)


def test_nmpc_backend_gradient_is_this_method_on_the_same_problem():
    problem = dict(N=12, dt=0.2, u_min=(-3.0, -2.0, -1.0), u_max=(3.0, 4.0, 1.0), v_max=16.0, w_pos=2.0, w_u=0.3,
                   w_final=5.0)
    built = make_nmpc(NMPCParams(**problem, backend="gradient"))
    assert isinstance(built, GradientOC) and built.params == GradientOCParams(**problem)
    with pytest.raises(ValueError, match="^soft_terminal: not available with backend 'gradient'"):
        NMPCParams(backend="gradient", soft_terminal=True)
    with pytest.raises(ValueError, match="^backend.name: 'gradient' is the NMPC's gradient method"):
        solver_options("gradient")


@pytest.mark.parametrize("kwargs, match", [
    ({"N": 0}, "N"),
    ({"dt": 0.0}, "dt"),
    ({"dt": -1.0}, "dt"),
    ({"w_pos": -1.0}, "w_pos"),
    ({"w_u": -1.0}, "w_u"),
    ({"w_final": -1.0}, "w_final"),
    ({"u_max": (5.0, -6.0, 5.0)}, r"u_min\[1\]"),
    ({"max_iter": 0}, "max_iter"),
    ({"pg_tol": -1e-9}, "pg_tol"),
    ({"feas_tol": 0.0}, "feas_tol"),
    ({"penalty": 0.0}, "penalty"),
    ({"penalty": 1e7}, "penalty"),
    ({"penalty_growth": 1.0}, "penalty_growth"),
    ({"penalty_max": -1.0}, "penalty_max"),
    ({"max_outer": 0}, "max_outer"),
    ({"armijo_c": 0.0}, "armijo_c"),
    ({"armijo_c": 1.0}, "armijo_c"),
    ({"armijo_beta": 1.5}, "armijo_beta"),
    ({"step_max": 0.0}, "step_max"),
])
def test_bad_parameters_rejected(kwargs, match):
    with pytest.raises(ValueError, match=rf"^{match}") as err:
        GradientOCParams(**kwargs)
    assert "\n" not in str(err.value)
