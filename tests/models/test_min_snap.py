"""Minimum-snap trajectories (thesis 5.3.4): constraints, optimality, shapes."""
from __future__ import annotations

import numpy as np
import pytest
from numpy.polynomial import Polynomial
from numpy.polynomial.legendre import leggauss

from chase.models.min_snap import circle, diamond, helix, line, min_snap, rectangle


def smoothstep7(s):
    """The rest-to-rest 7th-order polynomial: zero velocity, acceleration, jerk at 0 and 1."""
    return 35 * s**4 - 84 * s**5 + 70 * s**6 - 20 * s**7


@pytest.fixture
def random_trajectory(rng):
    waypoints = rng.uniform(-5.0, 5.0, size=(6, 3))
    return min_snap(waypoints, durations=rng.uniform(0.5, 3.0, size=5))


def _jump(trajectory, order: int) -> np.ndarray:
    """Right minus left limit of ``d^order p / dt^order`` at the interior knots.

    The left limit is the previous segment's polynomial at its end ``s = 1``,
    evaluated with numpy's polynomials, independently of ``Trajectory``.
    """
    tr = trajectory
    left = np.array([[Polynomial(tr.coeffs[i, :, d]).deriv(order)(1.0) for d in range(3)]
                     for i in range(len(tr.durations) - 1)]) / tr.durations[:-1, None] ** order
    return tr.derivative(tr.knots[1:-1], order) - left


def test_passes_through_the_waypoints(random_trajectory):
    tr = random_trajectory
    np.testing.assert_allclose(tr.derivative(tr.knots, 0), tr.waypoints, atol=1e-8)


@pytest.mark.parametrize("order", [1, 2, 3, 4, 5, 6])
def test_smooth_up_to_the_sixth_derivative(random_trajectory, order):
    """1..4 are imposed; 5 and 6 follow from optimality (natural conditions)."""
    tr = random_trajectory
    scale = np.max(np.abs(tr.derivative(np.linspace(0, tr.duration, 400), order)))
    assert np.max(np.abs(_jump(tr, order))) < 1e-9 * scale


def test_seventh_derivative_jumps(random_trajectory):
    """The knots are real: the continuity check above would see a jump."""
    tr = random_trajectory
    scale = np.max(np.abs(tr.derivative(np.linspace(0, tr.duration, 400), 7)))
    assert np.max(np.abs(_jump(tr, 7))) > 1e-3 * scale


def test_starts_and_ends_at_rest(random_trajectory):
    tr = random_trajectory
    for order in (1, 2, 3):
        ends = tr.derivative([0.0, tr.duration], order)
        np.testing.assert_allclose(ends, 0.0, atol=1e-9)
    outside = tr.eval(np.array([-1.0, tr.duration + 1.0]))
    np.testing.assert_allclose(outside[0], tr.waypoints[[0, -1]], atol=1e-9)
    for derivative in outside[1:]:
        np.testing.assert_array_equal(derivative, 0.0)


def test_straight_line_is_the_analytic_smoothstep(rng):
    """Waypoints placed on the one-segment optimum, at any knot times, leave it unchanged."""
    start, end, total = np.array([1.0, -2.0, 0.5]), np.array([4.0, 2.0, 3.5]), 6.0
    knots = np.concatenate([[0.0], np.sort(rng.uniform(0.3, 5.7, size=4)), [total]])
    waypoints = start + np.outer(smoothstep7(knots / total), end - start)
    tr = min_snap(waypoints, durations=np.diff(knots))
    t = np.linspace(0.0, total, 301)
    np.testing.assert_allclose(tr.eval(t)[0], start + np.outer(smoothstep7(t / total), end - start), atol=1e-9)
    single = line(start, end, speed=1.0)
    s = t / single.duration
    expected = start + np.outer(smoothstep7(s), end - start)
    np.testing.assert_allclose(single.eval(s * single.duration)[0], expected, atol=1e-9)


def _snap_by_quadrature(tr, bumps, eps):
    """``integral |p'''' + eps b''''|^2 dt`` by Gauss-Legendre (exact for these degrees)."""
    nodes, weights = leggauss(12)
    s = 0.5 * (nodes + 1.0)
    total = 0.0
    for i, duration in enumerate(tr.durations):
        snap = tr.derivative(tr.knots[i] + s * duration, 4)
        snap = snap + eps * np.column_stack([b.deriv(4)(s) for b in bumps[i]]) / duration**4
        total += 0.5 * duration * np.sum(weights[:, None] * snap**2)
    return total


def test_snap_cost_is_minimal_against_feasible_perturbations(random_trajectory, rng):
    """Adding ``eps b`` where ``b`` and its first 4 derivatives vanish at every knot keeps
    every constraint; the optimum's cost must grow for both signs of ``eps``."""
    tr = random_trajectory
    envelope = Polynomial([0, 0, 0, 0, 0, 1]) * Polynomial([1, -1]) ** 5  # s^5 (1 - s)^5
    bumps = [[envelope * Polynomial(rng.normal(size=3)) for _ in range(3)] for _ in tr.durations]
    cost = _snap_by_quadrature(tr, bumps, 0.0)
    assert cost == pytest.approx(tr.snap_cost(), rel=1e-10)
    bump_cost = _snap_by_quadrature(tr, bumps, 1.0) - 2 * cost + _snap_by_quadrature(tr, bumps, -1.0)
    eps = 1e-3 * np.sqrt(2 * cost / bump_cost)  # perturbation costing 1e-6 of the optimum
    for sign in (1.0, -1.0):
        assert _snap_by_quadrature(tr, bumps, sign * eps) - cost > 0.5e-6 * cost


def test_eval_is_vectorised(random_trajectory):
    tr = random_trajectory
    assert all(out.shape == (3,) for out in tr.eval(1.0))
    assert all(out.shape == (7, 3) for out in tr.eval(np.linspace(0, tr.duration, 7)))
    grid = np.linspace(0, tr.duration, 12).reshape(3, 4)
    np.testing.assert_allclose(tr.eval(grid)[2][1, 2], tr.eval(grid[1, 2])[2])


def test_helix_geometry():
    tr = helix(centre=(1.0, 2.0, 3.0), radius=5.0, height=4.0, turns=2.0, points_per_turn=8)
    w = tr.waypoints - [1.0, 2.0, 3.0]
    assert w.shape == (17, 3)
    np.testing.assert_allclose(np.hypot(w[:, 0], w[:, 1]), 5.0)
    np.testing.assert_allclose(w[[0, -1]], [[5.0, 0.0, 0.0], [5.0, 0.0, 4.0]], atol=1e-12)
    assert np.all(np.diff(w[:, 2]) > 0)
    pos = tr.eval(np.linspace(0.0, tr.duration, 500))[0] - [1.0, 2.0, 3.0]
    assert np.max(np.abs(np.hypot(pos[:, 0], pos[:, 1]) - 5.0)) < 0.25  # smooth, near the cylinder


def test_closed_shapes_return_to_their_start():
    for tr in (circle(radius=3.0), diamond(size=5.0), rectangle(width=8.0, length=4.0, subdivide=2)):
        np.testing.assert_allclose(tr.waypoints[0], tr.waypoints[-1], atol=1e-12)
        np.testing.assert_allclose(tr.eval(tr.duration)[0], tr.waypoints[0], atol=1e-9)
    np.testing.assert_allclose(diamond(size=5.0).waypoints[:4, :2], [[5, 0], [0, 5], [-5, 0], [0, -5]], atol=1e-12)
    corners = rectangle(width=8.0, length=4.0, subdivide=2).waypoints[::2, :2]
    np.testing.assert_allclose(corners, [[4, -2], [4, 2], [-4, 2], [-4, -2], [4, -2]])


def test_time_allocation_keeps_cruise_speed_and_gentle_starts():
    tr = helix(radius=5.0, height=5.0, turns=2.0, speed=3.0, accel=2.0)
    t = np.linspace(0.0, tr.duration, 2000)
    _, vel, acc, _ = tr.eval(t)
    speed = np.linalg.norm(vel, axis=1)
    cruise = (t > tr.knots[2]) & (t < tr.knots[-3])
    assert np.all(np.abs(speed[cruise] - 3.0) < 0.3)
    first = t < tr.knots[1]
    assert np.max(np.linalg.norm(acc[first], axis=1)) < 2.5


@pytest.mark.parametrize(("field", "call"), [
    ("waypoints", lambda: min_snap(np.zeros((1, 3)))),
    ("waypoints", lambda: min_snap(np.zeros((3, 2)))),
    ("waypoints", lambda: min_snap([[0, 0, 0], [0, 0, 0], [1, 0, 0]])),
    ("durations", lambda: min_snap(np.eye(3), durations=[1.0])),
    (r"durations\[1\]", lambda: min_snap(np.eye(3), durations=[1.0, 0.0])),
    ("speed", lambda: min_snap(np.eye(3), speed=-1.0)),
    ("radius", lambda: helix(radius=0.0)),
    ("points_per_turn", lambda: helix(points_per_turn=2)),
    ("subdivide", lambda: diamond(subdivide=0)),
])
def test_invalid_inputs_name_the_field(field, call):
    with pytest.raises(ValueError, match=rf"^{field}: "):
        call()
