"""Projectile: TPN geometry, limits, engagements, and the dynamics inside an Opti problem."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from chase.models.params import ProjectileParams
from chase.models.projectile import (
    EngagementResult,
    engagement_geometry,
    launch,
    pn_guidance,
    projectile_dynamics,
    projectile_step,
    simulate_engagement,
)

PARAMS = ProjectileParams()
PURE_PN = ProjectileParams(k_pr=0.0)
TARGET_SPEED_MAX = 7.0  # m/s
WEAVE_ACCEL = 2.0  # m/s^2, lateral


def _unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.standard_normal(3)
    return v / np.linalg.norm(v)


def _guidance(params: ProjectileParams, x_p, x_t) -> np.ndarray:
    return np.asarray(pn_guidance(params)(x_p, x_t)).ravel()


def _random_target(rng: np.random.Generator, p0: np.ndarray):
    """Constant velocity or a sinusoidal weave of lateral amplitude 2 m/s^2, speed <= 7 m/s."""
    heading = _unit(rng)
    if rng.random() < 0.5:
        v = rng.uniform(0.0, TARGET_SPEED_MAX) * heading
        return lambda t: np.concatenate([p0 + v * t, v])
    omega = rng.uniform(0.5, 1.5)  # rad/s
    amp_v = WEAVE_ACCEL / omega  # m/s, lateral velocity amplitude
    base = min(rng.uniform(0.0, TARGET_SPEED_MAX), np.sqrt(TARGET_SPEED_MAX**2 - amp_v**2)) * heading
    side = np.cross(heading, _unit(rng))
    side /= np.linalg.norm(side)
    phase = rng.uniform(0.0, 2 * np.pi)

    def weave(t: float) -> np.ndarray:
        lateral = amp_v / omega * (np.sin(omega * t + phase) - np.sin(phase))
        return np.concatenate([p0 + base * t + lateral * side, base + amp_v * np.cos(omega * t + phase) * side])

    return weave


def test_intercepts_slow_targets_from_random_launches(rng):
    """>= 95 % of 200 launches at 20-50 m against <= 7 m/s targets come within 2 m, within all limits."""
    hits, speeds, accels, target_speeds = [], [], [], []
    for _ in range(200):
        los = _unit(rng)
        p_q0 = rng.uniform(20.0, 50.0) * los
        uav_dir = _unit(rng)
        uav_dir *= np.sign(uav_dir @ los) or 1.0  # the UAV tracks the target: it flies toward it
        target = _random_target(rng, p_q0)
        x_p0 = launch(np.zeros(3), rng.uniform(10.0, 15.0) * uav_dir, p_q0, PARAMS, target(0.0)[3:])
        result = simulate_engagement(x_p0, target, PARAMS, dt=0.04, t_max=20.0)
        hits.append(result.success)
        assert result.success == (result.miss_distance <= PARAMS.capture_radius)
        speeds.append(np.linalg.norm(result.x_p[:, 3:], axis=1).max())
        accels.append(np.linalg.norm(result.a, axis=1).max())
        target_speeds.append(np.linalg.norm(result.x_target[:, 3:], axis=1).max())
    assert max(target_speeds) <= TARGET_SPEED_MAX + 1e-9
    assert np.mean(hits) >= 0.95
    assert max(speeds) <= PARAMS.v_pmax * (1 + 1e-12)
    assert max(accels) <= PARAMS.u_pmax * (1 + 1e-12)


def test_faster_fleeing_target_is_reported_as_a_miss():
    p_q0 = np.array([30.0, 0.0, 0.0])
    v_q = np.array([30.0, 0.0, 0.0])
    target = lambda t: np.concatenate([p_q0 + v_q * t, v_q])  # noqa: E731
    x_p0 = launch(np.zeros(3), np.array([15.0, 0.0, 0.0]), p_q0, PARAMS, v_q)
    result = simulate_engagement(x_p0, target, PARAMS, dt=0.04, t_max=20.0)
    assert not result.success
    assert result.time_to_intercept is None
    assert result.miss_distance == pytest.approx(30.0)  # the range opened from the start
    assert result.closing_speed == pytest.approx(PARAMS.v_pmax - 30.0, abs=1e-6)
    assert result.t[-1] < 20.0  # stopped once the range kept opening, not at t_max


def _line_engagement(params: ProjectileParams, target_speed: float) -> EngagementResult:
    p_q0 = np.array([30.0, 0.0, 0.0])
    v_q = np.array([target_speed, 0.0, 0.0])
    x_p0 = launch(np.zeros(3), np.array([12.0, 0.0, 0.0]), p_q0, params, v_q)
    return simulate_engagement(x_p0, lambda t: np.concatenate([p_q0 + v_q * t, v_q]), params, dt=0.02)


def test_retardation_slows_the_arrival_but_still_catches_a_fleeing_target():
    """(7.18): slower at the net than pure PN against a hovering target; a 7 m/s tail chase still closes."""
    pure, retarded = _line_engagement(PURE_PN, 0.0), _line_engagement(PARAMS, 0.0)
    assert pure.success and retarded.success
    assert np.linalg.norm(pure.x_p[-1, 3:]) == pytest.approx(PARAMS.v_pmax, rel=1e-6)
    # V_c^2 ~ V_c0^2 - K with K ~ 133 m^2/s^2 after saturation (module docstring)
    assert np.linalg.norm(retarded.x_p[-1, 3:]) < 17.5
    chase = _line_engagement(PARAMS, TARGET_SPEED_MAX)
    assert chase.success and chase.closing_speed > 3.0
    assert chase.closing_speed < _line_engagement(PURE_PN, TARGET_SPEED_MAX).closing_speed - 3.0


def test_array_target_matches_callable_target():
    p_q0, v_q = np.array([25.0, 10.0, -5.0]), np.array([-3.0, 4.0, 1.0])
    target = lambda t: np.concatenate([p_q0 + v_q * t, v_q])  # noqa: E731
    traj = np.array([target(k * 0.04) for k in range(300)])
    x_p0 = launch(np.zeros(3), np.array([10.0, 0.0, 0.0]), p_q0, PARAMS)
    a = simulate_engagement(x_p0, target, PARAMS, dt=0.04)
    b = simulate_engagement(x_p0, traj, PARAMS, dt=0.04)
    assert a.success and b.success
    assert a.time_to_intercept == pytest.approx(b.time_to_intercept, abs=1e-12)
    np.testing.assert_allclose(a.x_p, b.x_p, atol=1e-12)


@pytest.mark.parametrize("x_p, x_t", [
    ([0, 0, 0, 15, 0, 0], [30, 0, 0, -5, 0, 0]),  # head on
    ([0, 0, 0, np.sqrt(400 - 25), 5, 0], [30, 0, 0, 0, 5, 0]),  # crossing target on the collision triangle
    ([0, 0, 0, 0, 12, 9], [0, 40, 30, 0, 0, 0]),  # hovering target straight ahead, 3D LOS
])
def test_zero_los_rate_gives_zero_pn_acceleration(x_p, x_t):
    _, los_rate, closing = engagement_geometry()(x_p, x_t)
    assert float(ca.norm_2(los_rate)) < 1e-12 and float(closing) > 0
    assert np.linalg.norm(_guidance(PARAMS, x_p, x_t)) < 1e-12  # |r| > d_slow: no retardation either


def test_pure_pn_is_perpendicular_to_the_los_and_matches_the_closed_form(rng):
    """``N_p V_c (Omega x r/|r|) = N_p V_c v_rel_perp / |r|``, computed here independently in numpy."""
    unsaturated = ProjectileParams(k_pr=0.0, u_pmax=1e9)
    for _ in range(50):
        x_p = np.concatenate([rng.uniform(-20, 20, 3), rng.uniform(-20, 20, 3)])
        x_t = np.concatenate([rng.uniform(-60, 60, 3), rng.uniform(-7, 7, 3)])
        r, v_rel = x_t[:3] - x_p[:3], x_t[3:] - x_p[3:]
        e = r / np.linalg.norm(r)
        v_c = -(v_rel @ e)
        expected = unsaturated.N_p * v_c * (v_rel - (v_rel @ e) * e) / np.linalg.norm(r)
        np.testing.assert_allclose(_guidance(unsaturated, x_p, x_t), expected, rtol=1e-6, atol=1e-9)
        a = _guidance(PURE_PN, x_p, x_t)
        assert abs(a @ e) <= 1e-9 * max(1.0, np.linalg.norm(a))


def test_pn_turns_toward_the_targets_motion():
    a = _guidance(PURE_PN, [0, 0, 0, 20, 0, 0], [40, 0, 0, 0, 5, 0])
    assert a[1] > 0 and abs(a[2]) < 1e-12


def test_acceleration_is_saturated_to_u_pmax(rng):
    unsaturated = ProjectileParams(u_pmax=1e9)
    saturated_seen = 0
    for _ in range(100):
        x_p = np.concatenate([rng.uniform(-5, 5, 3), rng.uniform(-20, 20, 3)])
        x_t = np.concatenate([rng.uniform(-8, 8, 3), rng.uniform(-7, 7, 3)])
        a, raw = _guidance(PARAMS, x_p, x_t), _guidance(unsaturated, x_p, x_t)
        assert np.linalg.norm(a) <= PARAMS.u_pmax * (1 + 1e-12)
        if np.linalg.norm(raw) > PARAMS.u_pmax:
            saturated_seen += 1
            np.testing.assert_allclose(a, raw * PARAMS.u_pmax / np.linalg.norm(raw), rtol=1e-9)
        else:
            np.testing.assert_allclose(a, raw, rtol=1e-12)
    assert saturated_seen > 10  # the draw exercises the limit


def test_retardation_decelerates_along_the_velocity_inside_d_slow():
    x_p, x_t = [0, 0, 0, 0, 3, 4], [0, 6, 8, 0, 0, 0]  # |r| = 10 m, zero LOS rate
    expected = -PARAMS.k_pr * (PARAMS.d_slow - 10.0) * np.array([0, 0.6, 0.8])
    np.testing.assert_allclose(_guidance(PARAMS, x_p, x_t), expected, rtol=1e-6)


def test_guidance_is_finite_with_derivatives_at_zero_range():
    x_p, x_t = ca.MX.sym("x_p", 6), ca.MX.sym("x_t", 6)
    a = pn_guidance(PARAMS)(x_p, x_t)
    jac = ca.Function("guidance_jacobian", [x_p, x_t], [a, ca.jacobian(a, ca.vertcat(x_p, x_t))])
    value, d = jac([1, 2, 3, 0, 0, 0], [1, 2, 3, 0, 0, 0])
    assert np.all(np.isfinite(np.asarray(value))) and np.all(np.isfinite(np.asarray(d)))
    value, _ = jac([1, 2, 3, 5, 0, 0], [1, 2, 3, 0, 5, 0])
    assert np.linalg.norm(np.asarray(value)) <= PARAMS.u_pmax * (1 + 1e-12)


def test_step_is_exact_for_constant_acceleration_below_the_speed_limit():
    x, a, dt = np.array([1.0, 2.0, 3.0, 4.0, -2.0, 1.0]), np.array([1.0, 2.0, -3.0]), 0.7
    expected = np.concatenate([x[:3] + x[3:] * dt + 0.5 * a * dt**2, x[3:] + a * dt])
    np.testing.assert_allclose(np.asarray(projectile_step(PARAMS)(x, a, dt)).ravel(), expected, rtol=1e-12)


def test_step_clips_the_speed_to_v_pmax_keeping_the_direction():
    x_next = np.asarray(projectile_step(PARAMS)([0, 0, 0, 9, 12, 0], [6, 8, 0], 1.0)).ravel()
    np.testing.assert_allclose(x_next[3:], [12.0, 16.0, 0.0], rtol=1e-12)  # 20 m/s along (0.6, 0.8)


def test_launch_from_the_uav_state():
    los_target = np.array([30.0, 40.0, 0.0])
    x0 = launch([0, 0, 0], [6, 8, 0], los_target, PARAMS)
    np.testing.assert_allclose(x0, [0, 0, 0, 12, 16, 0], rtol=1e-12)  # v_pmax along the LOS
    thesis = launch([1, 2, 3], [5, -3, 1], los_target, ProjectileParams(v_launch=0.0))
    np.testing.assert_allclose(thesis, [1, 2, 3, 5, -3, 1])  # 7.6.3: the UAV's own state
    v_q = np.array([0.0, 0.0, 6.0])
    x0 = launch([0, 0, 0], [12, 0, 0], los_target, PARAMS, v_q)
    _, los_rate, _ = engagement_geometry()(x0, np.concatenate([los_target, v_q]))
    assert np.linalg.norm(x0[3:]) == pytest.approx(PARAMS.v_pmax)
    assert float(ca.norm_2(los_rate)) < 1e-12  # on the collision course
    with pytest.raises(ValueError, match="^target_pos:"):
        launch([1, 1, 1], [1, 0, 0], [1, 1, 1], PARAMS)


def test_dynamics_inside_opti_match_the_minimum_energy_closed_form():
    """Min sum |a_k|^2 dt over piecewise-constant a_k reaching p_goal at T: a_k = c_k e / sum c_j^2.

    ``p_N = p_0 + v_0 T + sum_k c_k a_k`` with ``c_k = dt^2 (N - k - 1/2)`` and
    ``e = p_goal - p_0 - v_0 T``; the least-norm solution of that linear constraint.
    """
    n, horizon = 10, 2.0
    dt = horizon / n
    x0, p_goal = np.array([0.0, 0.0, 0.0, 5.0, 0.0, 0.0]), np.array([15.0, 6.0, 3.0])
    step = projectile_step(PARAMS)
    opti = ca.Opti()
    x, a = opti.variable(6, n + 1), opti.variable(3, n)
    opti.subject_to(x[:, 0] == x0)
    for k in range(n):
        opti.subject_to(x[:, k + 1] == step(x[:, k], a[:, k], dt))
        opti.subject_to(ca.sumsqr(a[:, k]) <= PARAMS.u_pmax**2)
    opti.subject_to(x[:3, n] == p_goal)
    opti.minimize(ca.sumsqr(a) * dt)
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes"})
    sol = opti.solve()

    c = dt**2 * (n - np.arange(n) - 0.5)
    e = p_goal - x0[:3] - x0[3:] * horizon
    expected = np.outer(c, e) / (c @ c)
    np.testing.assert_allclose(np.asarray(sol.value(a)).T, expected, atol=1e-6)
    xdot = np.asarray(projectile_dynamics()(x0, expected[0])).ravel()
    np.testing.assert_allclose(xdot, np.concatenate([x0[3:], expected[0]]))


@pytest.mark.parametrize("field, value", [
    ("v_pmax", 0.0), ("v_pmax", -5.0), ("u_pmax", 0.0), ("N_p", 2.9), ("N_p", 5.5),
    ("k_pr", -1.0), ("d_slow", -1.0), ("capture_radius", 0.0), ("v_launch", -1.0),
    ("launch_range", float("nan")),
])
def test_invalid_parameters_name_the_field(field, value):
    with pytest.raises(ValueError, match=f"^{field}:"):
        ProjectileParams(**{field: value})
