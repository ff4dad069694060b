"""The thesis' chapter 5 indices on hand-made tracks: energy (5.30-5.34), score (5.35), wind score (5.36), and
the pursuit metrics the chapter 5 claims judge (speed, camera cone, height above the target, dip, undulations)."""
from __future__ import annotations

import numpy as np
import pytest

from chase.scenarios.analysis.ch5.indices import (
    relative_distance,
    thesis_energy,
    thesis_score,
    thesis_score_steps,
    wind_score,
)
from chase.scenarios.analysis.ch5.metrics import pursuit_stats, undulations


def _straight_leg(speed: float = 8.0, d0: float = 100.0, dt: float = 0.5, steps: int = 9):
    """UAV flying straight at a constant speed toward a target hovering d0 ahead."""
    t = np.arange(steps + 1) * dt
    uav_pos = np.column_stack([speed * t, np.zeros_like(t), np.full_like(t, 20.0)])
    uav_vel = np.tile([speed, 0.0, 0.0], (t.size, 1))
    target_pos = np.tile([d0, 0.0, 20.0], (t.size, 1))
    return t, uav_pos, uav_vel, target_pos


# A four-sample run against a target hovering at the origin, worked by hand below: ranges 50, 25, 15, 18 m
# (the UAV closes twice, then opens the range by 3 m); speeds 10, 7, 9, 5 m/s; v_max 10 m/s, u_max 5 m/s^2.
HAND_UAV_POS = np.array([[0.0, 30.0, 40.0], [15.0, 0.0, 20.0], [9.0, 0.0, 12.0], [0.0, 18.0, 0.0]])
HAND_UAV_VEL = np.array([[0.0, 6.0, 8.0], [2.0, 3.0, 6.0], [1.0, 4.0, 8.0], [0.0, 3.0, 4.0]])
HAND_TARGET = np.zeros((4, 3))


def test_energy_by_hand():
    """(5.30)-(5.34) on the hand case, every number worked out.

    t_stp = v_max / u_max = 10/5 = 2 s (5.31a); E_vmax = u_max * v_max^2 / (2 u_max) = 50 J/kg (5.30);
    d_dec = 0.5 * 5 * 2^2 = 10 m (5.32a), E_dec = u_max d_dec = 50 J/kg (5.31b); r_tgt = 10 m:
    E_tgt = u_max r_tgt = 50 J/kg (5.33c); d_drd = max(d - 10 - 10, 0) = 30, 5, 0, 0 m (5.32b), so
    E_trv = 5 d_drd = 150, 25, 0, 0 J/kg (5.32c). Per sample 50 + 50 + E_trv + 50 = 300, 175, 150, 150:
    E_tot = 775 J/kg (5.34b), 193.75 J/kg per sample. t_tot = t_stp + d/|v_a| + d_drd/v_max (5.34a):
    2 + 50/10 + 3 = 10 s, 2 + 25/7 + 0.5 = 6.0714 s, 2 + 15/9 = 3.6667 s, 2 + 18/5 = 5.6 s.
    """
    e = thesis_energy(HAND_UAV_POS, HAND_UAV_VEL, HAND_TARGET, v_max=10.0, u_max=5.0, r_tgt=10.0)
    np.testing.assert_allclose(e.e_vmax, [50.0, 50.0, 50.0, 50.0])
    np.testing.assert_allclose(e.e_dec, [50.0, 50.0, 50.0, 50.0])
    np.testing.assert_allclose(e.e_trv, [150.0, 25.0, 0.0, 0.0])
    np.testing.assert_allclose(e.e_tgt, [50.0, 50.0, 50.0, 50.0])
    np.testing.assert_allclose(e.e_step, [300.0, 175.0, 150.0, 150.0])
    assert e.total == pytest.approx(775.0) and e.mean == pytest.approx(193.75)
    np.testing.assert_allclose(e.t_tot, [10.0, 6.0714286, 3.6666667, 5.6], rtol=1e-7)


def test_score_by_hand():
    """(5.35) on the hand case, every number worked out.

    Range factor 1 - (d_cur - d_prv)/d_prv, clipped to [0, 1]: 50 -> 25 gives 1.5 -> 1, 25 -> 15 gives
    1.4 -> 1, 15 -> 18 gives 1 - 3/15 = 0.8; speed factor |v_a|/v_max at the step's end: 0.7, 0.9, 0.5.
    Steps 0.7, 0.9, 0.4: score (0.7 + 0.9 + 0.4)/3 = 0.66667. Printed factor d_cur/d_prv clipped to
    [0, 1]: 0.5, 0.6, 1.2 -> 1: steps 0.35, 0.54, 0.5, score 1.39/3 = 0.46333 (it pays for opening).
    """
    steps = thesis_score_steps(HAND_UAV_POS, HAND_UAV_VEL, HAND_TARGET, v_max=10.0)
    np.testing.assert_allclose(steps, [0.7, 0.9, 0.4])
    assert thesis_score(HAND_UAV_POS, HAND_UAV_VEL, HAND_TARGET, v_max=10.0) == pytest.approx(0.6666667)
    printed = thesis_score_steps(HAND_UAV_POS, HAND_UAV_VEL, HAND_TARGET, v_max=10.0, variant="printed")
    np.testing.assert_allclose(printed, [0.35, 0.54, 0.5])
    assert thesis_score(HAND_UAV_POS, HAND_UAV_VEL, HAND_TARGET, v_max=10.0,
                        variant="printed") == pytest.approx(0.4633333)


def test_energy_of_a_constant_speed_straight_leg():
    """v_max 10, u_max 5: t_stp = 2 s, d_dec = 10 m; r_tgt 10 m; d_k = 100 - 8 t_k."""
    t, uav_pos, uav_vel, target_pos = _straight_leg()
    e = thesis_energy(uav_pos, uav_vel, target_pos, v_max=10.0, u_max=5.0, r_tgt=10.0)
    d = 100.0 - 8.0 * t
    cruise = d - 10.0 - 10.0  # all positive on this leg (d >= 64 m)
    np.testing.assert_allclose(e.e_vmax, 50.0)
    np.testing.assert_allclose(e.e_dec, 50.0)
    np.testing.assert_allclose(e.e_trv, 5.0 * cruise)
    np.testing.assert_allclose(e.e_tgt, 50.0)
    np.testing.assert_allclose(e.e_step, 150.0 + 5.0 * cruise)
    np.testing.assert_allclose(e.t_tot, 2.0 + d / 8.0 + cruise / 10.0)
    assert e.total == pytest.approx(np.sum(150.0 + 5.0 * cruise))
    assert e.mean == pytest.approx(e.total / t.size)


def test_energy_cruise_term_vanishes_inside_the_braking_distance():
    _, uav_pos, uav_vel, target_pos = _straight_leg(d0=15.0, speed=1.0, steps=3)
    e = thesis_energy(uav_pos, uav_vel, target_pos, v_max=10.0, u_max=5.0, r_tgt=10.0)
    np.testing.assert_array_equal(e.e_trv, 0.0)  # d_rem - d_dec - r_tgt < 0: no cruise (5.33b)
    np.testing.assert_allclose(e.e_step, 150.0)


def test_energy_grows_with_the_distance_kept():
    """Staying farther from the target costs more, by u_max per metre per sample."""
    _, uav_pos, uav_vel, target_pos = _straight_leg()
    near = thesis_energy(uav_pos, uav_vel, target_pos, v_max=10.0, u_max=5.0)
    far = thesis_energy(uav_pos, uav_vel, target_pos + [30.0, 0.0, 0.0], v_max=10.0, u_max=5.0)
    assert far.total - near.total == pytest.approx(5.0 * 30.0 * uav_pos.shape[0])


def test_score_at_constant_distance_is_the_speed_utilisation():
    """Circling a hovering target at a constant 50 m and 8 m/s, v_max 10: every step scores 0.8."""
    t = np.linspace(0.0, 30.0, 301)
    omega = 8.0 / 50.0
    uav_pos = np.column_stack([50 * np.cos(omega * t), 50 * np.sin(omega * t), np.zeros_like(t)])
    uav_vel = np.column_stack([-8 * np.sin(omega * t), 8 * np.cos(omega * t), np.zeros_like(t)])
    target = np.zeros_like(uav_pos)
    for variant in ("text", "printed"):
        assert thesis_score(uav_pos, uav_vel, target, v_max=10.0, variant=variant) == pytest.approx(0.8)


def test_score_steps_by_hand():
    """d: 100 -> 90 (closing), 90 -> 99 (opening by 10 %), 99 -> 99; speeds 10, 5, 12 with v_max 10."""
    uav_pos = np.array([[0.0, 0, 0], [10.0, 0, 0], [1.0, 0, 0], [1.0, 0, 0]])
    uav_vel = np.array([[10.0, 0, 0], [10.0, 0, 0], [5.0, 0, 0], [12.0, 0, 0]])
    target = np.tile([100.0, 0.0, 0.0], (4, 1))
    text = thesis_score_steps(uav_pos, uav_vel, target, v_max=10.0)
    np.testing.assert_allclose(text, [1.0 * 1.0, 0.9 * 0.5, 1.0 * 1.0])
    printed = thesis_score_steps(uav_pos, uav_vel, target, v_max=10.0, variant="printed")
    np.testing.assert_allclose(printed, [0.9 * 1.0, 1.0 * 0.5, 1.0 * 1.0])  # rewards opening: the misprint
    score = thesis_score(uav_pos, uav_vel, target, v_max=10.0)
    assert score == pytest.approx((1.0 + 0.45 + 1.0) / 3)
    assert 0.0 <= score <= 1.0


def test_score_stays_in_the_unit_interval(rng):
    uav_pos, uav_vel, target = rng.normal(0, 30, (50, 3)), rng.normal(0, 15, (50, 3)), rng.normal(0, 30, (50, 3))
    steps = thesis_score_steps(uav_pos, uav_vel, target, v_max=10.0)
    assert steps.shape == (49,)
    assert np.all((0.0 <= steps) & (steps <= 1.0))
    assert steps.min() < 0.5  # the random ranges open fast somewhere: not a constant


def test_wind_score_over_the_window():
    t, uav_pos, uav_vel, target_pos = _straight_leg(speed=8.0, d0=100.0, dt=0.5, steps=9)
    ratio = (100.0 - 8.0 * t) / 8.0
    assert wind_score(t, uav_pos, uav_vel, target_pos) == pytest.approx(ratio.mean())
    in_window = (t >= 1.0) & (t <= 3.0)
    assert wind_score(t, uav_pos, uav_vel, target_pos, window=(1.0, 3.0)) == pytest.approx(ratio[in_window].mean())


def test_relative_distance():
    np.testing.assert_allclose(relative_distance([[0, 0, 0], [1, 1, 1]], [[3, 4, 0], [1, 1, 1]]), [5.0, 0.0])


@pytest.mark.parametrize(("call", "field"), [
    (lambda a: thesis_energy(a, a, a, v_max=0.0, u_max=5.0), "v_max"),
    (lambda a: thesis_energy(a, a, a, v_max=10.0, u_max=-1.0), "u_max"),
    (lambda a: thesis_energy(a, a, a, v_max=10.0, u_max=5.0, r_tgt=-1.0), "r_tgt"),
    (lambda a: thesis_energy(a, a[:2], a, v_max=10.0, u_max=5.0), "uav_vel"),
    (lambda a: thesis_score(a, a, a[:, 0], v_max=10.0), "target_pos"),
    (lambda a: thesis_score(a, a, a, v_max=10.0, variant="best"), "variant"),
    (lambda a: thesis_score(a[:1], a[:1], a[:1], v_max=10.0), "uav_pos"),
    (lambda a: wind_score(np.arange(4.0), a, a, a, window=(5.0, 2.0)), "window"),
    (lambda a: wind_score(np.arange(4.0), a, a, a, window=(10.0, 20.0)), "window"),
    (lambda a: wind_score(np.arange(3.0), a, a, a), "t"),
])
def test_invalid_inputs_name_the_argument(call, field):
    arrays = np.ones((4, 3))
    with pytest.raises(ValueError, match=rf"^{field}: ") as info:
        call(arrays)
    assert "\n" not in str(info.value)


# ------------------------------------------------------------------ the pursuit of 5.8 (ch5 metrics)
def test_undulations_by_hand():
    """Ranges 20, 18, 24, 22, 17, 19, 26, 20, 30 m with a 5 m hysteresis: the low 18 rises to 24 (+6, armed),
    falls to 17 (24 - 7, one); from the low 17 rises to 26 (+9, armed), falls to 20 (26 - 6, two); rises to 30
    (+10, armed) but never falls back: two undulations. A 10 m hysteresis sees none: no rise of 10 m from a
    low is followed by a fall of 10 m. NaN samples are skipped."""
    d = np.array([20.0, 18.0, 24.0, 22.0, np.nan, 17.0, 19.0, 26.0, 20.0, 30.0])
    assert undulations(d, 5.0) == 2
    assert undulations(d, 10.0) == 0
    assert undulations(np.array([10.0, 15.0, 10.0]), 5.0) == 1  # the bounds count (>=, <=)


def test_pursuit_stats_by_hand():
    """Three samples: UAV at heights 20, 12, 15 m over a target at 0, 4, 6 m (heights above 20, 8, 9 m: least
    8); speeds |(6, 8, 0)| = 10, |(5, 0, 0)| = 5, |(0, 3, 4)| = 5 m/s (largest 10); it descends 20 - 12 = 8 m
    and climbs back 15 - 12 = 3 m: dip min(8, 3) = 3 m; the target only climbs (no descent); in the camera
    cone at samples 0 and 2, of which the steps 0 .. T-2 = 0, 1 count sample 0: half of them. Ranges 20, 8,
    9 m: one fall but no rise and fall of 5 m."""
    t = np.array([0.0, 1.0, 2.0])
    x_a = np.array([[0.0, 0.0, 20.0], [0.0, 0.0, 12.0], [0.0, 0.0, 15.0]])
    v_a = np.array([[6.0, 8.0, 0.0], [5.0, 0.0, 0.0], [0.0, 3.0, 4.0]])
    x_q = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 4.0], [0.0, 0.0, 6.0]])
    m = pursuit_stats(t, x_a, v_a, x_q, np.array([True, False, True]))
    assert m == pytest.approx({"speed_max": 10.0, "frac_in_fov": 0.5, "height_above_min": 8.0, "alt_dip": 3.0,
                               "target_descent": 0.0, "dist_undulations": 0.0})
    # a target that climbs to 6 m, then sinks to 4 m and 5 m, has descended 2 m below its peak
    sinking = x_q[[0, 2, 1, 1]] + np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    assert pursuit_stats(np.arange(4.0), x_a[[0, 1, 2, 2]], v_a[[0, 1, 2, 2]], sinking,
                         np.ones(4, bool))["target_descent"] == pytest.approx(2.0)
    # a UAV that only climbs has no dip
    climb = x_a[[1, 2, 0]]  # 12, 15, 20 m
    assert pursuit_stats(t, climb, v_a, x_q, np.ones(3, bool))["alt_dip"] == 0.0
