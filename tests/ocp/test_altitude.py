"""Chapter 4 altitude laws in closed loop, and the (6.16) altitude OCP against its KKT system."""
from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from chase.models.discretise import zoh_matrices
from chase.models.params import FixedWingParams
from chase.ocp.altitude.laws import (
    FPAParams,
    ImageSizeParams,
    ImageSizePD,
    Option1,
    Option1Params,
    Option2,
    Option2Params,
    Option3,
    altitude_law,
    image_size,
    vertical_command_to_uz,
)
from chase.ocp.altitude.params import AltitudeParams
from chase.ocp.altitude.problem import ALTITUDE_LAYOUT, AltitudeOCP, altitude_stage_problem, solve_altitude

SIGMA_MAX = 0.06
# ch4-fpa-options: speed band 15-40 m/s, u_z in [-2, 3] m/s^2, sigma_max 0.06 rad.
FW = FixedWingParams(v_min=15.0, v_max=40.0, ux=(-10.0, 8.0), uy=(-4.0, 4.0), uz=(-2.0, 3.0),
                     sigma_max=SIGMA_MAX)


def fly_circle(law, speed, *, z0, target, T, dt=0.1, radius=500.0, target_climb=0.0):
    """A UAV on a level circle of ``radius`` around a (possibly climbing) target.

    The planar motion is the exact circle at constant ``speed``; the vertical
    channel is the exact ZOH double integrator driven by the law through
    :func:`vertical_command_to_uz`. Returns times, altitude, vertical speed,
    flight-path angle and target altitude, each ``(steps + 1,)``.
    """
    F, G = zoh_matrices(1, dt)
    steps = int(round(T / dt))
    t = np.arange(steps + 1) * dt
    z_g = target[2] + target_climb * t
    x = np.zeros((steps + 1, 2))
    x[0] = [z0, 0.0]
    omega = speed / radius
    law.reset()
    for k in range(steps):
        c, s = math.cos(omega * t[k]), math.sin(omega * t[k])
        p_g = np.array([target[0], target[1], z_g[k]])
        p_a = np.array([p_g[0] + radius * c, p_g[1] + radius * s, x[k, 0]])
        v_a = np.array([-speed * s, speed * c, x[k, 1]])
        vz_cmd = law(p_a, v_a, p_g, np.array([0.0, 0.0, target_climb]))
        u_z = vertical_command_to_uz(v_a, vz_cmd, dt, FW)
        x[k + 1] = F @ x[k] + G[:, 0] * u_z
    sigma = np.arctan2(x[:, 1], speed)
    return t, x[:, 0], x[:, 1], sigma, z_g


# ---------------------------------------------------------------- the FPA options


@pytest.mark.parametrize("speed", [15.0, 40.0])
@pytest.mark.parametrize("name", ["option1", "option2", "option3"])
def test_option_enters_band_and_stays(name, speed):
    """ch4-fpa-options: from z = 50 m to the band 300 +- 20 m, never steeper than sigma_max."""
    z_d, band, z0 = 300.0, 20.0, 50.0
    law = altitude_law(name, z_d=z_d, sigma_max=SIGMA_MAX)
    t, z, _, sigma, _ = fly_circle(law, speed, z0=z0, target=(0.0, 50.0, 0.0), T=600.0)
    assert np.all(np.abs(sigma) <= SIGMA_MAX + 1e-12)
    inside = np.abs(z - z_d) <= band
    k_in = int(np.argmax(inside))
    assert inside[k_in] and np.all(inside[k_in:]), f"{name} left the band after entering it"
    # No law can climb faster than the FPA limit; far from z_d all three saturate at it.
    climb_max = speed * math.tan(SIGMA_MAX)
    t_min = (z_d - band - z0) / climb_max
    assert t_min - 0.2 <= t[k_in] <= 1.05 * t_min + 5.0
    assert abs(z[-1] - z_d) < 0.5


def test_entry_times_ordered_by_speed():
    """The time to enter the band per option scales with 1 / (speed tan sigma_max)."""
    times = {}
    for name in ("option1", "option2", "option3"):
        for speed in (15.0, 40.0):
            law = altitude_law(name, z_d=300.0, sigma_max=SIGMA_MAX)
            t, z, *_ = fly_circle(law, speed, z0=50.0, target=(0.0, 50.0, 0.0), T=400.0, dt=0.2)
            times[name, speed] = t[int(np.argmax(np.abs(z - 300.0) <= 20.0))]
    for name in ("option1", "option2", "option3"):
        assert times[name, 15.0] / times[name, 40.0] == pytest.approx(40.0 / 15.0, rel=0.02)


def test_option2_converges_to_height_above_target():
    """Option 2, measured from z_g + h_d, settles there (the printed (4.4) climbs for ever)."""
    law = Option2(Option2Params(h_d=120.0, sigma_max=SIGMA_MAX, tau=1.0))
    t, z, vz, _, z_g = fly_circle(law, 25.0, z0=60.0, target=(10.0, -20.0, 35.0), T=250.0)
    assert z[-1] == pytest.approx(z_g[-1] + 120.0, abs=1e-3)
    assert abs(vz[-1]) < 1e-3


def test_option2_proportional_zone():
    """Inside ``|v| tau tan(sigma_max)`` option 2 is atan((z_d - z_a) / (|v| tau))."""
    law = Option2(Option2Params(z_d=300.0, tau=2.0))
    v = np.array([30.0, 0.0, 0.5])
    sigma = law.flight_path_angle([0, 0, 299.0], v, [0, 0, 0], [0, 0, 0])
    assert sigma == pytest.approx(math.atan(1.0 / (np.linalg.norm(v) * 2.0)), rel=1e-12)
    assert law([0, 0, 299.0], v, [0, 0, 0], [0, 0, 0]) == pytest.approx(30.0 * math.tan(sigma), rel=1e-12)


@pytest.mark.parametrize("d_h", [0.0, 100.0, 299.0, 300.0])
@pytest.mark.parametrize("z_a, sign", [(280.0, 1.0), (330.0, -1.0)])
def test_option3_saturates_inside_the_cone(d_h, z_a, sign):
    """(4.17) has no real root when d_h <= |z_d - z_g|: the law returns +-sigma_max."""
    law = Option3(FPAParams(z_d=300.0, sigma_max=SIGMA_MAX))
    sigma = law.flight_path_angle([d_h, 0.0, z_a], [20.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0, 0, 0])
    assert sigma == sign * SIGMA_MAX


def test_option3_matches_equation_outside_the_cone():
    law = Option3(FPAParams(z_d=300.0, sigma_max=0.5))
    sigma = law.flight_path_angle([300.0, 400.0, 290.0], [20.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0, 0, 0])
    # d_h = 500, z_d - z_g = 300: sigma = atan(sqrt(10^2 / (500^2 - 300^2))) = atan(10 / 400)
    assert sigma == pytest.approx(math.atan(10.0 / 400.0), rel=1e-12)


def test_option1_matches_equation_and_guards_zero_denominator():
    law = Option1(Option1Params(z_d=300.0, sigma_max=SIGMA_MAX))
    sigma = law.flight_path_angle([0, 0, 294.0], [20.0, 0, 0], [0, 0, 0.0], [0, 0, 0])
    assert sigma == pytest.approx(6.0 / 300.0, rel=1e-12)  # (4.1), unsaturated
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        guarded = Option1(Option1Params(h_d=0.0, sigma_max=SIGMA_MAX, z_scale_min=1.0))
        up = guarded.flight_path_angle([0, 0, 40.0], [20.0, 0, 0], [0, 0, 50.0], [0, 0, 0])
        down = guarded.flight_path_angle([0, 0, 60.0], [20.0, 0, 0], [0, 0, 50.0], [0, 0, 0])
        near = guarded.flight_path_angle([0, 0, 50.01], [20.0, 0, 0], [0, 0, 50.0], [0, 0, 0])
    assert (up, down) == (SIGMA_MAX, -SIGMA_MAX)
    assert near == pytest.approx(-0.01, rel=1e-9)


def test_option1_points_toward_desired_altitude_below_target():
    """With z_d below the target (4.1)'s denominator changes sign; |z_d - z_g| keeps the direction."""
    law = Option1(Option1Params(z_d=100.0, sigma_max=SIGMA_MAX))
    assert law.flight_path_angle([0, 0, 150.0], [20, 0, 0], [0, 0, 200.0], [0, 0, 0]) < 0
    assert law.flight_path_angle([0, 0, 50.0], [20, 0, 0], [0, 0, 200.0], [0, 0, 0]) > 0


# ---------------------------------------------------------------- image-size PD


@pytest.mark.parametrize("target_climb", [0.0, 0.3])
def test_image_size_pd_settles_on_desired_size(target_climb):
    """ch4-image-size: x_sw 10 m, f_c 200 mm, 150 m above the target; from 130 m above it."""
    params = ImageSizeParams(x_sw=10.0, f_c=0.2, h_d=150.0, dt=0.1)
    assert params.x_si_des == pytest.approx(10.0 * 0.2 / 150.0)
    law = ImageSizePD(params)
    t, z, _, sigma, z_g = fly_circle(law, 20.0, z0=180.0, target=(50.0, -50.0, 50.0), T=100.0,
                                     target_climb=target_climb)
    x_si = image_size(z, z_g, 10.0, 0.2)
    rel = np.abs(x_si / params.x_si_des - 1.0)
    assert rel[0] > 0.1  # starts well away from the desired size
    assert np.all(rel[t >= 80.0] <= 0.05)
    assert np.all(np.abs(sigma) <= SIGMA_MAX + 1e-12)


def test_image_size_pd_reset_clears_derivative():
    law = ImageSizePD(ImageSizeParams(kd=2.0))
    args = ([0, 0, 130.0], [20.0, 0, 0], [0, 0, 0.0], [0, 0, 0])
    first = law(*args)
    law([0, 0, 131.0], [20.0, 0, 1.0], [0, 0, 0.0], [0, 0, 0])
    law.reset()
    assert law(*args) == first
    assert ImageSizePD(ImageSizeParams(kd=2.0))(*args) == first


def test_image_size_pd_below_target_climbs():
    law = ImageSizePD()
    assert law([0, 0, 10.0], [20.0, 0, 0], [0, 0, 50.0], [0, 0, 0]) > 0


# ---------------------------------------------------------------- vertical command


def test_vertical_command_deadbeat_box_and_fpa():
    dt = 1.0
    v = np.array([20.0, 0.0, 0.2])
    assert v[2] + dt * vertical_command_to_uz(v, 0.7, dt, FW) == pytest.approx(0.7)  # deadbeat
    assert vertical_command_to_uz(v, -50.0, 0.5, FW) == FW.uz[0]  # the box binds before the FPA limit
    # FPA limit on the next-step velocity: v_z+ <= |v_xy+| tan(sigma_max)
    assert v[2] + dt * vertical_command_to_uz(v, 2.0, dt, FW) == pytest.approx(20.0 * math.tan(SIGMA_MAX))
    u_z = vertical_command_to_uz(v, 2.0, dt, FW, u_xy=(5.0, 0.0))
    assert v[2] + dt * u_z == pytest.approx(25.0 * math.tan(SIGMA_MAX))
    # Slower tracking: a fraction dt / tau_v of the error per step.
    assert vertical_command_to_uz(v, 0.7, 0.1, FW, tau_v=0.5) == pytest.approx((0.7 - 0.2) / 0.5)


# ---------------------------------------------------------------- the altitude OCP


def kkt_minimiser(z_a, v_z, z_d, d, params):
    """The unconstrained minimiser of the altitude cost, from its KKT linear system.

    Variables ``w = [u_0..u_{N-1}, z_1..z_N, v_1..v_N]``; cost
    ``sum a (z_k - z_d)^2 + lambda_v v_k^2`` with ``a = 1 +- lambda_a / d^2`` (the
    middle term is ``lambda_a (z_d - z)^2 / d^2`` or ``lambda_a - ...``); equality
    constraints the exact ZOH recursion.
    """
    N, dt = params.N, params.dt
    a = 1.0 + (1.0 if params.middle_term == "fpa" else -1.0) * params.lambda_a / d**2
    n = 3 * N
    iu, iz, iv = np.arange(N), N + np.arange(N), 2 * N + np.arange(N)
    H = np.zeros((n, n))
    H[iz, iz], H[iv, iv] = 2 * a, 2 * params.lambda_v
    g = np.zeros(n)
    g[iz] = -2 * a * z_d
    A, b = np.zeros((2 * N, n)), np.zeros(2 * N)
    for k in range(N):
        rz, rv = 2 * k, 2 * k + 1
        A[rz, iz[k]], A[rz, iu[k]] = 1.0, -0.5 * dt**2
        A[rv, iv[k]], A[rv, iu[k]] = 1.0, -dt
        if k == 0:
            b[rz], b[rv] = z_a + v_z * dt, v_z
        else:
            A[rz, iz[k - 1]], A[rz, iv[k - 1]] = -1.0, -dt
            A[rv, iv[k - 1]] = -1.0
    K = np.block([[H, A.T], [A, np.zeros((2 * N, 2 * N))]])
    w = np.linalg.solve(K, np.concatenate([-g, b]))[:n]
    return w[iu], w[iz], w[iv]


@pytest.mark.parametrize("middle_term", ["fpa", "printed"])
def test_ocp_matches_kkt_minimiser_when_unconstrained(middle_term):
    params = AltitudeParams(N=8, dt=1.0, lambda_a=2e4, lambda_v=5.0, middle_term=middle_term)
    z_a, v_z, z_d, h, v_xy, d = 302.0, 0.4, 300.0, 20.0, 30.0, 250.0
    u, z, v = kkt_minimiser(z_a, v_z, z_d, d, params)
    # Every constraint is inactive at the reference, with margin:
    assert np.all((u > params.uz[0] + 0.1) & (u < params.uz[1] - 0.1))
    assert np.all(np.abs(z - z_d) < h - 1.0)
    assert np.all(np.abs(v) < v_xy * math.tan(params.sigma_max) - 0.1)
    sol = AltitudeOCP(params).solve(z_a, v_z, z_d=z_d, h=h, v_xy=v_xy, d=d)
    assert sol.success
    np.testing.assert_allclose(sol.U[:, 0], u, atol=1e-6)
    np.testing.assert_allclose(sol.X[1:, 0], z, atol=1e-6)
    np.testing.assert_allclose(sol.X[1:, 1], v, atol=1e-6)
    np.testing.assert_allclose(sol.X[0], [z_a, v_z], atol=1e-9)
    assert sol.extra["band_slack"] < 1e-6


def test_ocp_band_holds_when_active():
    """The printed middle term with lambda_a > d^2 rewards altitude error; the band holds the UAV.

    A convex cost centred on z_d never pushes against its own band, so the band
    is exercised where (6.16) as printed would drive the UAV away from z_d.
    """
    params = AltitudeParams(N=10, dt=1.0, lambda_a=1e4, middle_term="printed")
    state = dict(z_d=300.0, v_xy=40.0, d=80.0)  # 1 - lambda_a / d^2 < 0
    wide = AltitudeOCP(params).solve(315.0, 1.0, h=1e3, **state)
    assert wide.success and wide.X[:, 0].max() > 330.0  # without the band it leaves z_d +- 20
    sol = AltitudeOCP(params).solve(315.0, 1.0, h=20.0, **state)
    assert sol.success
    assert sol.X[:, 0].max() <= 320.0 + 1e-6
    assert sol.X[-1, 0] == pytest.approx(320.0, abs=1e-4)  # held at the edge the cost prefers
    assert sol.extra["band_slack"] < 1e-6


def test_ocp_outside_band_climbs_at_fpa_limit():
    """Far below the band the soft band still yields a plan: climb as fast as sigma_max allows."""
    v_xy = 25.0
    sol = solve_altitude(50.0, 0.0, z_d=300.0, h=20.0, v_xy=v_xy, d=1400.0)
    assert sol.success and sol.u.shape == (1,) and sol.U.shape == (10, 1) and sol.X.shape == (11, 2)
    np.testing.assert_allclose(sol.X[1:, 1], v_xy * math.tan(0.06), atol=1e-6)
    assert sol.extra["band_slack"] > 200.0


def test_ocp_recovers_from_fpa_violation_at_box_rate():
    """Too fast for the FPA limit at the current planar speed: decelerate at the u_z box."""
    params = AltitudeParams(N=6, dt=0.5)
    sol = AltitudeOCP(params).solve(300.0, 4.0, z_d=300.0, h=20.0, v_xy=20.0, d=500.0)
    assert sol.success
    limit = 20.0 * math.tan(0.06)
    k = np.arange(1, params.N + 1)
    assert np.all(np.abs(sol.X[1:, 1]) <= np.maximum(limit, 4.0 + params.uz[0] * k * params.dt) + 1e-6)
    assert np.all(sol.U[:, 0] >= params.uz[0] - 1e-6)


def test_ocp_warm_start_no_more_iterations_than_cold():
    params = AltitudeParams(N=10, dt=1.0)
    warm_ocp, cold_ocp = AltitudeOCP(params), AltitudeOCP(params)
    F, G = zoh_matrices(1, params.dt)
    x = np.array([285.0, 0.5])
    for k in range(10):
        args = dict(z_d=300.0 + 0.5 * k, h=20.0, v_xy=25.0, d=800.0 - 10.0 * k)
        warm = warm_ocp.solve(*x, **args)
        cold = cold_ocp.solve(*x, warm_start=False, **args)
        assert warm.success and cold.success
        np.testing.assert_allclose(warm.U, cold.U, atol=1e-6)
        if k > 0:
            assert warm.iterations <= cold.iterations
        x = F @ x + G[:, 0] * warm.u[0]


def test_ocp_sqpmethod_agrees_with_ipopt():
    args = dict(z_d=300.0, h=20.0, v_xy=25.0, d=800.0)
    a = solve_altitude(290.0, 0.5, **args)
    b = solve_altitude(290.0, 0.5, params=AltitudeParams(backend="sqpmethod"), **args)
    assert a.success and b.success
    np.testing.assert_allclose(a.U, b.U, atol=1e-6)
    np.testing.assert_allclose(a.X, b.X, atol=1e-6)


# ---------------------------------------------------------------- errors


@pytest.mark.parametrize("make, field", [
    (lambda: FPAParams(sigma_max=0.0), "sigma_max"),
    (lambda: Option1Params(sigma_max=-0.1), "sigma_max"),
    (lambda: Option2Params(tau=0.0), "tau"),
    (lambda: Option2Params(tau=-1.0), "tau"),
    (lambda: Option1Params(z_scale_min=0.0), "z_scale_min"),
    (lambda: FPAParams(h_d=-1.0), "h_d"),
    (lambda: ImageSizeParams(f_c=0.0), "f_c"),
    (lambda: ImageSizeParams(f_c=-0.2), "f_c"),
    (lambda: ImageSizeParams(kp=0.0), "kp"),
    (lambda: ImageSizeParams(h_d=0.0), "h_d"),
    (lambda: AltitudeParams(sigma_max=0.0), "sigma_max"),
    (lambda: AltitudeParams(N=0), "N"),
    (lambda: AltitudeParams(uz=(0.5, 1.0)), "uz"),
    (lambda: AltitudeParams(middle_term="cosine"), "middle_term"),
    (lambda: AltitudeParams(backend="fatrop"), "backend"),
    (lambda: AltitudeParams(backend="sqpmethod:hpipm"), "backend"),
    (lambda: solve_altitude(50.0, 0.0, z_d=300.0, h=-1.0, v_xy=20.0, d=100.0), "h"),
    (lambda: vertical_command_to_uz([20, 0, 0], 1.0, 0.1, FW, tau_v=0.0), "tau_v"),
    (lambda: vertical_command_to_uz([20, 0, 0], 1.0, 0.0, FW), "dt"),
    (lambda: altitude_law("option4"), "altitude law"),
    (lambda: altitude_law("option1", tau=1.0), "option1"),
    (lambda: altitude_law("image_size", f_c=0.0), "f_c"),
])
def test_bad_parameters_raise_one_line(make, field):
    with pytest.raises(ValueError, match=rf"^{field}: ") as info:
        make()
    assert "\n" not in str(info.value)


def test_factory_builds_each_law_with_its_parameters():
    law = altitude_law("option2", h_d=120.0, tau=2.0)
    assert isinstance(law, Option2) and law.params == Option2Params(h_d=120.0, tau=2.0)
    assert isinstance(altitude_law("option3", z_d=300.0), Option3)
    assert isinstance(altitude_law("image_size", x_sw=5.0), ImageSizePD)
    assert isinstance(altitude_law("option1"), Option1)


def test_stage_problem_agrees_with_ocp(rng):
    """The single-shooting StageProblem has the OCP's optimum: same cost, feasible, not beaten nearby."""
    params = AltitudeParams(N=6, dt=1.0)
    values = dict(z_a=270.0, v_z=0.3, z_d=300.0, h=20.0, v_xy=30.0, d=700.0)
    sol = AltitudeOCP(params).solve(values["z_a"], values["v_z"], z_d=values["z_d"], h=values["h"],
                                    v_xy=values["v_xy"], d=values["d"])
    problem = altitude_stage_problem(params)
    p = ALTITUDE_LAYOUT.pack(values)
    u_star = sol.U[:, 0]
    phi_star = float(problem.phi_batch(u_star, np.zeros((1, 0)), p)[0, 0])
    assert phi_star == pytest.approx(sol.cost, rel=1e-7)
    assert problem.violation(u_star, p)[0] < 1e-6
    lb, ub = problem.bounding_box(p)
    candidates = np.clip(u_star + 0.05 * rng.standard_normal((400, params.N)), lb, ub)
    feasible = candidates[problem.violation(candidates, p) <= 0.0]
    assert len(feasible) > 20
    assert problem.phi_batch(feasible, np.zeros((1, 0)), p).min() >= phi_star - 1e-6


def test_ocp_closed_loop_enters_band_and_stays():
    """ch4-fpa-options with the OCP as the altitude law: in the band, never steeper than sigma_max."""
    params = AltitudeParams(N=10, dt=1.0)
    ocp = AltitudeOCP(params)
    F, G = zoh_matrices(1, params.dt)
    speed, steps = 40.0, 160
    x = np.zeros((steps + 1, 2))
    x[0] = [50.0, 0.0]
    for k in range(steps):
        sol = ocp.solve(*x[k], z_d=300.0, h=20.0, v_xy=speed, d=math.hypot(500.0, x[k, 0]))
        assert sol.success
        x[k + 1] = F @ x[k] + G[:, 0] * sol.u[0]
    assert np.all(np.abs(np.arctan2(x[:, 1], speed)) <= SIGMA_MAX + 1e-8)
    inside = np.abs(x[:, 0] - 300.0) <= 20.0
    k_in = int(np.argmax(inside))
    assert inside[k_in] and np.all(inside[k_in:])
    assert k_in <= math.ceil(230.0 / (speed * math.tan(SIGMA_MAX))) + 1  # climbs at the FPA limit
    assert abs(x[-1, 0] - 300.0) < 1e-3
