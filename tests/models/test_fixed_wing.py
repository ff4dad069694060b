"""Fixed-wing envelope: hand-computed constraint values, symbolic use in Opti, saturation."""
from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from chase.models import FixedWing, FixedWingParams

G = 9.81


def test_r_eff_at_40_mps_with_pi_over_4_bank_is_163_1_m():
    model = FixedWing(FixedWingParams(r_min=100.0, bank_max=math.pi / 4))
    r = float(model.r_eff([40.0, 0.0, 0.0], 100.0, math.pi / 4))
    assert r == pytest.approx(40.0**2 / (G * math.tan(math.pi / 4)), rel=1e-12)
    assert round(r, 1) == 163.1
    # Below the bank-limited radius the geometric r_min governs.
    assert float(model.r_eff([10.0, 0.0, 0.0], 100.0, math.pi / 4)) == pytest.approx(100.0)


@pytest.mark.parametrize(("radius", "speed", "phase"), [(150.0, 15.0, 0.0), (80.0, 30.0, 1.1), (400.0, 20.0, -2.5)])
def test_curvature_of_a_circle_is_one_over_radius(radius, speed, phase):
    model = FixedWing(FixedWingParams())
    # Uniform circular motion: v tangent, u centripetal of magnitude V^2/R.
    v = speed * np.array([-math.sin(phase), math.cos(phase), 0.0])
    u = -(speed**2 / radius) * np.array([math.cos(phase), math.sin(phase), 0.0])
    assert abs(float(model.curvature(v, u))) == pytest.approx(1.0 / radius, rel=1e-12)
    assert abs(float(model.turn_rate(v, u))) == pytest.approx(speed / radius, rel=1e-12)


def test_body_frame_accelerations_at_30_degree_heading():
    model = FixedWing(FixedWingParams())
    phi = math.radians(30.0)
    v = 15.0 * np.array([math.cos(phi), math.sin(phi), 0.0])
    u = np.array([2.0, -1.0, 0.3])
    a_t, a_n, a_z = np.asarray(model.body_accel(v, u)).ravel()
    assert a_t == pytest.approx(2.0 * math.cos(phi) - 1.0 * math.sin(phi), abs=1e-14)
    assert a_n == pytest.approx(-2.0 * math.sin(phi) - 1.0 * math.cos(phi), abs=1e-14)
    assert a_z == 0.3
    assert float(model.heading(v)) == pytest.approx(phi)


def test_flight_path_angle_and_its_limit():
    model = FixedWing(FixedWingParams(sigma_max=0.06, uz=(-2.0, 3.0)))
    v = np.array([12.0, 16.0, 20.0 * math.tan(0.05)])
    assert float(model.flight_path_angle(v)) == pytest.approx(0.05, abs=1e-12)
    dt = 0.1
    u = model.saturate(v, np.array([0.0, 0.0, 3.0]), dt)
    v_next = v + u * dt
    assert float(model.flight_path_angle(v_next)) == pytest.approx(0.06, abs=1e-9)
    # Descending is limited symmetrically.
    u = model.saturate(v, np.array([0.0, 0.0, -2.0]), dt)
    assert float(model.flight_path_angle(v + u * dt)) >= -0.06 - 1e-9


def _feasible(model: FixedWing, v, u, dt, tol=1e-7) -> bool:
    """Every constraint holds to ``tol`` relative to its bound (the speed band is in (m/s)^2)."""
    return all(
        float(c.violation()) <= tol * max(1.0, abs(float(c.lb)), abs(float(c.ub)))
        for c in model.constraints(v, ca.DM(u), dt)
    )


def test_opti_projection_matches_numeric_saturation(rng):
    """The symbolic constraints in Opti and the numeric ``saturate`` describe one set.

    For a desired acceleration far outside the envelope, the IPOPT projection
    onto the constraint set is feasible, and ``saturate`` returns a feasible
    point no closer to the desired one than the projection.
    """
    params = FixedWingParams(v_min=10, v_max=20, ux=(-5, 6), uy=(-5, 5), uz=(-0.5, 0.5), r_min=100.0,
                             turn_rate_max=0.3, sigma_max=0.06)
    model = FixedWing(params)
    opti = ca.Opti()
    u = opti.variable(3)
    v_par, u_des = opti.parameter(3), opti.parameter(3)
    dt = 0.5
    for c in model.constraints(v_par, u, dt):
        opti.subject_to(c.bounded(opti))
    opti.minimize(ca.sumsqr(u - u_des))
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes"})
    for _ in range(20):
        heading, speed = rng.uniform(-math.pi, math.pi), rng.uniform(11, 19)
        v = np.array([speed * math.cos(heading), speed * math.sin(heading), rng.uniform(-0.5, 0.5)])
        desired = rng.normal(scale=8.0, size=3)
        opti.set_value(v_par, v)
        opti.set_value(u_des, desired)
        opti.set_initial(u, 0)
        projected = opti.solve().value(u)
        assert _feasible(model, v, projected, dt)
        saturated = model.saturate(v, desired, dt)
        assert _feasible(model, v, saturated, dt)
        assert np.linalg.norm(saturated - desired) >= np.linalg.norm(projected - desired) - 1e-6


def test_saturate_flies_an_adapted_band_and_radius():
    """Chapter 5's airframe (5-10 m/s, r_min 10 m, u_x +-5, u_y [-2, 5] m/s^2) at 5 m/s East, dt 0.1 s.

    Coasting with the adapted band [6, 10] m/s must speed up as fast as the box
    allows (+5 m/s^2: 6 m/s is 10 m/s^2 away); capped at [5, 5.2] m/s a +5 m/s^2
    command is cut to (5.2 - 5)/0.1 = 2 m/s^2; an adapted r_min of 12.5 m limits
    a hard left turn to 5^2/12.5 = 2 m/s^2 instead of the airframe's 2.5 m/s^2.
    """
    model = FixedWing(FixedWingParams(dim=2, v_min=5.0, v_max=10.0, ux=(-5.0, 5.0), uy=(-2.0, 5.0), r_min=10.0))
    v = np.array([5.0, 0.0])
    np.testing.assert_allclose(model.saturate(v, np.zeros(2), 0.1), [0.0, 0.0])  # inside the airframe's band
    np.testing.assert_allclose(model.saturate(v, np.zeros(2), 0.1, v_min=6.0), [5.0, 0.0])
    np.testing.assert_allclose(model.saturate(v, np.array([5.0, 0.0]), 0.1, v_max=5.2), [2.0, 0.0])
    np.testing.assert_allclose(model.saturate(v, np.array([0.0, 5.0]), 0.1), [0.0, 2.5])
    np.testing.assert_allclose(model.saturate(v, np.array([0.0, 5.0]), 0.1, r_min=12.5)[1], 2.0)
    assert model.normal_accel_limit(v, r_min=12.5) == pytest.approx(2.0)
    assert model.normal_accel_limit(v) == pytest.approx(2.5)


def test_bank_limit_through_curvature_keeps_bank_within_pi_over_4():
    model = FixedWing(FixedWingParams(v_min=15, v_max=40, uy=(-50, 50), r_min=10.0, bank_max=math.pi / 4))
    for speed in (15.0, 25.0, 40.0):
        v = np.array([speed, 0.0, 0.0])
        u = model.saturate(v, np.array([0.0, 50.0, 0.0]), 0.01)
        assert float(model.bank_angle(v, u)) <= math.pi / 4 + 1e-9


@pytest.mark.parametrize("dim", [2, 3])
def test_fixed_wing_in_a_small_opti_problem(dim):
    """Steer from one state to a target position in N Euler steps with minimum effort."""
    model = FixedWing(FixedWingParams(dim=dim, r_min=50.0))
    n, dt = 10, 0.5
    opti = ca.Opti()
    x = opti.variable(2 * dim, n + 1)
    u = opti.variable(dim, n)
    x0 = np.r_[np.zeros(dim), 15.0, np.zeros(dim - 1)]
    opti.subject_to(x[:, 0] == x0)
    for k in range(n):
        opti.subject_to(x[:, k + 1] == model.euler(x[:, k], u[:, k], dt))
        for c in model.constraints(x[dim:, k], u[:, k], dt):
            opti.subject_to(c.bounded(opti))
    goal = np.r_[70.0, 10.0, np.zeros(dim - 2)]
    opti.minimize(ca.sumsqr(x[:dim, n] - goal) + 1e-3 * ca.sumsqr(u))
    opti.set_initial(x, np.tile(x0[:, None], (1, n + 1)))
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes"})
    sol = opti.solve()
    assert sol.stats()["success"]
    assert np.linalg.norm(sol.value(x)[:dim, n] - goal) < 1e-2
    us, xs = np.atleast_2d(sol.value(u)), sol.value(x)
    for k in range(n):
        assert _feasible(model, xs[dim:, k], us[:, k], dt, tol=1e-6)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"v_min": 25.0, "v_max": 20.0}, r"v_min: must be <= v_max"),
        ({"v_min": -1.0}, r"v_min: must be > 0"),
        ({"r_min": 0.0}, r"r_min: must be > 0"),
        ({"r_min": -3.0}, r"r_min: must be > 0"),
        ({"ux": (2.0, 1.0)}, r"ux: must satisfy lo <= hi"),
        ({"uy": (1.0, 2.0)}, r"uy: must contain 0"),
        ({"uz": (1.0,)}, r"uz: must be a pair"),
        ({"bank_max": 2.0}, r"bank_max: must be in"),
        ({"turn_rate_max": 0.0}, r"turn_rate_max: must be > 0"),
        ({"sigma_max": -0.1}, r"sigma_max: must be in"),
        ({"dim": 4}, r"dim: must be 2 or 3"),
        ({"v_max": float("nan")}, r"v_max: must be finite"),
    ],
)
def test_invalid_fixed_wing_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match) as info:
        FixedWingParams(**kwargs)
    assert "\n" not in str(info.value)
