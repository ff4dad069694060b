"""Ground and agile target models: limits, terrain following, symbolic use in Opti."""
from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from chase.models import AgileTarget, AgileTargetParams, GroundTarget, GroundTargetParams, Terrain, smooth_hills
from chase.models.terrain import terrain_function

IPOPT = ({"print_time": False}, {"print_level": 0, "sb": "yes"})


def test_ground_target_may_stop_and_reverse():
    model = GroundTarget(GroundTargetParams(dim=2, v_gmax=10.0, ax=(-4.0, 6.0), ay=(-4.0, 4.0)))
    v = np.array([2.0, 0.0])
    a = model.saturate(v, np.array([-50.0, 0.0]), 1.0)
    assert a == pytest.approx([-4.0, 0.0])
    v_next = v + a
    assert v_next[0] < 0  # reversing is allowed: no minimum speed
    a = model.saturate(np.array([9.0, 0.0]), np.array([6.0, 4.0]), 1.0)
    assert np.linalg.norm(np.array([9.0, 0.0]) + a) == pytest.approx(10.0)


def test_ground_target_turn_rate_limit():
    model = GroundTarget(GroundTargetParams(dim=2, ay=(-6.0, 6.0), turn_rate_max=0.1))
    v = np.array([0.0, 8.0])
    a = model.saturate(v, np.array([-6.0, 0.0]), 0.1)  # hard left turn
    a_n = (v[0] * a[1] - v[1] * a[0]) / 8.0
    assert abs(a_n) == pytest.approx(0.1 * 8.0)  # |a_n| = turn_rate_max |v|


def test_terrain_following_height_and_slope():
    terrain = smooth_hills([(0.0, 0.0)], height=40.0, width=100.0)
    model = GroundTarget(GroundTargetParams(terrain=terrain))
    x = model.follow_terrain(np.array([100.0, 0.0, 0.0, 5.0, 0.0, 0.0]))
    assert x[2] == pytest.approx(40.0 * math.exp(-0.5))
    # d/dx of the Gaussian at one width: -h x / w^2 exp(-1/2).
    assert x[5] == pytest.approx(5.0 * -40.0 * 100.0 / 100.0**2 * math.exp(-0.5))
    assert terrain_function(Terrain())([3.0, 4.0])[0] == 0


def test_agile_target_box_and_speed_band():
    model = AgileTarget(AgileTargetParams(a_min=(-2, -2, -0.2), a_max=(5, 2, 0.4), v_min=1.0, v_max=7.0))
    a = model.saturate(np.array([6.9, 0.0, 0.0]), np.array([5.0, 0.0, 0.0]), 0.5)
    assert np.linalg.norm(np.array([6.9, 0.0, 0.0]) + 0.5 * a) == pytest.approx(7.0)
    a = model.saturate(np.zeros(3), np.array([9.0, -9.0, 9.0]), 0.1)
    assert a == pytest.approx([5.0, -2.0, 0.4])


def test_ground_target_in_a_small_opti_problem():
    """A dash: maximise the distance travelled along +x in 5 s from 2 m/s."""
    model = GroundTarget(GroundTargetParams(dim=2, v_gmax=10.0, ax=(-4.0, 2.0), ay=(-4.0, 4.0)))
    n, dt = 10, 0.5
    opti = ca.Opti()
    x, a = opti.variable(4, n + 1), opti.variable(2, n)
    opti.subject_to(x[:, 0] == ca.DM([0, 0, 2.0, 0]))
    for k in range(n):
        opti.subject_to(x[:, k + 1] == model.zoh(x[:, k], a[:, k], dt))
        for c in model.constraints(x[2:, k], a[:, k], dt):
            opti.subject_to(c.bounded(opti))
    opti.minimize(-x[0, n])
    opti.set_initial(x[2, :], 2.0)
    opti.set_initial(x[0, :], np.linspace(0, 30, n + 1))
    opti.solver("ipopt", *IPOPT)
    sol = opti.solve()
    # Bang-bang: 2 m/s^2 for 4 s (2 -> 10 m/s, 24 m), then 1 s at the limit (10 m).
    speeds = np.hypot(*sol.value(x)[2:, :])
    assert speeds.max() <= 10.0 + 1e-6
    assert sol.value(x)[0, n] == pytest.approx(34.0, abs=1e-4)


def test_agile_target_in_a_small_opti_problem():
    model = AgileTarget(AgileTargetParams())
    opti = ca.Opti()
    a = opti.variable(3)
    x_next = model.zoh(ca.DM([0, 0, 0, 1, 0, 0]), a, 1.0)
    opti.subject_to(opti.bounded(ca.DM(model.params.a_min), a, ca.DM(model.params.a_max)))
    opti.minimize(ca.sumsqr(x_next[:3] - ca.DM([3.0, 0.5, 0.0])))
    opti.solver("ipopt", *IPOPT)
    # Unconstrained optimum a = 2 (p - v dt) / dt^2 = [4, 1, 0]; within the box.
    assert opti.solve().value(a) == pytest.approx([4.0, 1.0, 0.0], abs=1e-7)


@pytest.mark.parametrize(
    ("factory", "kwargs", "match"),
    [
        (GroundTargetParams, {"v_gmax": 0.0}, r"v_gmax: must be > 0"),
        (GroundTargetParams, {"ax": (1.0, 2.0)}, r"ax: must contain 0"),
        (GroundTargetParams, {"turn_rate_max": -1.0}, r"turn_rate_max: must be > 0"),
        (GroundTargetParams, {"dim": 1}, r"dim: must be 2 or 3"),
        (AgileTargetParams, {"a_min": (-1.0, -1.0)}, r"a_min: must be a vector of length 3"),
        (AgileTargetParams, {"v_min": 8.0, "v_max": 7.0}, r"v_min: must be <= v_max"),
        (AgileTargetParams, {"a_max": (1.0, 1.0, -0.1)}, r"a\[z\]: must contain 0"),
    ],
)
def test_invalid_target_parameters(factory, kwargs, match):
    with pytest.raises(ValueError, match=match):
        factory(**kwargs)
