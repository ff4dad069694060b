"""QP safety filter: equals an independent scipy solution, leaves safe commands alone, warm starts."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize

from chase.models import FixedWingParams
from chase.solvers.params import SafetyFilterParams
from chase.solvers.safety.filter import SafetyFilter

UAV = FixedWingParams(dim=3, v_min=5.0, v_max=20.0, ux=(-5.0, 5.0), uy=(-5.0, 5.0), uz=(-2.0, 2.0),
                      r_min=None, bank_max=None)


def _rows(pos, vel, u_des, obstacles, taus):
    """The linearised separation rows ``a . u >= b``, derived here independently, for scipy."""
    n_uav, dim = pos.shape
    A, b = [], []
    for tau in taus:
        h = 0.5 * tau**2
        for i in range(n_uav):
            for j in range(i + 1, n_uav):
                delta = pos[i] - pos[j] + (vel[i] - vel[j]) * tau + h * (u_des[i] - u_des[j])
                n = delta / np.linalg.norm(delta)
                row = np.zeros(n_uav * dim)
                row[i * dim:(i + 1) * dim], row[j * dim:(j + 1) * dim] = n * h, -n * h
                A.append(row)
                b.append(6.0 - np.linalg.norm(delta) + h * n @ (u_des[i] - u_des[j]))
            for q, w, d in obstacles:
                delta = pos[i] - q + (vel[i] - w) * tau + h * u_des[i]
                n = delta / np.linalg.norm(delta)
                row = np.zeros(n_uav * dim)
                row[i * dim:(i + 1) * dim] = n * h
                A.append(row)
                b.append(d - np.linalg.norm(delta) + h * n @ u_des[i])
    return np.array(A), np.array(b)


def _scipy(pos, vel, u_des, obstacles, taus):
    A, b = _rows(pos, vel, u_des, obstacles, taus)
    cons = [{"type": "ineq", "fun": lambda u: A @ u - b, "jac": lambda u: A}]
    bounds = []
    horizon = taus[-1]
    for v in vel:  # the box is axis-aligned when the UAV flies along x
        assert abs(v[1]) < 1e-12 and v[0] > 0
        # Tangential: the box and the speed band 5-20 m/s held over the look-ahead.
        bounds += [(max(-5.0, (5.0 - v[0]) / horizon), min(5.0, (20.0 - v[0]) / horizon)), (-5.0, 5.0), (-2.0, 2.0)]
    res = minimize(lambda u: 0.5 * np.sum((u - u_des.ravel()) ** 2), u_des.ravel(), jac=lambda u: u - u_des.ravel(),
                   bounds=bounds, constraints=cons, method="SLSQP", options={"ftol": 1e-14, "maxiter": 500})
    assert res.success
    return res.x.reshape(u_des.shape)


def _true_separation(pos, vel, u, q, w, tau):
    return np.linalg.norm(pos + vel * tau + 0.5 * u * tau**2 - (q + w * tau), axis=-1)


def test_head_on_pair_equals_scipy_and_is_truly_safe():
    params = SafetyFilterParams(dt=0.5, steps=4, uav=UAV)
    f = SafetyFilter(2, params=params)
    # Both fly along +x (axis-aligned boxes); the rear one is faster and both want to close in.
    pos = np.array([[0.0, 0.0, 100.0], [16.0, 1.0, 100.0]])
    vel = np.array([[19.0, 0.0, 0.0], [15.0, 0.0, 0.0]])
    u_des = np.array([[2.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    res = f.filter(pos, vel, u_des)
    expected = _scipy(pos, vel, u_des, [], params.dt * np.arange(1, 5))
    assert res.success and res.slack < 1e-8 and res.active >= 1
    assert np.allclose(res.u, expected, atol=1e-4)
    assert res.changed.max() > 0.5
    for tau in params.dt * np.arange(1, 5):
        d = np.linalg.norm(pos[0] + vel[0] * tau + 0.5 * res.u[0] * tau**2
                           - (pos[1] + vel[1] * tau + 0.5 * res.u[1] * tau**2))
        assert d >= 6.0 - 1e-6


def test_uav_and_targets_equal_scipy(rng):
    params = SafetyFilterParams(dt=0.5, steps=3, uav=UAV)
    f = SafetyFilter(1, n_target=2, params=params)
    compared, active = 0, 0
    for _ in range(10):
        pos = np.array([[0.0, 0.0, 50.0]])
        vel = np.array([[16.0, 0.0, 0.0]])
        q = np.array([[25.0, 9.0, 50.0], [30.0, -10.0, 50.0]]) + rng.normal(size=(2, 3)) * [3.0, 2.0, 1.0]
        w = rng.normal(size=(2, 3))
        u_des = rng.uniform(-2.0, 2.0, size=(1, 3))
        res = f.filter(pos, vel, u_des, q, w)
        assert res.success
        if res.slack > 1e-8:  # the box cannot keep 10 m here: no QP solution to compare with
            continue
        expected = _scipy(pos, vel, u_des, [(q[k], w[k], 10.0) for k in range(2)], params.dt * np.arange(1, 4))
        assert np.allclose(res.u, expected, atol=1e-4)
        for k in range(2):
            for tau in params.dt * np.arange(1, 4):
                assert _true_separation(pos[0], vel[0], res.u[0], q[k], w[k], tau) >= 10.0 - 1e-6
        compared += 1
        active += res.active > 0
    assert compared >= 5 and active >= 3


def test_single_halfspace_is_a_projection():
    """One UAV, one obstacle, box inactive: the answer is u_des projected on the half-space."""
    params = SafetyFilterParams(dt=1.0, steps=1, uav=UAV)
    f = SafetyFilter(1, n_other=1, params=params)
    pos, vel = np.zeros((1, 3)), np.array([[10.0, 0.0, 0.0]])
    other, other_vel = np.array([[14.0, 3.0, 0.0]]), np.zeros((1, 3))
    u_des = np.array([[0.0, 0.0, 0.0]])
    res = f.filter(pos, vel, u_des, other_pos=other, other_vel=other_vel)
    delta = pos[0] + vel[0] - other[0]
    n = delta / np.linalg.norm(delta)
    step = (6.0 - np.linalg.norm(delta)) / 0.5
    assert np.allclose(res.u[0], u_des[0] + step * n, atol=1e-7)


def test_target_mask_switches_off_exactly_the_masked_pairs():
    """A masked UAV-target pair is ignored; the same filter with the other target alone agrees."""
    params = SafetyFilterParams(dt=1.0, steps=1, uav=UAV)
    pos, vel, u_des = np.zeros((1, 3)), np.array([[10.0, 0.0, 0.0]]), np.zeros((1, 3))
    targets, still = np.array([[14.0, 3.0, 0.0], [14.0, -3.0, 0.0]]), np.zeros((2, 3))
    both = SafetyFilter(1, n_target=2, params=params).filter(pos, vel, u_des, targets, still)
    masked = SafetyFilter(1, n_target=2, params=params).filter(pos, vel, u_des, targets, still,
                                                               target_mask=[[False, True]])
    alone = SafetyFilter(1, n_target=1, params=params).filter(pos, vel, u_des, targets[1:], still[1:])
    assert np.allclose(masked.u, alone.u, atol=1e-7) and masked.active == alone.active == 1
    assert not np.allclose(both.u, masked.u, atol=1e-3)
    off = SafetyFilter(1, n_target=2, params=params).filter(pos, vel, u_des, targets, still,
                                                            target_mask=[[False, False]])
    assert np.allclose(off.u, u_des, atol=1e-9) and off.active == 0 and off.slack < 1e-9


def test_a_uav_at_minimum_speed_is_not_told_to_brake():
    """At v_min the plant cannot slow down: the filter turns away instead (the band in its box)."""
    params = SafetyFilterParams(dt=0.5, steps=4, uav=UAV)
    f = SafetyFilter(1, n_target=1, params=params)
    res = f.filter([[0.0, 0.0, 50.0]], [[5.0, 0.0, 0.0]], [[0.0, 0.0, 0.0]], [[14.0, 0.5, 50.0]], [[0.0, 0.0, 0.0]])
    assert res.success and res.active >= 1
    assert res.u[0, 0] >= -1e-7 and abs(res.u[0, 1]) + abs(res.u[0, 2]) > 1.0


def test_safe_commands_unchanged_and_box_projection():
    params = SafetyFilterParams(dt=0.2, uav=UAV)
    f = SafetyFilter(3, n_target=1, params=params)
    pos = np.array([[0.0, 0.0, 100.0], [100.0, 0.0, 100.0], [0.0, 100.0, 120.0]])
    vel = np.array([[15.0, 0.0, 0.0], [0.0, 15.0, 0.0], [-10.0, -10.0, 0.0]])
    u_des = np.array([[1.0, -2.0, 0.3], [0.5, 0.5, -1.0], [-3.0, 2.0, 1.5]])
    target = np.array([[50.0, 50.0, 0.0]])
    res = f.filter(pos, vel, u_des, target, np.zeros((1, 3)))
    assert res.success and res.active == 0
    assert np.allclose(res.u, u_des, atol=1e-9)
    # Outside the box: the closest command in the box (axis-aligned for the first UAV).
    res = f.filter(pos, vel, u_des * [6.0, 1.0, 10.0], target, np.zeros((1, 3)))
    assert np.allclose(res.u[0], [5.0, -2.0, 2.0], atol=1e-7)
    assert res.iterations == 0  # the box projection keeps every separation: no QP needed


def test_warm_start_across_updates():
    params = SafetyFilterParams(dt=0.5, steps=3, uav=UAV)
    warm = SafetyFilter(1, n_target=1, params=params)
    pos, vel = np.array([[0.0, 0.0, 50.0]]), np.array([[16.0, 0.0, 0.0]])
    q, w = np.array([[22.0, 1.0, 50.0]]), np.array([[-1.0, 0.0, 0.0]])
    u_des = np.array([[1.0, 0.0, 0.0]])
    warm.filter(pos, vel, u_des, q, w)
    iters_warm, iters_cold = 0, 0
    for k in range(1, 6):
        q_k = q + [0.2 * k, 0.1 * k, 0.0]
        a = warm.filter(pos, vel, u_des, q_k, w)
        cold = SafetyFilter(1, n_target=1, params=params).filter(pos, vel, u_des, q_k, w)
        assert a.success and cold.success
        assert np.allclose(a.u, cold.u, atol=1e-6)
        iters_warm, iters_cold = iters_warm + a.iterations, iters_cold + cold.iterations
    assert iters_warm <= iters_cold


def test_unrecoverable_separation_uses_slack():
    params = SafetyFilterParams(dt=0.2, steps=1, uav=UAV)
    f = SafetyFilter(1, n_target=1, params=params)
    res = f.filter([[0.0, 0.0, 0.0]], [[15.0, 0.0, 0.0]], [[0.0, 0.0, 0.0]], [[5.0, 0.0, 0.0]], [[0.0, 0.0, 0.0]])
    assert res.slack > 0 and np.all(np.isfinite(res.u))
    assert res.u[0, 0] == pytest.approx(-5.0, abs=1e-6)  # brakes as hard as the box allows


def test_solver_failure_falls_back_to_the_clipped_command():
    f = SafetyFilter(1, n_target=1, params=SafetyFilterParams(dt=0.5, steps=3, uav=UAV, max_iter=1))
    heading = np.array([0.6, 0.8, 0.0])
    res = f.filter([[0.0, 0.0, 50.0]], [15.0 * heading], [[9.0, 0.0, 3.0]], [[20.0, 20.0, 50.0]], [[0.0, 0.0, 0.0]])
    assert not res.success
    a_t, a_n = 9.0 * 0.6, -9.0 * 0.8
    # Tangential: the box, narrowed so that 1.5 s at a_t keep the speed (15 m/s) below v_max = 20 m/s.
    expected = np.clip(a_t, -5, 5 / 1.5) * heading[:2] + np.clip(a_n, -5, 5) * np.array([-0.8, 0.6])
    assert np.allclose(res.u[0], [*expected, 2.0])


@pytest.mark.parametrize("kwargs, match", [(dict(d_min_uav=-6.0), "d_min_uav"), (dict(steps=0), "steps"),
                                           (dict(dt=0.0), "dt")])
def test_bad_params_rejected(kwargs, match):
    with pytest.raises(ValueError, match=match):
        SafetyFilterParams(**kwargs)


def test_bad_shapes_rejected():
    f = SafetyFilter(2, params=SafetyFilterParams(uav=UAV))
    with pytest.raises(ValueError, match="uav_pos"):
        f.filter(np.zeros((3, 3)), np.ones((2, 3)), np.zeros((2, 3)))
