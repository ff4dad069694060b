"""Swarm evasion (corrected 6.31): each flocking term does what it says, and a closed loop holds together."""
from __future__ import annotations

import numpy as np
import pytest

from chase.models import AgileTarget, AgileTargetParams
from chase.scenarios.evaders.flocking import SwarmParams, swarm_accelerations

ONLY = dict(k_v=0.0, k_c=0.0, k_s=0.0, k_e=0.0, k_r=0.0)


def _swarm(rng, n=7, spread=8.0):
    x = rng.normal(size=(n, 3)) * [spread, spread, 1.0] + [0.0, 0.0, 20.0]
    v = rng.normal(size=(n, 3))
    return x, v


def test_repels_from_mean_uav_position_in_the_plane(rng):
    x, v = _swarm(rng)
    uavs = np.array([[40.0, 10.0, 80.0], [60.0, -10.0, 70.0]])
    a = swarm_accelerations(x, v, uavs, SwarmParams(**{**ONLY, "k_e": 2.0}))
    away = x.mean(axis=0) - uavs.mean(axis=0)
    away[2] = 0.0
    d = np.linalg.norm(away)
    assert np.allclose(a, 2.0 * (1 - d / 150.0) * away / d)


def test_evasion_in_3d_and_outside_threat_radius(rng):
    x, v = _swarm(rng)
    p = SwarmParams(**{**ONLY, "k_e": 2.0, "evade_planar": False})
    above = x.mean(axis=0) + [3.0, 0.0, 50.0]
    a = swarm_accelerations(x, v, [above], p)
    assert np.all(a @ (x.mean(axis=0) - above) > 0) and np.all(a[:, 2] < 0)
    assert np.allclose(swarm_accelerations(x, v, [above + [500.0, 0, 0]], p), 0.0)
    assert np.allclose(swarm_accelerations(x, v, np.zeros((0, 3)), p), 0.0)


def test_separation_is_pairwise_and_balanced():
    x = np.array([[0.0, 0.0, 10.0], [2.0, 0.0, 10.0], [50.0, 0.0, 10.0]])
    a = swarm_accelerations(x, np.zeros((3, 3)), [], SwarmParams(**{**ONLY, "k_s": 0.5}))
    assert np.allclose(a[0], [-0.5 * 4.0, 0, 0]) and np.allclose(a[1], [0.5 * 4.0, 0, 0])
    assert np.allclose(a[2], 0.0)
    coincident = swarm_accelerations(x[[0, 0]], np.zeros((2, 3)), [], SwarmParams(**{**ONLY, "k_s": 0.5}))
    assert np.all(np.isfinite(coincident))


def test_cohesion_containment_and_damping():
    x = np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [-60.0, 0.0, 0.0]])
    v = np.array([[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 0.0]])
    c = x.mean(axis=0)
    assert np.allclose(swarm_accelerations(x, v, [], SwarmParams(**{**ONLY, "k_c": 0.1})), 0.1 * (c - x))
    assert np.allclose(swarm_accelerations(x, v, [], SwarmParams(**{**ONLY, "k_v": 0.5})), -0.5 * v)
    a = swarm_accelerations(x, v, [], SwarmParams(**{**ONLY, "k_r": 0.1, "r_cluster": 30.0}))
    assert np.allclose(a[:2], 0.0)
    assert np.allclose(a[2], [0.1 * (abs(x[2, 0] - c[0]) - 30.0), 0.0, 0.0])


def test_goal_velocity_slows_on_arrival():
    p = SwarmParams(**{**ONLY, "k_v": 1.0}, v_cruise=4.0, d_arrive=20.0)
    x = np.array([[0.0, 0.0, 10.0], [0.0, 195.0, 10.0]])
    a = swarm_accelerations(x, np.zeros((2, 3)), [], p, goal=[0.0, 200.0, 10.0])
    assert np.allclose(a[0], [0.0, 4.0, 0.0])
    assert np.allclose(a[1], [0.0, 4.0 * 5.0 / 20.0, 0.0])


def test_permutation_equivariant(rng):
    x, v = _swarm(rng)
    uavs = [[30.0, 30.0, 70.0]]
    a = swarm_accelerations(x, v, uavs, SwarmParams(), goal=[300.0, 0.0, 20.0])
    perm = rng.permutation(len(x))
    assert np.allclose(swarm_accelerations(x[perm], v[perm], uavs, SwarmParams(), goal=[300.0, 0.0, 20.0]), a[perm])


def test_closed_loop_swarm_heads_for_goal_and_stays_together(rng):
    model = AgileTarget(AgileTargetParams(a_min=(-2, -2, -1), a_max=(2, 2, 1), v_max=7.0))
    p, goal, dt = SwarmParams(), np.array([400.0, 0.0, 20.0]), 0.2
    x, _ = _swarm(rng, spread=6.0)
    v = np.zeros_like(x)
    uav = np.array([-60.0, 0.0, 70.0])
    start = np.linalg.norm(x.mean(axis=0) - goal)
    min_sep, max_radius = np.inf, 0.0
    for _ in range(300):
        a_des = swarm_accelerations(x, v, [uav], p, goal=goal)
        a = np.array([model.saturate(v[i], a_des[i], dt) for i in range(len(x))])
        x, v = x + v * dt + 0.5 * a * dt**2, v + a * dt
        uav = uav + np.array([8.0, 0.0, 0.0]) * dt
        d = np.linalg.norm(x[:, None] - x[None], axis=2) + np.eye(len(x)) * 1e9
        min_sep = min(min_sep, d.min())
        max_radius = max(max_radius, np.linalg.norm(x - x.mean(axis=0), axis=1).max())
    assert np.linalg.norm(x.mean(axis=0) - goal) < start - 200.0
    assert min_sep > 2.0
    assert max_radius < p.r_cluster + 5.0


@pytest.mark.parametrize("field, value", [("k_e", -1.0), ("r_threat", 0.0), ("d_sep", float("nan"))])
def test_bad_params_rejected(field, value):
    with pytest.raises(ValueError, match=field):
        SwarmParams(**{field: value})
