"""Chapter 7 intruder: goal seeking, PD evasion away from the UAV, the printed (7.16) variant."""
from __future__ import annotations

import numpy as np
import pytest

from chase.models import AgileTarget, AgileTargetParams, zoh_matrices
from chase.scenarios.evaders.intruder import Intruder, IntruderParams
from chase.solvers.observation import Observation

PARAMS = IntruderParams(facility=(0.0, 100.0, 10.0), cruise_speed=2.0, tau=2.0, threat_radius=30.0,
                        k_p=0.2, k_d=0.6)
DT = 0.1


def _fly(behaviour: Intruder, x_q: np.ndarray, uav: np.ndarray, seconds: float) -> np.ndarray:
    """Intruder positions ``(K, 3)`` on an agile-target plant against a UAV state held fixed."""
    plant = AgileTarget(AgileTargetParams(a_min=(-2.0, -2.0, -1.0), a_max=(2.0, 2.0, 1.0), v_max=5.0))
    F, G = zoh_matrices(3, DT)
    out = [x_q[:3].copy()]
    for k in range(int(round(seconds / DT))):
        a = plant.saturate(x_q[3:], behaviour(k * DT, x_q[:3], x_q[3:], uav[None, :3], uav[None, 3:]), DT)
        x_q = F @ x_q + G @ a
        out.append(x_q[:3].copy())
    return np.array(out)


def test_outside_the_threat_radius_it_holds_cruise_velocity_toward_the_facility():
    x_q, v_q = np.array([0.0, 0.0, 10.0]), np.array([1.0, 0.0, 0.0])
    far_uav = np.array([[500.0, 0.0, 10.0]])
    a = Intruder(PARAMS)(0.0, x_q, v_q, far_uav, np.zeros((1, 3)))
    np.testing.assert_allclose(a, (2.0 * np.array([0.0, 1.0, 0.0]) - v_q) / 2.0, atol=1e-12)


def test_inside_the_threat_radius_the_pd_term_points_away_with_the_hand_computed_size():
    x_q, v_q = np.array([0.0, 0.0, 10.0]), np.array([0.0, 2.0, 0.0])
    x_a, v_a = np.array([0.0, -20.0, 10.0]), np.array([0.0, 8.0, 0.0])  # behind, closing at 6 m/s
    behaviour = Intruder(PARAMS)
    a = behaviour(0.0, x_q, v_q, x_a[None], v_a[None])
    a_goal = (2.0 * np.array([0.0, 1.0, 0.0]) - v_q) / 2.0
    # d = 20, d_dot = -6: K_p (R - d) - K_d d_dot = 0.2 * 10 + 0.6 * 6 = 5.6 m/s^2 along +y (away).
    np.testing.assert_allclose(a - a_goal, [0.0, 5.6, 0.0], atol=1e-12)


def test_damping_never_pulls_toward_the_uav():
    x_q, v_q = np.array([0.0, 0.0, 10.0]), np.array([0.0, 5.0, 0.0])
    x_a, v_a = np.array([0.0, -29.0, 10.0]), np.array([0.0, -5.0, 0.0])  # inside R, range opening at 10 m/s
    a = Intruder(PARAMS)(0.0, x_q, v_q, x_a[None], v_a[None])
    np.testing.assert_allclose(a, (2.0 * np.array([0.0, 1.0, 0.0]) - v_q) / 2.0, atol=1e-12)


def test_command_is_continuous_across_the_threat_radius_at_steady_range():
    x_q, v = np.array([0.0, 0.0, 10.0]), np.array([0.0, 1.0, 0.0])
    behaviour = Intruder(PARAMS)
    inside = behaviour(0.0, x_q, v, np.array([[0.0, -30.0 + 1e-6, 10.0]]), v[None])
    outside = behaviour(0.0, x_q, v, np.array([[0.0, -30.0 - 1e-6, 10.0]]), v[None])
    assert np.linalg.norm(inside - outside) < 1e-6


def test_the_nearest_uav_is_the_one_evaded():
    x_q, v_q = np.array([0.0, 0.0, 10.0]), np.zeros(3)
    uavs = np.array([[0.0, -25.0, 10.0], [10.0, 0.0, 10.0]])
    a = Intruder(PARAMS)(0.0, x_q, v_q, uavs, np.zeros((2, 3)))
    a_goal = 2.0 * np.array([0.0, 1.0, 0.0]) / 2.0
    np.testing.assert_allclose(a - a_goal, [-0.2 * 20.0, 0.0, 0.0], atol=1e-12)


def test_coincident_with_the_uav_it_flees_along_the_relative_velocity_or_up():
    x, v = np.array([0.0, 0.0, 10.0]), np.array([0.0, 1.0, 0.0])
    a_goal = (2.0 * np.array([0.0, 1.0, 0.0]) - v) / 2.0
    same_v = Intruder(PARAMS)(0.0, x, v, x[None], v[None])
    np.testing.assert_allclose(same_v - a_goal, [0.0, 0.0, 0.2 * 30.0], atol=1e-12)
    slower_uav = Intruder(PARAMS)(0.0, x, v, x[None], np.zeros((1, 3)))
    # e along v_rel = +y, d_dot = 1 m/s: 0.2 * 30 - 0.6 * 1 = 5.4 m/s^2.
    np.testing.assert_allclose(slower_uav - a_goal, [0.0, 5.4, 0.0], atol=1e-12)


def test_without_a_pursuer_it_reaches_the_facility():
    x_q = np.array([0.0, 0.0, 10.0, 0.0, 0.0, 0.0])
    path = _fly(Intruder(PARAMS), x_q, np.array([1e4, 0.0, 0.0, 0.0, 0.0, 0.0]), 60.0)
    assert np.min(np.linalg.norm(path - [0.0, 100.0, 10.0], axis=1)) < 1.0


def test_away_law_keeps_its_distance_but_the_printed_law_chases_the_uav():
    """A UAV parked on the path: ours stalls near the balance range R - v_c/(tau K_p) = 25 m,
    (7.16) as printed flies into it."""
    x_q = np.array([0.0, 0.0, 10.0, 0.0, 0.0, 0.0])
    uav = np.array([0.0, 50.0, 10.0, 0.0, 0.0, 0.0])
    away = _fly(Intruder(PARAMS), x_q, uav, 60.0)
    printed = _fly(Intruder(IntruderParams(**{**PARAMS.__dict__, "law": "printed"})), x_q, uav, 60.0)
    d_away = np.linalg.norm(away - uav[:3], axis=1)
    d_printed = np.linalg.norm(printed - uav[:3], axis=1)
    assert d_away.min() > 20.0
    assert abs(d_away[-1] - 25.0) < 1.0
    assert d_printed.min() < 2.0


def test_command_on_an_observation_matches_the_call():
    behaviour = Intruder(PARAMS)
    behaviour.reset(np.random.default_rng(0))
    team_pos, team_vel = np.array([[5.0, 0.0, 10.0], [0.0, 0.0, 10.0]]), np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    uav_pos, uav_vel = np.array([[0.0, -15.0, 12.0]]), np.array([[0.0, 9.0, 0.0]])
    obs = Observation(1.0, 1, team_pos, team_vel, uav_pos, uav_vel, np.ones(1, bool))
    np.testing.assert_array_equal(behaviour.command(obs), behaviour(1.0, team_pos[1], team_vel[1], uav_pos, uav_vel))


@pytest.mark.parametrize("field, value", [
    ("facility", (1.0, 2.0)),
    ("cruise_speed", -1.0),
    ("tau", 0.0),
    ("threat_radius", 0.0),
    ("k_p", -0.1),
    ("k_d", float("nan")),
    ("law", "chase"),
])
def test_invalid_parameters_are_rejected_naming_the_field(field, value):
    with pytest.raises(ValueError, match=f"^{field}: ") as info:
        IntruderParams(**{field: value})
    assert "\n" not in str(info.value)
