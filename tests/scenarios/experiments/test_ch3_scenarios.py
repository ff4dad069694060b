"""Chapter 3 in closed loop: the min-max pursuer and the smart evader in the engine (thesis 3.5).

Fast tests run the ``--quick`` forms, the first seconds of a scenario
(``duration=...``) or, where cheap, the whole scenario; the full 300 s runs
are marked slow. Limits are checked on the logged,
applied accelerations, from the definitions (3.9)-(3.11), not from the
controllers' own bookkeeping.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from chase.models.fixed_wing import FixedWing
from chase.models.params import FixedWingParams, GroundTargetParams
from chase.ocp.minmax.evader import EvaderMaximiser, EvaderParams
from chase.ocp.minmax.tracker import MinMaxTracker, TrackerParams
from chase.scenarios.analysis.ch3_4.metrics import horizontal_distance
from chase.scenarios.analysis.extensions import extra_metrics
from chase.scenarios.config.build import build_loop, run_scenario
from chase.scenarios.config.scenario import load_scenario
from chase.scenarios.evaders.params import SmartEvaderParams
from chase.scenarios.evaders.smart import SmartEvader
from chase.scenarios.pursuers.minmax import MinMaxPursuer
from chase.scenarios.pursuers.params import MinMaxPursuerParams
from chase.solvers.observation import Observation

TOL = 1e-9
G = 9.81


def _run(name: str, *overrides: str, quick: bool = False):
    scenario = load_scenario(name, list(overrides), quick=quick)
    result = run_scenario(scenario)
    return scenario, result, extra_metrics(scenario, result)


def _normal_accel(result, i: int) -> tuple[np.ndarray, np.ndarray]:
    """Applied normal acceleration (m/s^2) and planar speed (m/s) of UAV ``i`` on each step."""
    v, u = result.uav_vel[:-1, i], result.uav_acc[:-1, i]
    s = np.hypot(v[:, 0], v[:, 1])
    return (v[:, 0] * u[:, 1] - v[:, 1] * u[:, 0]) / s, s


def _check_envelope(result, i: int, p: FixedWingParams) -> None:
    """Speed band and heading-frame box at every sample/step (3.9a-c)."""
    speed = np.hypot(result.uav_vel[:, i, 0], result.uav_vel[:, i, 1])
    assert np.all(speed >= p.v_min - 1e-6) and np.all(speed <= p.v_max + 1e-6)
    v, u = result.uav_vel[:-1, i], result.uav_acc[:-1, i]
    s = np.hypot(v[:, 0], v[:, 1])
    a_t = (v[:, 0] * u[:, 0] + v[:, 1] * u[:, 1]) / s
    a_n, _ = _normal_accel(result, i)
    assert np.all(a_t >= p.ux[0] - 1e-9) and np.all(a_t <= p.ux[1] + 1e-9)
    assert np.all(a_n >= p.uy[0] - 1e-9) and np.all(a_n <= p.uy[1] + 1e-9)


# ---------------------------------------------------------------------- the controllers as adapters
def _observation(p_a, v_a, p_g, v_g) -> Observation:
    return Observation(0.0, 0, np.array([p_a]), np.array([v_a]), np.array([p_g]), np.array([v_g]),
                       np.array([True]))


def test_planar_pursuer_flies_the_trackers_answer_and_levels_with_no_law():
    air = FixedWingParams(v_min=10.0, v_max=20.0, ux=(-5.0, 6.0), uy=(-5.0, 5.0), uz=(-0.5, 0.5), r_min=100.0)
    pursuer = MinMaxPursuer(MinMaxPursuerParams(v_gmax=10.7), FixedWing(air), dt_ctrl=0.5)
    obs = _observation([4000.0, 1000.0, 500.0], [-14.0, -3.0, 0.2], [0.0, 0.0, 50.0], [10.0, 2.0, 0.0])
    tracker = pursuer.tracker
    sol = pursuer.solve(obs)
    direct = MinMaxTracker(TrackerParams(v_gmax=10.7, uav=FixedWingParams(dim=2, v_min=10.0, v_max=20.0,
                                                                         ux=(-5.0, 6.0), uy=(-5.0, 5.0),
                                                                         r_min=100.0)))
    ref = direct.solve([4000.0, 1000.0], [-14.0, -3.0], [0.0, 0.0], [10.0, 2.0])
    assert sol.success and np.allclose(sol.u[:2], ref.u, atol=1e-6) and sol.cost == pytest.approx(ref.cost, rel=1e-9)
    assert sol.u[2] == pytest.approx(-0.2 / 0.5)  # deadbeat levelling of v_z = 0.2 m/s over dt_ctrl = 0.5 s
    assert pursuer.plan_dt == 2.0  # the prediction interval, apart from dt_ctrl
    pursuer.solve(obs)
    assert pursuer.tracker is tracker  # built once, at construction, and kept across solves


def test_pursuer_takes_adaptive_bounds():
    """The adapted band is planned with (the 2 s prediction's speed) and flown (the command over dt_ctrl)."""
    air = FixedWingParams(v_min=10.0, v_max=20.0, ux=(-5.0, 6.0), uy=(-5.0, 5.0), r_min=100.0)
    pursuer = MinMaxPursuer(MinMaxPursuerParams(v_gmax=10.0), FixedWing(air), dt_ctrl=0.5)
    obs = _observation([0.0, 0.0, 100.0], [19.0, 0.0, 0.0], [2000.0, 0.0, 0.0], [10.0, 0.0, 0.0])
    free = pursuer.solve(obs)
    capped = pursuer.solve(obs, bounds={"v_max": 15.0, "u_ap": np.zeros(3)})
    assert "u_tracker" not in free.extra
    assert np.hypot(*(np.array([19.0, 0.0]) + free.u[:2] * 2.0)) == pytest.approx(20.0, abs=1e-5)
    planned = capped.extra["u_tracker"]
    assert np.hypot(*(np.array([19.0, 0.0]) + planned[:2] * 2.0)) == pytest.approx(15.0, abs=1e-5)
    # flown: 15 m/s is 8 m/s^2 of braking away over 0.5 s, the box gives 5
    np.testing.assert_allclose(capped.u[:2], [-5.0, 0.0], atol=1e-9)


def test_smart_evader_flies_the_maximisers_answer():
    target = GroundTargetParams(v_gmax=16.7, ax=(-2.0, 4.0), ay=(-2.0, 2.0))
    evader = SmartEvader(SmartEvaderParams(v_amax=40.0), target)
    evader.reset(np.random.default_rng(0))
    a = evader(0.0, np.array([50.0, -50.0, 50.0]), np.array([5.0, 1.0, 0.0]),
               np.array([[2000.0, -2000.0, 500.0]]), np.array([[-21.0, 21.0, 0.0]]))
    ref = EvaderMaximiser(EvaderParams(v_amax=40.0, target=target)).solve(
        [2000.0, -2000.0], [-21.0, 21.0], [50.0, -50.0], [5.0, 1.0])
    assert a.shape == (3,) and a[2] == 0.0 and np.allclose(a[:2], ref.u, atol=1e-5)
    assert np.array_equal(evader(0.0, np.zeros(3), np.zeros(3), np.zeros((0, 3)), np.zeros((0, 3))), np.zeros(3))
    sampled = SmartEvader(SmartEvaderParams(v_amax=40.0, backend="sampling"), target)
    sampled.reset(np.random.default_rng(0))
    b = sampled(0.0, np.array([50.0, -50.0, 50.0]), np.array([5.0, 1.0, 0.0]),
                np.array([[2000.0, -2000.0, 500.0]]), np.array([[-21.0, 21.0, 0.0]]))
    stage = EvaderMaximiser(EvaderParams(v_amax=40.0, target=target)).stage
    p = stage.parameters([2000.0, -2000.0], [-21.0, 21.0], [50.0, -50.0], [5.0, 1.0])
    assert 0.99 * ref.cost <= float(stage.best_response(b[:2], p)[0]) <= ref.cost * (1 + 1e-6)


@pytest.mark.parametrize("override, message", [
    ("uav.controller.altitude.tau=1.0", "uav.controller.altitude.tau: not a parameter of law 'none'"),
    ("uav.controller.altitude={law = 'option1'}", "uav.controller.altitude.z_d: law 'option1' needs z_d or h_d"),
    ("uav.controller.altitude={law = 'option2', z_d = 300.0, h_d = 100.0}", "give either z_d"),
    ("uav.controller.backend=ipopt", "uav.controller.backend: must be one of 'opti', 'sampling'"),
    ("uav.controller.n_sam=0", "uav.controller.n_sam: must be an integer >= 1"),
    ("uav.controller.altitude={law = 'option1', z_d = 300.0, sigma_max = 2.0}", "sigma_max"),
])
def test_bad_controller_tables_name_their_key(override, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")) as info:
        load_scenario("ch3-zigzag", [override])
    assert "\n" not in str(info.value)


# ---------------------------------------------------------------------- 3.5.1 bank angle and turn rate
def _bank_and_turn(result, i: int) -> tuple[float, float]:
    a_n, s = _normal_accel(result, i)
    return float(np.max(np.abs(np.arctan(a_n / G)))), float(np.max(np.abs(a_n / s)))


@pytest.mark.parametrize("quick", [pytest.param(True, id="quick"),
                                   pytest.param(False, id="full", marks=pytest.mark.slow)])
def test_constraints_bank_and_turn_rate_hold_only_with_the_limits(quick):
    scenario, result, m = _run("ch3-constraints", quick=quick)
    free, limited = scenario.uav[0].params, scenario.uav[1].params
    assert free.bank_max is None and free.turn_rate_max is None and limited.turn_rate_max == 0.75
    bank_free, turn_free = _bank_and_turn(result, 0)
    bank_lim, turn_lim = _bank_and_turn(result, 1)
    assert bank_lim <= math.pi / 4 + TOL and turn_lim <= 0.75 + TOL
    assert bank_free > math.pi / 4 + 0.05 and turn_free > 0.75 + 0.1
    assert m["uav0.bank_max"] == pytest.approx(bank_free) and m["uav1.turn_rate_max"] == pytest.approx(turn_lim)
    for i, p in enumerate((free, limited)):
        _check_envelope(result, i, p)
    assert result.stats[0].safe_hold == 0 and result.stats[1].safe_hold == 0


# ---------------------------------------------------------------------- 3.5.2-3.5.3 staying close
def test_straight_first_20_s_close_at_top_speed_within_the_envelope():
    scenario, result, _ = _run("ch3-straight", "duration=20.0")  # the quick form (200 s) passes the target
    d = horizontal_distance(result, 0)
    closing = (d[0] - d[-1]) / (result.t[-1] - result.t[0])
    assert closing > 29.0  # UAV (20 m/s) and target (10.7 m/s) head for each other: at most 30.7 m/s
    assert np.all(np.diff(d) < 0)
    _check_envelope(result, 0, scenario.uav[0].params)
    assert np.all(result.uav_pos[:, 0, 2] == 500.0)  # altitude law "none": level flight


@pytest.mark.slow
def test_straight_stays_within_400_m_after_closing_to_300_m():
    _, result, m = _run("ch3-straight")
    assert 100.0 < m["t_first_horiz_300"] < 200.0
    assert m["horiz_dist_max_after_300"] <= 400.0
    k = int(np.flatnonzero(horizontal_distance(result, 0) <= 300.0)[0])
    assert np.all(horizontal_distance(result, 0)[k:] <= 400.0)


def test_zigzag_stays_within_400_m_after_closing_to_300_m():
    scenario, result, m = _run("ch3-zigzag")
    d = horizontal_distance(result, 0)
    k = int(np.flatnonzero(d <= 300.0)[0])
    assert m["t_first_horiz_300"] == result.t[k]
    assert np.all(d[k:] <= 400.0) and m["horiz_dist_max_after_300"] <= 400.0
    _check_envelope(result, 0, scenario.uav[0].params)
    a_n, s = _normal_accel(result, 0)
    assert np.all(np.abs(a_n) <= s**2 / 200.0 + 1e-9)  # r_min = 200 m (3.9e)
    target_lateral = result.target_acc[:-1, 0, 1]
    assert np.max(target_lateral) > 0.5 and np.min(target_lateral) < -0.5  # the target did zig and zag


# ---------------------------------------------------------------------- 3.5.4 smart evader vs zig-zag
def test_evasive_first_20_s_smart_evader_flees_at_full_speed():
    _, result, m = _run("ch3-evasive-3d", "duration=20.0")  # the quick form (200 s) runs into the engagement
    v_g = result.target_vel[-1, 0, :2]
    away = result.target_pos[-1, 0, :2] - result.uav_pos[-1, 0, :2]
    assert np.hypot(*v_g) == pytest.approx(16.7, abs=0.05)
    assert v_g @ away / (np.linalg.norm(v_g) * np.linalg.norm(away)) > 0.99
    height = result.uav_pos[:, 0, 2] - result.target_pos[:, 0, 2]
    assert np.all(np.abs(height - 450.0) <= 20.0) and m["uav0.band_kept"] == 1.0  # Option 1 holds 450 m
    assert result.target_pos[-1, 0, 2] > 50.5  # the smart target drove up the terrain's hill


@pytest.mark.slow
def test_evasive_smart_evader_increases_the_mean_distance_over_a_zigzag_of_equal_speed():
    _, result, m = _run("ch3-evasive-3d")
    smart, zigzag = m["uav0.horiz_dist_mean"], m["uav1.horiz_dist_mean"]
    assert smart > 1.3 * zigzag
    assert m["uav0.horiz_dist_mean_after_300"] > 1.3 * m["uav1.horiz_dist_mean_after_300"]
    speeds = np.hypot(result.target_vel[:, :, 0], result.target_vel[:, :, 1])
    assert speeds.max() <= 16.7 + 1e-6


def test_sampling_backend_runs_the_same_scenario():
    _, result, _ = _run("ch3-zigzag", "uav.controller.backend=sampling", "duration=10.0")
    opti_scenario = load_scenario("ch3-zigzag", ["duration=10.0"])
    opti = build_loop(opti_scenario).run()
    assert result.stats[0].failures == 0
    assert np.allclose(result.uav_pos[-1, 0], opti.uav_pos[-1, 0], atol=2.0)  # within 2 m after 10 s
