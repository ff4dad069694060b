"""Cooperative tracking (6.3-6.16): cost terms, the per-UAV problem, its safety layer, a 3-UAV closed loop."""
from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from chase.models import FixedWing, FixedWingParams
from chase.ocp.cooperative import costs as cc
from chase.ocp.cooperative.params import CooperativeParams
from chase.ocp.cooperative.problem import (
    CooperativeTracker,
    cooperative_layout,
    cooperative_parameters,
    cooperative_problem,
)
from chase.ocp.minmax.tracker import MinMaxTracker, TrackerParams
from chase.solvers.params import SamplingParams
from chase.solvers.safety.corrections import TargetPIDGains, avoidance_acceleration, avoidance_correction, target_pid
from chase.solvers.sampling import SamplingSolver

UAV3 = FixedWingParams(dim=3, v_min=5.0, v_max=20.0, ux=(-5.0, 5.0), uy=(-5.0, 5.0), uz=(-2.0, 2.0), r_min=10.0)
FAR = np.array([[5000.0, 0.0, 200.0], [0.0, 5000.0, 200.0]])


def _num(x) -> float:
    return float(ca.DM(x))


def _state(rng):
    p = rng.normal(size=3) * [200.0, 200.0, 10.0] + [0.0, 0.0, 200.0]
    heading = rng.uniform(-math.pi, math.pi)
    v = np.array([14.0 * math.cos(heading), 14.0 * math.sin(heading), 0.0])
    g = np.r_[rng.normal(size=2) * 20.0, 0.0]
    vg = np.r_[rng.normal(size=2) * 2.0, 0.0]
    return p, v, g, vg


# ---------------------------------------------------------------------- cost terms
def test_tracking_term_is_the_worst_case_over_the_reference():
    r, s, c = ca.DM([30.0, -40.0]), ca.DM([10.0, 5.0]), 10.0
    theta = np.linspace(0, 2 * np.pi, 20001)
    e = np.vstack([np.cos(theta), np.sin(theta)])
    rr, ss = np.array(r), np.array(s)
    dense = np.max(np.sum((rr + c * e) ** 2, axis=0) + np.sum((rr - ss + c * e) ** 2, axis=0))
    assert _num(cc.tracking(r, s, c, 0.0)) == pytest.approx(dense / (2 * (50.0 + c) ** 2), rel=1e-8)
    assert _num(cc.tracking(r, ca.DM.zeros(2), c, 0.0)) == pytest.approx(1.0)


def test_uav_uav_term_counts_only_closing():
    p, q = ca.DM([0.0, 0.0, 0.0]), ca.DM([30.0, 40.0, 0.0])
    toward = ca.DM([3.0, 4.0, 0.0])  # 5 m/s straight at the teammate
    expected = 2.0 * 5.0**2 / (2 * 50.0 * 5.0)  # k_a v_c^2 / (2 d a_ref)
    assert _num(cc.uav_uav(p, toward, q, ca.DM.zeros(3), 2.0, 5.0, 1e-6)) == pytest.approx(expected, rel=1e-6)
    assert _num(cc.uav_uav(p, -toward, q, ca.DM.zeros(3), 2.0, 5.0, 1e-6)) < 1e-12
    sideways = ca.DM([4.0, -3.0, 0.0])
    assert _num(cc.uav_uav(p, sideways, q, ca.DM.zeros(3), 2.0, 5.0, 1e-6)) < 1e-12
    # Both closing at 2.5 m/s is the same closing speed as one at 5 m/s.
    assert _num(cc.uav_uav(p, toward / 2, q, -toward / 2, 2.0, 5.0, 1e-6)) == pytest.approx(0.1, rel=1e-6)


def test_target_spread_and_altitude_terms_are_normalised():
    g = ca.DM([0.0, 0.0, 0.0])
    assert _num(cc.uav_target(ca.DM([25.0, 0.0, 0.0]), g, 10.0, 20.0, 1e-6)) < 1e-12
    assert _num(cc.uav_target(ca.DM([10.0, 0.0, 0.0]), g, 10.0, 20.0, 1e-6)) == pytest.approx(1.0, rel=1e-6)
    assert _num(cc.uav_target(ca.DM([15.0, 0.0, 0.0]), g, 10.0, 20.0, 1e-6)) == pytest.approx(0.25, rel=1e-6)
    theta_d = cc.spread_angle(1, 3)
    assert theta_d == pytest.approx(2 * math.pi / 3)
    on = ca.DM([50 * math.cos(theta_d), 50 * math.sin(theta_d)])
    assert _num(cc.spread(on, g[:2], theta_d, 1e-9)) == pytest.approx(0.0, abs=1e-12)
    assert _num(cc.spread(-on, g[:2], theta_d, 1e-9)) == pytest.approx(1.0)
    assert _num(cc.spread(ca.DM([0.0, 50.0]), g[:2], 0.0, 1e-9)) == pytest.approx(0.5)
    assert _num(cc.altitude(180.0, 0.0, 200.0, 1e9, 20.0, 0.0, 0.0)) == pytest.approx(1.0)
    assert _num(cc.altitude(200.0, 2.0, 200.0, 300.0, 20.0, 1e4, 1.0)) == pytest.approx(4.0 / 400.0)
    assert _num(cc.altitude(190.0, 0.0, 200.0, 100.0, 20.0, 1e4, 0.0)) == pytest.approx(0.25 * (1 + 1e4 / (1e4 + 1)))


def test_combined_cost_equals_a_hand_computation():
    """J_comb = w1 J_tr + w2 (J_uu + J_ut + k_spread J_spread) + w3 J_alt (6.4, 6.7, 6.14), worked by hand.

    Two UAVs; this one at (0, 0, 200) m flying (10, 0, 0) m/s, u = (0, 1, 0) m/s^2 over dt = 2 s; the
    target still at (100, 0, 0) m, v_gmax = 5 m/s (c = 10 m); the teammate's broadcast (20, 52, 200) m,
    (0, -5, 0) m/s; z_d = 180 m; spread phase 0; eps = 1e-9 (no smoothing to speak of).
    """
    params = CooperativeParams(n_uav=2, index=0, focal_lengths=(0.05, 0.05), dt=2.0, v_gmax=5.0, w1=0.5, w2=0.3,
                               w3=0.2, k_a=2.0, a_ref=5.0, d_min_uav=6.0, d_min_target=10.0, d_warn_target=20.0,
                               k_spread=1.0, h_band=20.0, lambda_a=1e4, lambda_v=1.0, eps=1e-9, uav=UAV3)
    p = cooperative_parameters(params, cooperative_layout(2), [0.0, 0.0, 200.0], [10.0, 0.0, 0.0],
                               [100.0, 0.0, 0.0], [0.0, 0.0, 0.0], [[20.0, 52.0, 200.0]], [[0.0, -5.0, 0.0]],
                               z_d=180.0)
    # Tracking (3.5-3.6, 3.13): p_a1 = (20, 0), r = (80, 0), s = (v + u dt) dt = (20, 4);
    # worst = |r|^2 + |r - s|^2 + 2 c^2 + 2 c |2r - s| = 6400 + 3616 + 200 + 20 sqrt(19616); scale 2 (80 + 10)^2.
    j_tr = (6400.0 + 3616.0 + 200.0 + 20.0 * math.sqrt(19616.0)) / 16200.0
    # Exact ZOH: p_n = (20, 2, 200), v_n = (10, 2, 0). The teammate is 50 m away along -y and they close at
    # -((10, 7, 0) . (0, -50, 0)) / 50 = 7 m/s: J_uu = k_a v_c^2 / (2 d a_ref) = 2 * 49 / 500.
    j_uu = 2.0 * 49.0 / 500.0
    # The target is sqrt(80^2 + 2^2 + 200^2) = sqrt(46404) m away, beyond d_warn: J_ut = 0.
    d = math.sqrt(46404.0)
    # Bearing goal 0 (e_d = (1, 0)); the UAV is at (-80, 2) from the target: (1 - (-80) / sqrt(6404)) / 2.
    j_spread = 0.5 * (1.0 + 80.0 / math.sqrt(6404.0))
    # Altitude (6.16): (z_d - z)^2 (1 + lambda_a / (d^2 + 1)) / h_band^2 with z_d - z = -20 m, v_z = 0.
    j_alt = 400.0 * (1.0 + 1e4 / (46404.0 + 1.0)) / 400.0
    expected = 0.5 * j_tr + 0.3 * (j_uu + 0.0 + 1.0 * j_spread) + 0.2 * j_alt
    assert d > params.d_warn_target
    J = float(cooperative_problem(params).closed_form(ca.DM([0.0, 1.0, 0.0]), p)[0])
    assert J == pytest.approx(expected, rel=1e-9)


# ---------------------------------------------------------------------- corrections
def test_velocity_correction_cancels_closing_with_unit_gain():
    pos = np.array([[0.0, 0.0], [100.0, 0.0], [0.0, 300.0]])
    vel = np.array([[10.0, 0.0], [-6.0, 0.0], [0.0, 5.0]])  # 0 and 1 close at 16 m/s; 2 flies away
    new = avoidance_correction(pos, vel, k_a=1.0)
    assert np.allclose(new[0], [2.0, 0.0]) and np.allclose(new[1], [2.0, 0.0])
    assert np.allclose(new[2], vel[2])
    u = avoidance_acceleration(pos, vel, k_a=2.0)
    assert u[0, 1] == pytest.approx(2 * 16**2 / 200) and u[0, 2] == 0.0 and u[2, 0] == 0.0


def test_target_pid_acts_toward_the_optimal_range_and_bearing():
    gains = TargetPIDGains(d_0=50.0, k_s=1.0, k_p=0.1, k_i=0.0, k_d=0.0)
    u_near, _ = target_pid([20.0, 0.0, 200.0], [0, 0, 0], [0, 0, 0], [0, 0, 0], 0.0, 0.0, 0.2, gains)
    u_far, _ = target_pid([90.0, 0.0, 200.0], [0, 0, 0], [0, 0, 0], [0, 0, 0], 0.0, 0.0, 0.2, gains)
    assert np.allclose(u_near, [3.0, 0.0]) and np.allclose(u_far, [-4.0, 0.0])
    u_side, integral = target_pid([0.0, 50.0], [0, 0], [0, 0], [0, 0], 0.0, 1.0, 0.5, gains)
    assert np.allclose(u_side, [1.0, -1.0]) and integral == pytest.approx(1.0)


# ---------------------------------------------------------------------- the problem
def test_pure_tracking_equals_the_minmax_tracker(rng):
    coop = CooperativeTracker(CooperativeParams(w1=1.0, w2=0.0, w3=0.0, uav=UAV3))
    single = MinMaxTracker(TrackerParams(dt=2.0, v_gmax=5.0, mode="2d",
                                         uav=FixedWingParams(dim=2, v_min=5.0, v_max=20.0, ux=(-5.0, 5.0),
                                                             uy=(-5.0, 5.0), r_min=10.0)))
    for _ in range(6):
        p, v, g, vg = _state(rng)
        a = coop.solve(p, v, g, vg, FAR)
        b = single.solve(p[:2], v[:2], g[:2], vg[:2])
        assert a.success and b.success
        assert np.allclose(a.u[:2], b.u, atol=1e-5)
        assert a.extra["J_tr"] == pytest.approx(b.cost / (2 * (np.linalg.norm(g[:2] - p[:2] - 2 * v[:2]) + 10) ** 2),
                                                rel=1e-6)


def test_hard_separations_hold_on_the_predicted_positions():
    prm = CooperativeParams(uav=UAV3)
    coop = CooperativeTracker(prm)
    p, v = np.array([0.0, 0.0, 200.0]), np.array([15.0, 0.0, 0.0])
    g, vg = np.array([400.0, 0.0, 0.0]), np.zeros(3)
    free = coop.solve(p, v, g, vg, FAR)
    # A teammate parked where this UAV wants to be, and another right beside it.
    mates = np.array([free.extra["broadcast_pos"] + [1.0, 0.5, 0.0], free.extra["broadcast_pos"] + [0.0, -7.0, 0.0]])
    coop.reset()
    sol = coop.solve(p, v, g, vg, mates)
    assert sol.success
    p_n = p + v * prm.dt + 0.5 * sol.u * prm.dt**2
    assert np.allclose(sol.extra["broadcast_pos"], p_n)
    assert np.all(np.linalg.norm(mates - p_n, axis=1) >= prm.d_min_uav - 1e-6)
    assert np.linalg.norm(mates[0] - free.extra["broadcast_pos"]) < prm.d_min_uav  # it had to move
    # A target at the UAV's altitude, dead ahead, inside reach.
    coop.reset()
    near = coop.solve(p, v, [45.0, 2.0, 200.0], [0.0, 0.0, 0.0], FAR)
    assert near.success
    p_n = p + v * prm.dt + 0.5 * near.u * prm.dt**2
    assert np.linalg.norm(p_n - [45.0, 2.0, 200.0]) >= prm.d_min_target - 1e-6


def test_closed_form_matches_dense_adversary_and_sampling_reference():
    coop = CooperativeTracker(CooperativeParams(uav=UAV3))
    pr = coop.problem
    p = coop.parameters([-150.0, 80.0, 180.0], [12.0, -8.0, 1.0], [0.0, 0.0, 0.0], [2.0, 1.0, 0.0],
                        [[-100.0, 60.0, 190.0], [-190.0, 120.0, 200.0]], [[10.0, 0.0, 0.0], [0.0, 10.0, 0.0]])
    u = np.array([1.0, -2.0, 0.5])
    theta = np.linspace(0, 2 * np.pi, 3601)
    dense = np.max(np.asarray(pr.cost(np.repeat(u[:, None], theta.size, 1), np.vstack([np.cos(theta), np.sin(theta)]),
                                      p)))
    assert float(pr.closed_form(u, p)[0]) == pytest.approx(dense, rel=1e-6)
    opti = coop.solve([-150.0, 80.0, 180.0], [12.0, -8.0, 1.0], [0.0, 0.0, 0.0], [2.0, 1.0, 0.0],
                      [[-100.0, 60.0, 190.0], [-190.0, 120.0, 200.0]], [[10.0, 0.0, 0.0], [0.0, 10.0, 0.0]])
    ref = SamplingSolver(pr, SamplingParams(n_sam=600, n_edge=40, max_iter=30)).solve(p)
    assert opti.success and ref.success
    assert opti.cost <= ref.cost + 1e-7
    assert ref.cost - opti.cost <= 1e-3 * opti.cost


def test_multi_start_screening_ranks_by_casadis_values(rng):
    # the screen ranks boundary samples with numpy (the closed form's sin and cos included): same values as CasADi
    for k in range(12):
        tracker = CooperativeTracker(CooperativeParams(n_uav=3, index=k % 3, uav=UAV3))
        p_a, v_a, g, v_g = _state(rng)
        p = tracker.parameters(p_a, v_a, g, v_g, p_a + rng.normal(size=(2, 3)) * 30.0,
                               spread_phase=rng.uniform(-math.pi, math.pi))
        samples = tracker.problem.boundary(p, 40)
        fast = tracker._nlp._screen_batch(samples.T, p)[0].ravel()
        exact = np.asarray(tracker.problem.closed_form(samples.T, p)[0]).ravel()
        np.testing.assert_allclose(fast, exact, rtol=1e-14, atol=0.0)


def test_warm_start_takes_fewer_iterations():
    warm = CooperativeTracker(CooperativeParams(uav=UAV3))
    p, v = np.array([-200.0, 50.0, 190.0]), np.array([14.0, 3.0, 0.5])
    g, vg = np.array([0.0, 0.0, 0.0]), np.array([2.0, 1.0, 0.0])
    mates = np.array([[-150.0, 80.0, 200.0], [-230.0, 20.0, 195.0]])
    warm.solve(p, v, g, vg, mates)
    total_warm = total_cold = 0
    for k in range(1, 4):
        shift = 0.5 * k
        args = (p + v * shift, v, g + vg * shift, vg, mates + [7.0 * shift, 0.0, 0.0])
        a = warm.solve(*args)
        b = CooperativeTracker(CooperativeParams(uav=UAV3)).solve(*args)
        assert a.success and b.success
        assert np.allclose(a.u, b.u, atol=1e-6)
        total_warm, total_cold = total_warm + a.iterations, total_cold + b.iterations
    assert total_warm < total_cold


def _bearing_spread(w, steps=40, h=0.5):
    """Mean resultant length of the UAVs' bearings from the target (0: evenly spread, 1: together)."""
    n = 3
    trackers = [CooperativeTracker(CooperativeParams(index=i, w1=w[0], w2=w[1], w3=w[2], uav=UAV3)) for i in range(n)]
    model = FixedWing(UAV3)
    pos = np.array([[300.0, 0.0, 200.0], [310.0, 20.0, 205.0], [290.0, -20.0, 195.0]])
    vel = np.tile([-15.0, 0.0, 0.0], (n, 1))
    g, vg = np.zeros(3), np.array([3.0, 1.0, 0.0])
    b_pos, b_vel = pos + vel * 2.0, vel.copy()
    spread, min_sep = [], np.inf
    for _ in range(steps):
        sols = []
        for i in range(n):
            mates = [j for j in range(n) if j != i]
            # Teammates' broadcasts are h seconds old: move them to this update's t + dt.
            sols.append(trackers[i].solve(pos[i], vel[i], g, vg, b_pos[mates] + b_vel[mates] * h, b_vel[mates]))
        for i, sol in enumerate(sols):
            u = model.saturate(vel[i], sol.u, h)
            pos[i], vel[i] = pos[i] + vel[i] * h + 0.5 * u * h**2, vel[i] + u * h
            b_pos[i], b_vel[i] = sol.extra["broadcast_pos"], sol.extra["broadcast_vel"]
        g = g + vg * h
        theta = np.arctan2(pos[:, 1] - g[1], pos[:, 0] - g[0])
        spread.append(abs(np.mean(np.exp(1j * theta))))
        d = np.linalg.norm(pos[:, None] - pos[None], axis=2) + 1e9 * np.eye(n)
        min_sep = min(min_sep, d.min())
    return float(np.mean(spread[steps // 2:])), min_sep


def test_angular_spread_moves_the_team_apart():
    together, _ = _bearing_spread((0.7, 0.0, 0.3))
    apart, min_sep = _bearing_spread((0.4, 0.5, 0.1))
    assert apart < together - 0.2
    assert min_sep >= 6.0


# ---------------------------------------------------------------------- validation
@pytest.mark.parametrize("kwargs, match", [
    (dict(w1=0.5, w2=0.3, w3=0.3), "must equal 1"),
    (dict(w1=1.2, w2=-0.2, w3=0.0), ">= 0"),
    (dict(d_min_uav=-6.0), "d_min_uav"),
    (dict(d_min_target=-1.0), "d_min_target"),
    (dict(focal_lengths=(0.05, 0.06)), "focal_lengths"),
    (dict(n_uav=2), "focal_lengths"),
    (dict(index=3), "index"),
    (dict(uav=FixedWingParams(dim=2)), "uav"),
])
def test_bad_params_rejected_with_one_line(kwargs, match):
    with pytest.raises(ValueError, match=match) as err:
        CooperativeParams(**kwargs)
    assert "\n" not in str(err.value)


def test_bad_inputs_rejected():
    coop = CooperativeTracker(CooperativeParams(uav=UAV3))
    with pytest.raises(ValueError, match="teammates_pos_pred"):
        coop.solve([0, 0, 200], [15, 0, 0], [0, 0, 0], [0, 0, 0], FAR[:1])
    with pytest.raises(ValueError, match="weights"):
        coop.solve([0, 0, 200], [15, 0, 0], [0, 0, 0], [0, 0, 0], FAR, weights=[0.5, 0.5, 0.5])
