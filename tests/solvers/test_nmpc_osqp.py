"""The sequential-QP NMPC on the osqp package against the IPOPT NMPC (an independent solver of
the same NLP): canonical closed loop, the speed-limit linearisation and its re-solve, options,
dispatch and failure paths."""
from __future__ import annotations

import numpy as np
import pytest

from chase.models.discretise import zoh_matrices
from chase.ocp.horizon.nmpc import NMPC, NMPCParams
from chase.ocp.nlp.backend import Backend, solver_options
from chase.solvers.nmpc_osqp import OSQPNMPC, make_nmpc
from tests.support.canonical_problem import X0, circle_target

F, G = zoh_matrices(3, 0.1)


def osqp_params(**kwargs) -> NMPCParams:
    return NMPCParams(backend="osqp", **kwargs)


def test_cold_canonical_solve_matches_ipopt():
    ref = NMPC(NMPCParams()).solve(X0, circle_target(0.0))
    sol = OSQPNMPC(osqp_params()).solve(X0, circle_target(0.0))
    assert sol.success, sol.status
    np.testing.assert_allclose(sol.U, ref.U, atol=1e-5)
    np.testing.assert_allclose(sol.X, ref.X, atol=1e-5)
    np.testing.assert_allclose(sol.cost, ref.cost, rtol=1e-6)
    assert np.linalg.norm(sol.X[1:, 3:], axis=1).max() <= 20.0 + 1e-8  # the exact limit, not the cut's
    assert sol.extra["polished"] == sol.iterations  # every QP solved exactly on its active set
    for k in range(20):
        np.testing.assert_allclose(sol.X[k + 1], F @ sol.X[k] + G @ sol.U[k], atol=1e-9)


def test_closed_loop_tracks_ipopt_at_every_step():
    """60 canonical steps (the speed limit active for the first 40), plant driven by IPOPT's control."""
    ref, mpc = NMPC(NMPCParams()), make_nmpc(osqp_params())
    x, qps = X0.copy(), []
    for i in range(60):
        target = circle_target(0.1 * i)
        r, s = ref.solve(x, target), mpc.solve(x, target)
        assert s.success, (i, s.status)
        np.testing.assert_allclose(s.u, r.u, atol=1e-5)
        np.testing.assert_allclose(s.cost, r.cost, rtol=1e-6)
        qps.append(s.iterations)
        x = F @ x + G @ r.u
    assert max(qps[45:]) == 1  # speed limit inactive: one QP per step


def test_violated_linearisation_triggers_a_second_qp():
    """A cold start cuts along no direction yet: the first QP's plan breaks |v| <= v_max, so the
    limit is linearised about that plan and solved again; one QP alone stays infeasible."""
    one = OSQPNMPC(NMPCParams(backend=Backend("osqp", max_iter=1))).solve(X0, circle_target(0.0))
    assert not one.success and one.extra["speed_violation"] > 1.0
    assert one.status == "speed_limit_linearisation_not_converged"
    full = OSQPNMPC(osqp_params()).solve(X0, circle_target(0.0))
    assert full.success and full.iterations >= 2 and full.extra["speed_violation"] <= 1e-8


def test_no_second_qp_when_the_limit_is_far():
    mpc = OSQPNMPC(osqp_params(v_max=1e4))
    ref = NMPC(NMPCParams(v_max=1e4)).solve(X0, circle_target(0.0))
    sol = mpc.solve(X0, circle_target(0.0))
    assert sol.success and sol.iterations == 1
    np.testing.assert_allclose(sol.u, ref.u, atol=1e-6)


def test_soft_terminal_matches_ipopt():
    kwargs = {"soft_terminal": True, "terminal_penalty": 5.0, "N": 10}
    ref, mpc = NMPC(NMPCParams(**kwargs)), make_nmpc(osqp_params(**kwargs))
    x = X0.copy()
    for i in range(10):
        r, s = ref.solve(x, circle_target(0.1 * i)), mpc.solve(x, circle_target(0.1 * i))
        assert s.success, (i, s.status)
        np.testing.assert_allclose(s.u, r.u, atol=1e-5)
        np.testing.assert_allclose(s.extra["terminal_slack"], r.extra["terminal_slack"], atol=1e-5)
        x = F @ x + G @ r.u


def test_weights_and_bounds_per_solve_match_ipopt():
    ref, mpc = NMPC(NMPCParams()), OSQPNMPC(osqp_params())
    for call in ({"weights": (2.0, 0.5, 3.0)}, {"u_min": (-2.0, -3.0, -1.0), "u_max": (1.0, 4.0, 0.5)},
                 {"v_max": 12.0}, {}):
        r, s = ref.solve(X0, circle_target(0.0), **call), mpc.solve(X0, circle_target(0.0), **call)
        assert s.success, (call, s.status)
        np.testing.assert_allclose(s.U, r.U, atol=1e-5, err_msg=str(call))


def test_dispatch_and_rejection_elsewhere():
    assert isinstance(make_nmpc(osqp_params()), OSQPNMPC)
    assert isinstance(make_nmpc(NMPCParams()), NMPC)
    with pytest.raises(ValueError, match="backend.name"):
        NMPC(osqp_params())
    with pytest.raises(ValueError, match="backend.name"):
        solver_options("osqp")
    with pytest.raises(ValueError, match="backend.name"):
        OSQPNMPC(NMPCParams())


def test_infeasible_start_returns_failure_then_recovers():
    mpc = OSQPNMPC(osqp_params())
    too_fast = np.r_[X0[:3], 30.0, 0.0, 0.0]  # 30 m/s with |u_i| <= 5: no plan reaches 20 m/s in 0.1 s
    sol = mpc.solve(too_fast, circle_target(0.0))
    assert not sol.success
    assert sol.U.shape == (20, 3) and sol.X.shape == (21, 6) and np.all(np.isfinite(sol.U))
    again = mpc.solve(X0, circle_target(0.0))
    assert again.success


def test_bad_arguments_rejected():
    mpc = OSQPNMPC(osqp_params(N=5))
    with pytest.raises(ValueError, match="x0"):
        mpc.solve(np.zeros(5), circle_target(0.0))
    with pytest.raises(ValueError, match="u_min"):
        mpc.solve(X0, circle_target(0.0), u_min=(1.0, 1.0, 1.0), u_max=(0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="v_max"):
        mpc.solve(X0, circle_target(0.0), v_max=0.0)
