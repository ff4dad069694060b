"""NMPC of chapter 7: optimality against an independent KKT solve, backends agreeing,
warm-started receding horizon, adaptive weights, validation and failure paths."""
from __future__ import annotations

import numpy as np
import pytest

from chase.models.discretise import zoh_matrices
from chase.ocp.horizon.adaptive_weights import adapt_weights
from chase.ocp.horizon.nmpc import NMPC, NMPCParams, solve_nmpc
from chase.ocp.horizon.tracking import TrackingWeights, constant_velocity
from chase.ocp.nlp.backend import Backend
from tests.support.canonical_problem import X0, circle_target


def kkt_solution(x0: np.ndarray, R: np.ndarray, p: NMPCParams) -> tuple[np.ndarray, np.ndarray]:
    """The equality-constrained QP of eq. (7.10) solved from its KKT system with numpy.

    Decision ``z = [x_0..x_N, u_0..u_{N-1}]``; cost ``z' H z / 2 + c' z``;
    constraints ``x_0 = x0``, ``x_{k+1} = F x_k + G u_k`` from the ZOH matrices.
    """
    N, dt, nx, nu = p.N, p.dt, 6, 3
    F, G = zoh_matrices(3, dt)
    nz = (N + 1) * nx + N * nu
    H, c = np.zeros((nz, nz)), np.zeros(nz)
    xi = lambda k: slice(k * nx, k * nx + 3)  # noqa: E731 - position block of x_k
    ui = lambda k: slice((N + 1) * nx + k * nu, (N + 1) * nx + (k + 1) * nu)  # noqa: E731
    for k in range(N + 1):
        w = p.w_final if k == N else p.w_pos * dt
        H[xi(k), xi(k)] += 2 * w * np.eye(3)
        c[xi(k)] += -2 * w * R[k]
    for k in range(N):
        H[ui(k), ui(k)] += 2 * p.w_u * dt * np.eye(3)
    A, b = np.zeros(((N + 1) * nx, nz)), np.zeros((N + 1) * nx)
    A[:nx, :nx], b[:nx] = np.eye(nx), x0
    for k in range(N):
        rows = slice((k + 1) * nx, (k + 2) * nx)
        A[rows, (k + 1) * nx:(k + 2) * nx] = np.eye(nx)
        A[rows, k * nx:(k + 1) * nx] = -F
        A[rows, ui(k)] = -G
    kkt = np.block([[H, A.T], [A, np.zeros((A.shape[0], A.shape[0]))]])
    z = np.linalg.solve(kkt, np.r_[-c, b])[:nz]
    return z[:(N + 1) * nx].reshape(N + 1, nx), z[(N + 1) * nx:].reshape(N, nu)


def test_unconstrained_solution_matches_kkt(rng):
    p = NMPCParams(N=12, dt=0.2, u_min=(-1e4,) * 3, u_max=(1e4,) * 3, v_max=1e5, w_pos=2.0, w_u=0.3,
                   w_final=5.0)
    x0 = np.r_[rng.normal(0, 50, 3), rng.normal(0, 5, 3)]
    R = rng.normal(0, 30, (p.N + 1, 3))
    sol = NMPC(p).solve(x0, R)
    X, U = kkt_solution(x0, R, p)
    assert sol.success
    np.testing.assert_allclose(sol.U, U, atol=1e-6)
    np.testing.assert_allclose(sol.X, X, atol=1e-6)
    np.testing.assert_allclose(sol.u, U[0], atol=1e-6)
    assert sol.U.shape == (12, 3) and sol.X.shape == (13, 6)


BACKENDS = [Backend("fatrop"), Backend("sqpmethod", "qrqp"), Backend("sqpmethod", "hpipm"),
            Backend("sqpmethod", "osqp")]


@pytest.fixture(scope="module")
def canonical_ipopt():
    return NMPC(NMPCParams()).solve(X0, circle_target(0.0))


def test_canonical_problem_has_active_bounds(canonical_ipopt):
    sol = canonical_ipopt
    assert sol.success
    assert np.isclose(np.abs(sol.U).max(), 5.0, atol=1e-5)  # input box active
    speed = np.linalg.norm(sol.X[1:, 3:], axis=1)
    assert speed.max() <= 20.0 + 1e-6 and np.isclose(speed.max(), 20.0, atol=1e-5)  # speed limit active
    F, G = zoh_matrices(3, 0.1)
    for k in range(20):  # the plan obeys the ZOH dynamics
        np.testing.assert_allclose(sol.X[k + 1], F @ sol.X[k] + G @ sol.U[k], atol=1e-8)
    np.testing.assert_allclose(sol.X[0], X0, atol=1e-8)


@pytest.mark.parametrize("backend", BACKENDS, ids=lambda b: f"{b.name}-{b.qpsol}")
def test_backends_agree_on_first_control(backend, canonical_ipopt):
    sol = NMPC(NMPCParams(backend=backend)).solve(X0, circle_target(0.0))
    assert sol.success, sol.status
    np.testing.assert_allclose(sol.u, canonical_ipopt.u, atol=1e-5)
    np.testing.assert_allclose(sol.cost, canonical_ipopt.cost, rtol=1e-6)
    assert sol.extra["backend"] == backend.name


def test_warm_started_receding_horizon_needs_fewer_iterations():
    """30 steps of the canonical problem, plant = exact ZOH, driven by the warm-started NMPC;
    at every step a cold-started twin solves the same problem."""
    warm_mpc, cold_mpc = NMPC(NMPCParams()), NMPC(NMPCParams())
    F, G = zoh_matrices(3, 0.1)
    x, warm, cold = X0.copy(), [], []
    for i in range(30):
        target = circle_target(0.1 * i)
        cold_mpc.reset()
        warm.append(warm_mpc.solve(x, target))
        cold.append(cold_mpc.solve(x, target))
        x = F @ x + G @ warm[-1].u
    assert all(s.success for s in warm + cold)
    assert sum(s.iterations for s in warm) < sum(s.iterations for s in cold)
    for w, c in zip(warm, cold):  # same problem, same answer
        # interior-point iterates stop ~1e-5 inside active bounds, differently from each start
        np.testing.assert_allclose(w.u, c.u, atol=1e-4)
        np.testing.assert_allclose(w.cost, c.cost, rtol=1e-6)
    d0 = np.linalg.norm(X0[:3] - circle_target(0.0)[0])
    assert np.linalg.norm(x[:3] - circle_target(3.0)[0]) < d0 - 30.0  # closing in on the target
    assert np.linalg.norm(x[3:]) <= 20.0 + 1e-6


@pytest.mark.parametrize("backend, u_tol", [(Backend("fatrop"), 5e-3), (Backend("sqpmethod", "qrqp"), 1e-5),
                                            (Backend("sqpmethod", "hpipm"), 1e-5)],
                         ids=["fatrop", "sqpmethod-qrqp", "sqpmethod-hpipm"])
def test_other_backends_warm_start_in_receding_horizon(backend, u_tol):
    """Each backend's warm-started loop needs fewer iterations than its cold twin and tracks
    IPOPT's control; fatrop's looser agreement is its tolerance on the scaled objective."""
    warm_mpc, cold_mpc, ref = NMPC(NMPCParams(backend=backend)), NMPC(NMPCParams(backend=backend)), NMPC()
    F, G = zoh_matrices(3, 0.1)
    x, n_warm, n_cold = X0.copy(), 0, 0
    for i in range(30):
        target = circle_target(0.1 * i)
        cold_mpc.reset()
        w, c, r = warm_mpc.solve(x, target), cold_mpc.solve(x, target), ref.solve(x, target)
        assert w.success, (i, w.status)
        np.testing.assert_allclose(w.u, r.u, atol=u_tol)
        n_warm, n_cold = n_warm + w.iterations, n_cold + c.iterations
        x = F @ x + G @ r.u
    assert n_warm < n_cold


def test_soft_terminal_constraint_is_exact_when_reachable():
    """With a reachable terminal point and an exact L1 penalty the terminal error vanishes."""
    p = NMPCParams(N=10, dt=0.2, w_pos=0.0, w_u=1.0, w_final=0.01)
    R = constant_velocity(X0[:3] + [5.0, -3.0, 2.0], X0[3:], p.N, p.dt)
    hard = NMPC(NMPCParams(**{**_fields(p), "soft_terminal": True})).solve(X0, R)
    plain = NMPC(p).solve(X0, R)
    assert hard.success and plain.success
    assert np.linalg.norm(hard.X[-1, :3] - R[-1]) < 1e-6
    assert np.linalg.norm(plain.X[-1, :3] - R[-1]) > 1.0  # the terminal cost alone leaves an error
    assert np.all(hard.extra["terminal_slack"] < 1e-6)


def _fields(p: NMPCParams) -> dict:
    return {k: getattr(p, k) for k in ("N", "dt", "u_min", "u_max", "v_max", "w_pos", "w_u", "w_final")}


def test_weights_and_bounds_per_solve():
    mpc = NMPC(NMPCParams())
    base = mpc.solve(X0, circle_target(0.0))
    mpc.reset()
    same = mpc.solve(X0, circle_target(0.0), TrackingWeights(1.0, 0.1, 10.0))
    assert base.allclose(same, atol=1e-6)
    mpc.reset()
    tight = mpc.solve(X0, circle_target(0.0), u_max=(2.0, 2.0, 2.0), v_max=12.0)
    assert tight.success
    assert tight.U.max() <= 2.0 + 1e-6
    assert np.linalg.norm(tight.X[1:, 3:], axis=1).max() <= 12.0 + 1e-6
    cheap = NMPC(NMPCParams()).solve(X0, circle_target(0.0), [1.0, 100.0, 10.0])
    assert np.sum(cheap.U**2) < np.sum(base.U**2)  # a dearer control effort is used less


def test_one_shot_function_matches_class():
    pos, vel = circle_target(0.0)
    one = solve_nmpc(X0, pos, vel, NMPCParams())
    two = NMPC(NMPCParams()).solve(X0, constant_velocity(pos, vel, 20, 0.1))
    assert one.allclose(two, atol=1e-9)


def test_constant_velocity_prediction():
    R = constant_velocity([1.0, 2.0, 3.0], [0.5, -1.0, 0.0], 4, 0.5)
    np.testing.assert_allclose(R[0], [1.0, 2.0, 3.0])
    np.testing.assert_allclose(R[4], [2.0, 0.0, 3.0])
    assert R.shape == (5, 3)


def test_adaptive_weights():
    base = TrackingWeights(1.0, 0.1, 10.0)
    near, mid, far = (adapt_weights(e, base, e_ref=20.0, gain=1.0) for e in (0.0, 20.0, 1e9))
    assert near == base
    assert np.isclose(mid.w_pos, 1.5) and np.isclose(mid.w_u, 0.1 / 1.5) and np.isclose(mid.w_final, 15.0)
    assert near.w_pos < mid.w_pos < far.w_pos <= 2.0 and far.w_u >= 0.05
    assert adapt_weights(50.0, base, gain=0.0) == base
    sol = NMPC(NMPCParams()).solve(X0, circle_target(0.0), far)
    assert sol.success


@pytest.mark.parametrize("kwargs, match", [
    ({"N": 0}, "N"),
    ({"N": 2.5}, "N"),
    ({"dt": 0.0}, "dt"),
    ({"dt": -0.1}, "dt"),
    ({"w_pos": -1.0}, "w_pos"),
    ({"w_u": -0.1}, "w_u"),
    ({"w_final": -10.0}, "w_final"),
    ({"u_min": (-5.0, 6.0, -5.0)}, r"u_min\[1\]"),
    ({"u_min": (-5.0, -5.0)}, "u_min"),
    ({"v_max": 0.0}, "v_max"),
    ({"terminal_penalty": 0.0}, "terminal_penalty"),
    ({"soft_terminal": "yes"}, "soft_terminal"),
    ({"backend": "snopt"}, "backend.name"),
    ({"codegen": 1}, "codegen"),
    ({"backend": "fatrop", "codegen": True}, "codegen"),
    ({"backend": "osqp", "codegen": True}, "codegen"),
])
def test_bad_parameters_rejected(kwargs, match):
    with pytest.raises(ValueError, match=match) as err:
        NMPCParams(**kwargs)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("call, match", [
    (lambda m: m.solve(X0[:5], circle_target(0.0)), "x0"),
    (lambda m: m.solve(X0, np.zeros((20, 3))), "target"),
    (lambda m: m.solve(X0, circle_target(0.0), [1.0, -1.0, 1.0]), "w_u"),
    (lambda m: m.solve(X0, circle_target(0.0), u_min=(1.0, 1.0, 1.0), u_max=(0.0, 0.0, 0.0)), "u_min"),
])
def test_bad_solve_arguments_rejected(call, match):
    with pytest.raises(ValueError, match=match):
        call(NMPC(NMPCParams(N=5)))


@pytest.mark.parametrize("backend", [Backend(max_iter=1), Backend(max_cpu_time=1e-9),
                                     Backend("fatrop", max_iter=1), Backend("sqpmethod", max_iter=1)],
                         ids=["ipopt-iter", "ipopt-time", "fatrop-iter", "sqp-iter"])
def test_solver_failure_returns_unsuccessful_solution(backend):
    mpc = NMPC(NMPCParams(backend=backend))
    sol = mpc.solve(X0, circle_target(0.0))
    assert not sol.success
    assert sol.U.shape == (20, 3) and sol.X.shape == (21, 6) and np.all(np.isfinite(sol.U))
    assert sol.iterations <= 2  # fatrop counts its first step at the initial point
    again = mpc.solve(X0, circle_target(0.0))  # after a failure the next solve starts cold
    assert not again.success and np.all(np.isfinite(again.u))


def test_codegen_receding_horizon_matches_uncompiled(monkeypatch, tmp_path):
    """The NMPC evaluated from compiled C gives the same warm-started plans (cache in a tmp folder)."""
    monkeypatch.setenv("CHASE_CACHE_DIR", str(tmp_path))
    plain, compiled = NMPC(NMPCParams(N=8)), NMPC(NMPCParams(N=8, codegen=True))
    assert len(list(tmp_path.glob("*.so"))) == 1
    F, G = zoh_matrices(3, 0.1)
    x = X0.copy()
    for k in range(4):
        a, b = plain.solve(x, circle_target(0.1 * k)), compiled.solve(x, circle_target(0.1 * k))
        assert a.success and b.success
        np.testing.assert_allclose(b.U, a.U, atol=1e-8)
        x = F @ x + G @ a.u
