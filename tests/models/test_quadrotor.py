"""Physics of the rigid-body quadrotor (thesis 5.2) and its PD cascade (thesis 5.3)."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from chase.models.min_snap import diamond, helix
from chase.models.params import CascadeGains, QuadrotorParams
from chase.models.quadrotor import Quadrotor, rotation_matrix
from chase.models.quadrotor_control import QuadrotorController, desired_attitude

IPOPT_QUIET = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"}


@pytest.fixture(scope="module")
def quad():
    return Quadrotor()


def _xdot(quad, x, forces) -> np.ndarray:
    return np.asarray(quad.dynamics(x, forces), dtype=float).ravel()


def _simulate(quad, x0, forces, dt: float, steps: int) -> np.ndarray:
    states = np.zeros((steps + 1, quad.nx))
    states[0] = x0
    for k in range(steps):
        states[k + 1] = np.asarray(quad.rk4(states[k], forces, dt)).ravel()
    return states


def _hat(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def test_names_and_bounds_are_data(quad):
    assert quad.dynamics.name_in() == ["x", "F"] and quad.dynamics.name_out() == ["xdot"]
    assert len(quad.state_names) == quad.nx == 12 and len(quad.control_names) == quad.nu == 4
    assert quad.state_names[6:9] == ("roll", "pitch", "yaw")
    np.testing.assert_array_equal(quad.u_min, 0.0)
    np.testing.assert_array_equal(quad.u_max, 2.5)
    assert quad.x_max[6] == pytest.approx(np.pi / 2)


@pytest.mark.parametrize("yaw", [0.0, 1.1, -2.7])
def test_hover_is_an_equilibrium(quad, yaw):
    x = quad.hover_state((3.0, -4.0, 12.0), yaw)
    assert np.max(np.abs(_xdot(quad, x, quad.hover_input()))) < 1e-9
    np.testing.assert_allclose(quad.hover_input(), 0.18 * 9.81 / 4)


def test_free_fall_is_a_parabola(quad):
    x0 = quad.hover_state((1.0, 2.0, 0.0), yaw=0.3)
    x1 = np.asarray(quad.rk4(x0, np.zeros(4), 1.0)).ravel()
    assert x1[2] == pytest.approx(-9.81 / 2, abs=1e-6)
    assert x1[5] == pytest.approx(-9.81, abs=1e-6)
    np.testing.assert_allclose(x1[[0, 1, 3, 4]], [1.0, 2.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(x1[6:], x0[6:], atol=1e-12)


def test_pure_yaw_moment_spins_without_translating(quad):
    p = quad.params
    a, b = p.hover_force + 0.1, p.hover_force - 0.1  # total thrust m g, differential drag moment
    states = _simulate(quad, quad.hover_state((0.0, 0.0, 5.0)), [a, b, a, b], dt=0.01, steps=100)
    assert np.max(np.abs(states[:, 0:3] - states[0, 0:3])) < 1e-9
    assert np.max(np.abs(states[:, [6, 7, 9, 10]])) < 1e-12
    yaw_acc = 2.0 * p.drag_ratio * (a - b) / p.inertia[2]  # (5.7): tau_z = delta (F1 - F2 + F3 - F4)
    assert states[-1, 8] == pytest.approx(0.5 * yaw_acc * 1.0**2, rel=1e-9)
    assert states[-1, 11] == pytest.approx(yaw_acc * 1.0, rel=1e-9)


def test_euler_rates_match_the_rotation_matrix(quad, rng):
    """``d/dt R(eta) = R [w]_x``: (5.2) inverted is consistent with (5.3)."""
    for _ in range(5):
        x = np.zeros(12)
        x[6:9] = rng.uniform([-1.2, -1.2, -np.pi], [1.2, 1.2, np.pi])
        x[9:12] = rng.normal(size=3)
        eta_dot = _xdot(quad, x, quad.hover_input())[6:9]
        rot = lambda eta: np.asarray(rotation_matrix(*eta), dtype=float)  # noqa: E731
        h = 1e-6
        dr = (rot(x[6:9] + h * eta_dot) - rot(x[6:9] - h * eta_dot)) / (2 * h)
        np.testing.assert_allclose(dr, rot(x[6:9]) @ _hat(x[9:12]), atol=1e-8)


def test_torque_free_tumble_conserves_world_angular_momentum(quad):
    """Holds only with ``w x (I w)`` in (5.7); the thesis' ``w x w = 0`` would break it."""
    inertia = np.diag(quad.params.inertia)
    x0 = np.zeros(12)
    x0[9:12] = [0.5, 0.8, 1.5]
    states = _simulate(quad, x0, np.zeros(4), dt=1e-3, steps=500)
    momenta = [np.asarray(rotation_matrix(*s[6:9])) @ inertia @ s[9:12] for s in states[::50]]
    energies = [s[9:12] @ inertia @ s[9:12] for s in states[::50]]
    np.testing.assert_allclose(momenta, np.tile(momenta[0], (len(momenta), 1)),
                               atol=1e-6 * np.linalg.norm(momenta[0]))
    np.testing.assert_allclose(energies, energies[0], rtol=1e-9)
    assert np.max(np.abs(states[-1, 9:12] - x0[9:12])) > 0.05  # it really precesses


def test_rotor_forces_are_clipped(quad):
    x = quad.hover_state()
    np.testing.assert_allclose(_xdot(quad, x, [5.0, -1.0, 2.5, 0.0]), _xdot(quad, x, [2.5, 0.0, 2.5, 0.0]))


def test_mix_inverts_unmix_inside_the_box(quad, rng):
    forces = rng.uniform(0.1, 2.4, size=4)
    u1, u2 = quad.unmix(forces)
    assert float(u1) == pytest.approx(forces.sum())
    np.testing.assert_allclose(np.asarray(quad.mix(u1, u2)).ravel(), forces, rtol=1e-12)
    np.testing.assert_allclose(np.asarray(quad.mix(100.0, [0, 0, 0])).ravel(), 2.5)
    np.testing.assert_allclose(np.asarray(quad.mix(-1.0, [0, 0, 0])).ravel(), 0.0)


def test_opti_finds_hover_forces(quad):
    """The dynamics Function inside Opti: least rotor effort with zero acceleration is hover."""
    opti = ca.Opti()
    forces = opti.variable(4)
    x = quad.hover_state((2.0, -1.0, 10.0), yaw=0.8)
    x[3:6] = [1.0, -2.0, 0.5]  # a constant-velocity state: still zero acceleration
    xdot = quad.dynamics(x, forces)
    opti.minimize(ca.sumsqr(forces))
    opti.subject_to(xdot[3:6] == 0)
    opti.subject_to(opti.bounded(quad.u_min, forces, quad.u_max))
    opti.set_initial(forces, 0.1)
    opti.solver("ipopt", IPOPT_QUIET)
    sol = opti.solve()
    assert sol.stats()["success"]
    f = np.asarray(sol.value(forces)).ravel()
    np.testing.assert_allclose(f, quad.params.mass * quad.params.g / 4, atol=1e-6)
    assert np.max(np.abs(_xdot(quad, x, f)[9:12])) < 1e-4


@pytest.mark.parametrize(("field", "kwargs"), [
    ("mass", {"mass": -0.18}),
    ("mass", {"mass": 0.0}),
    ("arm", {"arm": 0.0}),
    ("inertia", {"inertia": (2.5e-4, 2.32e-4)}),
    ("inertia", {"inertia": np.diag([2.5e-4, 2.32e-4, 3.738e-4])}),
    (r"inertia\[1\]", {"inertia": (2.5e-4, -2.32e-4, 3.738e-4)}),
    ("drag_ratio", {"drag_ratio": -0.01}),
    ("f_max", {"f_max": 0.0}),
    ("f_max", {"f_max": 0.4}),  # below the hover force m g / 4 = 0.44 N
    ("g", {"g": float("nan")}),
])
def test_invalid_params_name_the_field(field, kwargs):
    with pytest.raises(ValueError, match=rf"^{field}: "):
        QuadrotorParams(**kwargs)


@pytest.mark.parametrize(("field", "kwargs"), [
    ("kp_pos", {"kp_pos": (1.0, 1.0)}),
    (r"kd_att\[2\]", {"kd_att": (1.0, 1.0, 0.0)}),
    ("tilt_max", {"tilt_max": 2.0}),
    ("path_error", {"path_error": "closest"}),
    ("compensate_tilt", {"compensate_tilt": 1}),
])
def test_invalid_gains_name_the_field(field, kwargs):
    with pytest.raises(ValueError, match=rf"^{field}: "):
        CascadeGains(**kwargs)


@pytest.mark.parametrize("yaw", [0.0, 0.9, -2.0, np.pi])
def test_desired_attitude_inverts_the_tilt(quad, yaw):
    """(5.16) tilts the thrust towards a small desired acceleration, at any yaw.

    The linearisation leaves an error of order ``|a|^2 / g``; the sign slip of
    the printed (5.9b) would reverse ``a_y`` at zero yaw, an error of ``2 |a_y|``.
    """
    acc = np.array([0.03, -0.02, 0.01])
    roll, pitch, u1 = desired_attitude(acc, yaw, quad.params.mass, quad.params.g)
    x = quad.hover_state(yaw=yaw)
    x[6:8] = roll, pitch
    achieved = _xdot(quad, x, np.asarray(quad.mix(u1, [0, 0, 0])).ravel())[3:6]
    np.testing.assert_allclose(achieved, acc, atol=acc @ acc / quad.params.g)


def _track(quad, controller, trajectory, offset, dt=0.01):
    steps = int(round((trajectory.duration + 2.0) / dt))
    t = np.arange(steps + 1) * dt
    pos, vel, acc, _ = trajectory.eval(t)
    states = np.zeros((steps + 1, quad.nx))
    states[0] = quad.hover_state(pos[0] + offset)
    for k in range(steps):
        forces = controller(states[k], pos[k], vel[k], acc[k])
        states[k + 1] = np.asarray(quad.rk4(states[k], forces, dt)).ravel()
    error = np.linalg.norm(states[:, 0:3] - pos, axis=1)
    return t, states, error


@pytest.mark.parametrize(("trajectory", "bound"), [
    (helix(radius=2.0, height=2.0, turns=2.0, speed=2.0), 0.1),
    (diamond(size=3.0, height=1.0, speed=2.0), 0.2),
])
def test_cascade_tracks_min_snap_paths(quad, trajectory, bound):
    t, states, error = _track(quad, QuadrotorController(quad), trajectory, offset=[0.3, -0.2, 0.2])
    rms = np.sqrt(np.mean(error[t >= 2.0] ** 2))
    assert rms < bound
    assert error[0] > 0.4  # started off the path: the settling is real
    assert np.max(np.abs(states[:, 6:8])) < 0.6


def test_tilt_compensation_reduces_the_error_of_a_fast_helix(quad):
    fast = helix(radius=5.0, height=5.0, turns=1.0, speed=5.0)
    errors = {}
    for compensate in (False, True):
        controller = QuadrotorController(quad, CascadeGains(compensate_tilt=compensate))
        t, _, error = _track(quad, controller, fast, offset=[0.0, 0.0, 0.0])
        errors[compensate] = np.sqrt(np.mean(error[t >= 2.0] ** 2))
    assert errors[True] < 0.5 * errors[False]
    assert errors[True] < 0.1


def test_hover_step_is_well_damped(quad):
    """Position loop at zeta = 1: a 1 m step settles without overshoot."""
    controller = QuadrotorController(quad)
    x = quad.hover_state()
    trace = np.zeros((500, 3))
    for k in range(500):
        x = np.asarray(quad.rk4(x, controller(x, [1.0, -1.0, 1.0], yaw_des=0.5), 0.01)).ravel()
        trace[k] = x[0:3]
    target = np.array([1.0, -1.0, 1.0])
    assert np.max(trace * np.sign(target) - 1.0) < 0.02
    np.testing.assert_allclose(trace[-1], target, atol=5e-3)
    assert x[8] == pytest.approx(0.5, abs=1e-3)


def test_acceleration_command_is_realised(quad):
    """The evader interface: a held desired acceleration becomes the vehicle's."""
    controller = QuadrotorController(quad, CascadeGains(compensate_tilt=True))
    acc = np.array([1.0, -0.5, 0.3])
    x = quad.hover_state(yaw=0.4)
    velocities = np.zeros((300, 3))
    for k in range(300):
        x = np.asarray(quad.rk4(x, controller.from_acceleration(x, acc, yaw_des=0.4), 0.01)).ravel()
        velocities[k] = x[3:6]
    achieved = velocities[-1] - velocities[-101]  # mean over the last second
    np.testing.assert_allclose(achieved, acc, rtol=0.05)
    assert achieved[2] == pytest.approx(acc[2], abs=1e-3)


def test_cross_track_error_ignores_along_track_offsets(quad):
    x = quad.hover_state((1.0, 2.0, 3.0))
    x[3:6] = [1.0, 0.5, 0.0]
    vel_des, acc_des = np.array([2.0, 0.0, 0.0]), np.array([0.1, 0.2, 0.0])
    controller = QuadrotorController(quad, CascadeGains(path_error="cross_track"))
    on_path = controller(x, [1.0, 2.0, 3.0], vel_des, acc_des)
    ahead = controller(x, [1.7, 2.0, 3.0], vel_des, acc_des)
    aside = controller(x, [1.0, 2.3, 3.0], vel_des, acc_des)
    np.testing.assert_allclose(ahead, on_path, atol=1e-15)
    assert np.max(np.abs(aside - on_path)) > 1e-3
