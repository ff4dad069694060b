"""Chapter 7 mission: decision score (7.1)-(7.6), neutralisation rules, projectile, falling targets."""
from __future__ import annotations

import math

import numpy as np
import pytest

from chase.models import AgileTarget, AgileTargetParams, FixedWing, FixedWingParams, zoh_matrices
from chase.models.params import ProjectileParams
from chase.models.projectile import launch, simulate_engagement
from chase.scenarios.evaders.intruder import Intruder, IntruderParams
from chase.scenarios.mission import (
    Mission,
    MissionParams,
    NetProjectile,
    ballistic_fall,
    decision_scores,
    select_target,
)

HAND = MissionParams(facility=(0.0, 0.0, 0.0), d_eng=10.0, d_fo=100.0, t_fo=20.0, w_d=0.5, w_f=0.3, w_t=0.2)
HAND_UAV = np.array([30.0, 40.0, 10.0])
HAND_POS = np.array([[30.0, 40.0, 0.0], [0.0, 0.0, 60.0], [6.0, 8.0, 0.0]])
HAND_VEL = np.array([[0.0, 5.0, 0.0], [3.0, 4.0, 0.0], [0.0, 0.0, 0.0]])
# S = w_d d / d_eng + w_f d_f / d_fo + w_t (d_f / |v|) / t_fo, by hand; target 2 hovers (speed floor 0.1).
HAND_SCORES = [
    0.5 * 10.0 / 10.0 + 0.3 * 50.0 / 100.0 + 0.2 * (50.0 / 5.0) / 20.0,
    0.5 * math.sqrt(5000.0) / 10.0 + 0.3 * 60.0 / 100.0 + 0.2 * (60.0 / 5.0) / 20.0,
    0.5 * math.sqrt(1700.0) / 10.0 + 0.3 * 10.0 / 100.0 + 0.2 * (10.0 / 0.1) / 20.0,
]


def _states(pos: np.ndarray, vel: np.ndarray) -> np.ndarray:
    return np.hstack([pos, vel])


def test_scores_match_the_hand_computation_and_the_argmin_is_tracked():
    s = decision_scores(HAND_UAV, HAND_POS, HAND_VEL, HAND)
    np.testing.assert_allclose(s, HAND_SCORES, rtol=1e-12)
    assert select_target(s) == 0
    masked = decision_scores(HAND_UAV, HAND_POS, HAND_VEL, HAND, active=[False, True, True])
    assert masked[0] == np.inf and select_target(masked) == 2
    assert select_target([np.inf, np.inf]) is None


def test_after_a_neutralisation_the_next_selection_excludes_it():
    mission = Mission(HAND, 3)
    uav = np.concatenate([HAND_POS[0] + [0.0, 0.0, 1.5], [0.0, 5.0, 0.0]])  # 1.5 m from target 0: captured
    selected, events = mission.update(0.0, uav, _states(HAND_POS, HAND_VEL))
    assert [(e.kind, e.target, e.detail) for e in events] == [
        ("select", 0, ""), ("neutralised", 0, "capture"), ("select", 2, "")]
    assert selected == 2 and events[2].scores[0] == np.inf
    expected = decision_scores(uav[:3], HAND_POS, HAND_VEL, HAND, active=[False, True, True])
    np.testing.assert_allclose(events[2].scores, expected)
    np.testing.assert_array_equal(mission.active, [False, True, True])
    np.testing.assert_array_equal(mission.tracked_mask, [False, False, True])


def _dwell_mission() -> Mission:
    return Mission(MissionParams(facility=(0.0, 1000.0, 0.0), rules=("dwell",)), 1)


def test_dwell_rule_triggers_exactly_after_five_seconds_inside_d_eng():
    mission = _dwell_mission()
    target = np.array([[0.0, 0.0, 20.0, 0.0, 0.0, 0.0]])
    uav = np.array([0.0, -15.0, 20.0, 0.0, 10.0, 0.0])  # 15 m < d_eng = 20 m
    for k in range(51):
        t = k * 0.1
        _, events = mission.update(t, uav, target)
        neutralised = [e for e in events if e.kind == "neutralised"]
        if k < 50:
            assert not neutralised, f"neutralised early at t = {t:.1f} s"
    assert neutralised and neutralised[0].detail == "dwell" and neutralised[0].t == pytest.approx(5.0)
    assert mission.done and mission.events[-1].kind == "complete"


def test_dwell_timer_resets_when_the_uav_leaves_d_eng():
    mission = _dwell_mission()
    target = np.array([[0.0, 0.0, 20.0, 0.0, 0.0, 0.0]])
    inside, outside = np.array([0.0, -15.0, 20.0, 0.0, 10.0, 0.0]), np.array([0.0, -25.0, 20.0, 0.0, 10.0, 0.0])
    times = []
    for k in range(120):
        t = k * 0.1
        uav = outside if 40 <= k < 42 else inside  # inside 0-3.9 s, out at 4.0-4.1 s, back from 4.2 s
        _, events = mission.update(t, uav, target)
        times += [e.t for e in events if e.kind == "neutralised"]
    assert times == [pytest.approx(4.2 + 5.0)]


def test_an_intruder_at_the_facility_leaves_the_mission_and_selection_moves_on():
    params = MissionParams(facility=(0.0, 0.0, 0.0), rules=("capture",))
    mission = Mission(params, 2)
    uav = np.array([100.0, 0.0, 0.0, 10.0, 0.0, 0.0])
    near = np.array([[0.0, 3.0, 0.0, 0.0, -1.0, 0.0], [50.0, 50.0, 0.0, 0.0, -1.0, 0.0]])
    selected, events = mission.update(0.0, uav, near)
    assert [(e.kind, e.target) for e in events] == [("reached_facility", 0), ("select", 1)]
    assert selected == 1 and not mission.neutralised.any() and mission.reached[0]


# ---------------------------------------------------------------- closed loop, 7.6.1 starts
UAV0 = np.array([30.0, 10.0, 20.0, 5.0, 3.0, 2.0])
TARGETS0 = np.array([[15.0, 30.0, 40.0, 2.0, 1.0, 2.0],
                     [20.0, 60.0, 20.0, 2.0, 1.0, 2.0],
                     [50.0, 60.0, 40.0, 2.0, 1.0, 2.0]])
# 7.6.1's UAV inputs [2, 2, 2] and intruder inputs [1.5, 2, 1] read as acceleration limits; ch7's 5-15 m/s band.
UAV_PARAMS = FixedWingParams(v_min=5.0, v_max=15.0, ux=(-2.0, 2.0), uy=(-2.0, 2.0), uz=(-2.0, 2.0), r_min=10.0)
TARGET_PARAMS = AgileTargetParams(a_min=(-1.5, -2.0, -1.0), a_max=(1.5, 2.0, 1.0), v_max=5.0)


def _pursuit(uav: FixedWing, x_u: np.ndarray, x_q: np.ndarray, dt: float) -> np.ndarray:
    """Velocity-matching pursuit: ``v_des = v_q + k (p_q - p_u)`` capped at v_max, held with tau = 1 s."""
    v_des = x_q[3:] + 0.5 * (x_q[:3] - x_u[:3])
    speed = float(np.linalg.norm(v_des))
    if speed > UAV_PARAMS.v_max:
        v_des *= UAV_PARAMS.v_max / speed
    return uav.saturate(x_u[3:], v_des - x_u[3:], dt)


def _closed_loop(params: MissionParams, dt: float = 0.1, t_max: float = 150.0):
    uav, plant = FixedWing(UAV_PARAMS), AgileTarget(TARGET_PARAMS)
    behaviour = Intruder(IntruderParams(facility=params.facility))
    F, G = zoh_matrices(3, dt)
    mission = Mission(params, len(TARGETS0))
    x_u, x_q = UAV0.copy(), TARGETS0.copy()
    snapshots = {}
    for k in range(int(round(t_max / dt)) + 1):
        t = k * dt
        selected, events = mission.update(t, x_u, x_q)
        snapshots[round(t, 6)] = (x_u.copy(), x_q.copy())
        if mission.done:
            break
        nxt = x_q.copy()
        for i in range(len(x_q)):
            if mission.neutralised[i]:
                nxt[i] = ballistic_fall(x_q[i], dt)
            elif mission.active[i]:
                a = behaviour(t, x_q[i, :3], x_q[i, 3:], x_u[None, :3], x_u[None, 3:])
                nxt[i] = F @ x_q[i] + G @ plant.saturate(x_q[i, 3:], a, dt)
        x_u = F @ x_u + G @ _pursuit(uav, x_u, x_q[selected], dt)
        x_q = nxt
    return mission, snapshots


def test_closed_loop_neutralises_all_three_in_decision_score_order():
    params = MissionParams()
    mission, snapshots = _closed_loop(params)
    kinds = [e.kind for e in mission.events]
    assert mission.done and "reached_facility" not in kinds and kinds[-1] == "complete"
    selections = [e for e in mission.events if e.kind == "select"]
    neutralised = [e.target for e in mission.events if e.kind == "neutralised"]
    assert sorted(neutralised) == [0, 1, 2]
    assert neutralised == [e.target for e in selections]
    remaining = np.ones(3, dtype=bool)
    for e in selections:
        x_u, x_q = snapshots[round(e.t, 6)]
        # The score of (7.5), recomputed from the logged states, independently of the mission module.
        d = np.linalg.norm(x_q[:, :3] - x_u[:3], axis=1)
        d_f = np.linalg.norm(x_q[:, :3] - np.array(params.facility), axis=1)
        t_f = d_f / np.maximum(np.linalg.norm(x_q[:, 3:], axis=1), params.speed_floor)
        s = (d / params.d_eng + d_f / params.d_fo + t_f / params.t_fo) / 3.0
        s[~remaining] = np.inf
        np.testing.assert_allclose(e.scores, s, rtol=1e-12)
        assert e.target == int(np.argmin(s))
        remaining[e.target] = False
    assert neutralised == [0, 1, 2]  # the thesis' order (7.6.2) falls out of the score at these starts
    # Neutralised targets fell to the ground.
    _, x_q_end = snapshots[max(snapshots)]
    assert x_q_end[neutralised[0], 2] == 0.0


def test_closed_loop_with_the_net_projectile():
    mission, snapshots = _closed_loop(MissionParams(rules=("projectile",)))
    launches = [e for e in mission.events if e.kind == "launch"]
    nets = [e.target for e in mission.events if e.kind == "neutralised"]
    assert sorted(nets) == [0, 1, 2] and all(e.detail == "net" for e in mission.events if e.kind == "neutralised")
    for e in launches:
        x_u, x_q = snapshots[round(e.t, 6)]
        assert np.linalg.norm(x_q[e.target, :3] - x_u[:3]) <= 50.0


# ---------------------------------------------------------------- projectile inside the mission
def _target(t: float) -> np.ndarray:
    """A 3 m/s crossing target."""
    return np.array([60.0 + 3.0 * t, 0.0, 30.0, 3.0, 0.0, 0.0])


def test_projectile_is_launched_within_50_m_and_its_net_deploys_within_2_m():
    params = MissionParams(facility=(0.0, 500.0, 0.0), rules=("projectile",))
    mission = Mission(params, 1)
    dt, launched_at, net_at = 0.1, None, None
    for k in range(200):
        t = k * dt
        uav = np.array([-40.0 + 10.0 * t, -5.0, 25.0, 10.0, 0.0, 0.0])  # closing at 7 m/s from 100 m
        _, events = mission.update(t, uav, _target(t)[None])
        d = np.linalg.norm(_target(t)[:3] - uav[:3])
        for e in events:
            if e.kind == "launch":
                launched_at = t
                assert d <= 50.0 and e.distance == pytest.approx(d)
                assert np.linalg.norm(_target(t - dt)[:3] - (uav[:3] - [10.0 * dt, 0.0, 0.0])) > 50.0
            if e.kind == "neutralised":
                assert e.detail == "net" and e.distance <= params.projectile.capture_radius
                net_at = t
        if net_at is not None:
            break
    assert launched_at is not None and net_at is not None and net_at - launched_at < 5.0


def test_net_projectile_agrees_with_simulate_engagement():
    params = ProjectileParams()
    uav = np.array([20.0, -5.0, 25.0, 10.0, 0.0, 0.0])
    x_p0 = launch(uav[:3], uav[3:], _target(0.0)[:3], params, _target(0.0)[3:])
    reference = simulate_engagement(x_p0, _target, params, dt=0.02)
    net = NetProjectile(params, dt_max=0.02, flight_time_max=20.0, open_time=1.0)
    net.launch(uav, _target(0.0))
    t, outcome = 0.0, "in_flight"
    while outcome == "in_flight":
        outcome = net.advance(_target(t), _target(t + 0.1), 0.1)
        t += 0.1
    assert reference.success and outcome == "net" and net.range <= 2.0
    assert reference.time_to_intercept <= t <= reference.time_to_intercept + 0.1 + 1e-9


def test_a_projectile_that_cannot_catch_its_target_misses_and_the_next_waits_the_reload():
    params = MissionParams(facility=(0.0, 5000.0, 0.0), rules=("projectile",), reload_time=2.0)
    mission = Mission(params, 1)
    kinds = []
    for k in range(100):
        t = k * 0.1
        target = np.array([[40.0 + 30.0 * t, 0.0, 20.0, 30.0, 0.0, 0.0]])  # 30 m/s, faster than v_pmax
        uav = np.array([30.0 * t, 0.0, 20.0, 30.0, 0.0, 0.0])  # keeps 40 m behind
        _, events = mission.update(t, uav, target)
        kinds += [(e.kind, round(e.t, 6)) for e in events if e.kind in ("launch", "miss")]
    assert kinds[0] == ("launch", 0.0) and kinds[1][0] == "miss"
    assert kinds[2] == ("launch", pytest.approx(kinds[1][1] + 2.0))
    assert not mission.neutralised.any()


# ---------------------------------------------------------------- falling
def test_ballistic_fall_is_exact_and_stops_on_the_ground():
    x = np.array([0.0, 0.0, 20.0, 1.0, 0.0, 0.0])
    np.testing.assert_allclose(ballistic_fall(x, 1.0), [1.0, 0.0, 20.0 - 9.81 / 2, 1.0, 0.0, -9.81])
    s = math.sqrt(2 * 20.0 / 9.81)
    np.testing.assert_allclose(ballistic_fall(x, 10.0), [s, 0.0, 0.0, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(ballistic_fall(ballistic_fall(x, 10.0), 1.0), ballistic_fall(x, 10.0))


# ---------------------------------------------------------------- validation
@pytest.mark.parametrize("field, value", [
    ("facility", (1.0, 2.0)),
    ("d_eng", 0.0),
    ("d_fo", -1.0),
    ("t_fo", float("inf")),
    ("w_d", -0.1),
    ("w_f", "heavy"),
    ("speed_floor", 0.0),
    ("dwell_time", -5.0),
    ("capture_radius", 0.0),
    ("facility_radius", -1.0),
    ("rules", ("dwell", "laser")),
    ("rules", ()),
    ("rules", ("capture", "capture")),
    ("projectile", {"u_pmax": 10.0}),
    ("projectile_dt", 0.0),
    ("reload_time", -1.0),
    ("flight_time_max", 0.0),
    ("open_time", 0.0),
])
def test_invalid_parameters_are_rejected_naming_the_field(field, value):
    with pytest.raises(ValueError, match=f"^{field}: ") as info:
        MissionParams(**{field: value})
    assert "\n" not in str(info.value)


def test_all_zero_weights_are_rejected():
    with pytest.raises(ValueError, match="^w_d: "):
        MissionParams(w_d=0.0, w_f=0.0, w_t=0.0)


@pytest.mark.parametrize("t, uav, targets, field", [
    (float("nan"), np.zeros(6), np.zeros((2, 6)), "t"),
    (0.0, np.zeros(5), np.zeros((2, 6)), "uav_state"),
    (0.0, np.zeros(6), np.zeros((3, 6)), "target_states"),
])
def test_invalid_updates_are_rejected(t, uav, targets, field):
    with pytest.raises(ValueError, match=f"^{field}: "):
        Mission(MissionParams(), 2).update(t, uav, targets)


def test_time_must_not_decrease():
    mission = Mission(MissionParams(), 1)
    mission.update(1.0, np.zeros(6), np.ones((1, 6)) * 50.0)
    with pytest.raises(ValueError, match="^t: must not decrease"):
        mission.update(0.5, np.zeros(6), np.ones((1, 6)) * 50.0)
