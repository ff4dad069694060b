"""The closed-loop engine: plant consistency, airframe limits, baselines, events, fallbacks, errors."""
from __future__ import annotations

import numpy as np
import pytest

from chase.models import FixedWing, zoh_matrices
from chase.scenarios.analysis.extensions import run_metrics
from chase.scenarios.config.build import build_loop, run_scenario
from chase.scenarios.config.scenario import load_scenario, scenario_from_table, scenario_table
from chase.scenarios.sim.agents import DoubleIntegratorAgent
from chase.scenarios.sim.engine import SimulationError
from chase.solvers.receding_horizon import SOURCES
from tests.support.doubles import register

DEMO = "demo-pursuit"


@pytest.fixture(scope="module")
def demo():
    s = load_scenario(DEMO)
    return s, run_scenario(s)


def _reintegrate(p0, v0, acc, dt):
    F, G = zoh_matrices(3, dt)
    x = np.concatenate([p0, v0])
    out = [x]
    for a in acc:
        x = F @ x + G @ a
        out.append(x)
    return np.array(out)


def test_reintegrating_logged_accelerations_reproduces_positions(demo):
    s, r = demo
    for pos, vel, acc in ((r.uav_pos[:, 0], r.uav_vel[:, 0], r.uav_acc[:, 0]),
                          (r.target_pos[:, 0], r.target_vel[:, 0], r.target_acc[:, 0])):
        x = _reintegrate(pos[0], vel[0], acc[:-1], s.dt_sim)
        assert np.max(np.abs(x[:, :3] - pos)) < 1e-6
        assert np.max(np.abs(x[:, 3:] - vel)) < 1e-6
    assert np.all(np.isnan(r.uav_acc[-1]))  # no step follows the last sample


def test_log_shapes_and_rates(demo):
    s, r = demo
    T = len(r.t)
    assert r.uav_pos.shape == r.uav_vel.shape == r.uav_acc.shape == (T, 1, 3)
    assert r.target_pos.shape == (T, 1, 3) and r.solve_time.shape == r.success.shape == (T, 1)
    np.testing.assert_allclose(np.diff(r.t), s.dt_sim, rtol=1e-9)
    updates = np.flatnonzero(r.control_update)
    np.testing.assert_array_equal(np.diff(updates), round(s.dt_ctrl / s.dt_sim))
    assert np.all(np.isfinite(r.solve_time[updates])) and np.all(np.isnan(r.solve_time[~r.control_update]))
    # between updates the command is held
    for k in range(1, T - 1):
        if not r.control_update[k]:
            np.testing.assert_array_equal(r.uav_cmd[k], r.uav_cmd[k - 1])


def test_applied_accelerations_respect_the_airframe(demo):
    s, r = demo
    p = s.uav[0].params
    model = FixedWing(p)
    v, a = r.uav_vel[:-1, 0], r.uav_acc[:-1, 0]
    speed = np.hypot(r.uav_vel[:, 0, 0], r.uav_vel[:, 0, 1])
    assert np.all(speed >= p.v_min - 1e-9) and np.all(speed <= p.v_max + 1e-9)
    heading = v[:, :2] / np.linalg.norm(v[:, :2], axis=1, keepdims=True)
    a_t = np.sum(a[:, :2] * heading, axis=1)
    a_n = heading[:, 0] * a[:, 1] - heading[:, 1] * a[:, 0]
    assert np.all((a_t >= p.ux[0] - 1e-9) & (a_t <= p.ux[1] + 1e-9))
    limit = np.array([min(p.uy[1], model.normal_accel_limit(vk)) for vk in v])
    assert np.all(np.abs(a_n) <= limit + 1e-9)
    assert np.all((a[:, 2] >= p.uz[0] - 1e-12) & (a[:, 2] <= p.uz[1] + 1e-12))


def test_the_plant_projects_an_infeasible_command():
    s = load_scenario(DEMO)
    model = FixedWing(s.uav[0].params)
    agent = DoubleIntegratorAgent("uav", model, [0.0, 0.0, 100.0], [15.0, 0.0, 0.0])
    applied = agent.step(np.array([50.0, 50.0, -50.0]), 0.02)
    np.testing.assert_allclose(applied, model.saturate(np.array([15.0, 0.0, 0.0]), [50.0, 50.0, -50.0], 0.02))
    assert applied[0] <= 6.0 + 1e-12 and applied[2] == -3.0
    assert applied[1] == pytest.approx(model.normal_accel_limit(np.array([15.0, 0.0, 0.0])))  # 15^2 / 100 m
    np.testing.assert_allclose(agent.position, [15.0 * 0.02 + 0.5 * applied[0] * 0.02**2,
                                                0.5 * applied[1] * 0.02**2, 100.0 - 0.5 * 3.0 * 0.02**2])


def test_pn_intercepts_the_constant_velocity_target(demo):
    s, r = demo
    assert r.termination == "all_neutralised"
    capture = next(e for e in r.events if e.kind == "capture")
    assert capture.agents == ("uav", "car")
    d = np.linalg.norm(r.uav_pos[capture.step, 0] - r.target_pos[capture.step, 0])
    assert d <= s.events.capture_radius
    # no faster than the largest possible closing speed allows
    closing = np.max(np.linalg.norm(r.uav_vel[:, 0], axis=1)) + np.linalg.norm(s.target[0].vel)
    d0 = np.linalg.norm(r.uav_pos[0, 0] - r.target_pos[0, 0])
    assert capture.t >= (d0 - s.events.capture_radius) / closing
    assert capture.step == len(r.t) - 1 and r.target_active[capture.step, 0]  # counts where it is captured


def test_pure_pursuit_with_altitude_offset_orbits_above_the_target():
    s = load_scenario(DEMO, ["uav.controller={type = 'pure_pursuit', altitude_offset = 60.0}", "duration=120",
                             "target.vel=[2.0, 1.0, 0.0]"])
    r = run_scenario(s)
    assert r.termination == "duration" and not any(e.kind == "capture" for e in r.events)
    late = r.t >= 80.0
    height = r.uav_pos[late, 0, 2] - r.target_pos[late, 0, 2]
    assert np.all(np.abs(height - 60.0) < 3.0)
    horizontal = np.linalg.norm(r.uav_pos[late, 0, :2] - r.target_pos[late, 0, :2], axis=1)
    # a fixed wing cannot hover: it circles, no wider than a few turn radii
    assert horizontal.max() < 4 * s.uav[0].params.r_min


@pytest.mark.parametrize("mode, plan_dt, reference, fallback", [
    ("unsuccessful", 0.3, "none", "previous_plan"),
    ("raise", 0.1, "pure_pursuit", "reference"),
    ("nan", 0.1, "none", "safe_hold"),
])
def test_a_failing_controller_never_crashes_the_run(monkeypatch, lenient, mode, plan_dt, reference, fallback):
    register(monkeypatch)
    s = load_scenario(DEMO, [f"uav.controller={{type = 'flaky', fail_every = 4, mode = '{mode}', plan_dt = {plan_dt}}}",
                             f"uav.driver.reference={reference}"], quick=True)
    loop = build_loop(s)
    r = loop.run()
    failed = loop.pursuers[0].driver.controller.failed_at
    stats = r.stats[0]
    assert len(failed) == stats.failures == getattr(stats, fallback) == stats.fallbacks > 0
    updates = np.flatnonzero(r.control_update)
    fell = updates[r.source[updates, 0] != 0]
    np.testing.assert_allclose(r.t[fell], failed)
    assert set(r.source[fell, 0]) == {SOURCES.index(fallback)} and not r.success[fell, 0].any()
    assert np.all(np.isfinite(r.uav_pos))


def test_under_the_suite_a_controllers_exception_fails_the_run(monkeypatch):
    register(monkeypatch)
    s = load_scenario(DEMO, ["uav.controller={type = 'flaky', fail_every = 4, mode = 'raise'}"], quick=True)
    with pytest.raises(RuntimeError, match="scripted failure"):
        build_loop(s).run()


def test_a_controller_that_always_fails_is_held_safely(monkeypatch):
    register(monkeypatch)
    s = load_scenario(DEMO, ["uav.controller={type = 'flaky', fail_every = 1}"], quick=True)
    r = run_scenario(s)
    assert r.stats[0].safe_hold == r.stats[0].solves
    vz = r.uav_vel[-1, 0, 2]
    assert abs(vz) < abs(r.uav_vel[0, 0, 2]) + 1e-9  # level turn: the flight path is levelled
    speed = np.hypot(*r.uav_vel[:, 0, :2].T)
    assert np.ptp(speed) < 0.05  # and speed is kept


def test_a_nan_state_stops_the_run_naming_agent_and_step(monkeypatch):
    register(monkeypatch)
    s = load_scenario(DEMO, ["target.behaviour={type = 'diverging', after = 1.0}"])
    with pytest.raises(SimulationError, match=r"^target\[0\] 'car': non-finite state after step 50 \(t = 1\.020 s\)"):
        run_scenario(s)


def test_runs_are_reproducible_and_the_seed_matters():
    noisy = ["sensing.position_noise=3.0", "duration=10"]
    a = run_scenario(load_scenario(DEMO, noisy))
    b = run_scenario(load_scenario(DEMO, noisy))
    c = run_scenario(load_scenario(DEMO, noisy, seed=99))
    np.testing.assert_array_equal(a.target_est_pos, b.target_est_pos)
    np.testing.assert_array_equal(a.uav_pos, b.uav_pos)
    assert not np.allclose(a.target_est_pos, c.target_est_pos)


def test_noisy_sensing_feeds_estimates_not_truth():
    s = load_scenario(DEMO, ["sensing.position_noise=2.0", "sensing.accel_noise=0.01", "duration=40"])
    r = run_scenario(s)
    up = r.control_update
    err_p = np.linalg.norm(r.target_est_pos[up, 0] - r.target_pos[up, 0], axis=1)
    err_v = np.linalg.norm(r.target_est_vel[up, 0] - r.target_vel[up, 0], axis=1)
    assert err_p.max() > 0.1  # really noisy
    assert err_p[r.t[up] > 20].max() < 3.0 and err_v[r.t[up] > 20].max() < 0.5


def test_collision_between_uavs_ends_the_run():
    t = scenario_table(load_scenario(DEMO))
    # two UAVs flying head-on at the same altitude, both holding 100 m above the target between them
    controller = {"type": "pn", "altitude_offset": 100.0}
    a = dict(t["uav"][0], name="a", pos=[0.0, 0.0, 100.0], vel=[15.0, 0.0, 0.0], controller=controller)
    b = dict(t["uav"][0], name="b", pos=[300.0, 0.0, 100.0], vel=[-15.0, 0.0, 0.0], controller=controller)
    t["uav"] = [a, b]
    t["target"][0].update(pos=[150.0, 0.0, 0.0], vel=[0.0, 0.0, 0.0])
    r = run_scenario(scenario_from_table(t, ["events.collision_radius=5.0"]))
    assert r.termination == "collision"
    event = next(e for e in r.events if e.kind == "collision")
    assert event.agents == ("a", "b")
    assert np.linalg.norm(r.uav_pos[-1, 0] - r.uav_pos[-1, 1]) < 5.0
    assert np.linalg.norm(r.uav_pos[-2, 0] - r.uav_pos[-2, 1]) >= 5.0  # reported when it begins



def test_independent_uavs_record_no_collision_and_no_uav_separation():
    """``collision_radius = "none"``: UAVs of separate engagements on one time axis (ch4-fpa-options)."""
    t = scenario_table(load_scenario(DEMO))
    t["uav"] = [dict(t["uav"][0], name=name) for name in ("a", "b")]  # one start, one path: 0 m apart throughout
    overrides = ["duration=5.0", "events.stop_on=[]"]
    counted = scenario_from_table(t, overrides)
    independent = scenario_from_table(t, [*overrides, "events.collision_radius=none"])
    r = run_scenario(counted)
    assert sum(e.kind == "collision" for e in r.events) == 1 and run_metrics(counted, r)["min_sep_uav_uav"] == 0.0
    r = run_scenario(independent)
    m = run_metrics(independent, r)
    assert not any(e.kind == "collision" for e in r.events) and m["events_collision"] == 0
    assert "min_sep_uav_uav" not in m and "uav1.dist_mean" in m
    with pytest.raises(ValueError, match="'collision' needs a collision_radius"):
        scenario_from_table(t, ["events.collision_radius=none", 'events.stop_on=["collision"]'])

def test_leaving_the_arena_is_an_event_and_a_stop_condition():
    # flying west first, the UAV needs a turn of >= r_min = 100 m to head for the target in the east
    away = ["uav.vel=[-15.0, 0.0, 0.0]", "arena.lo=[-50.0, -3000.0, -10.0]"]
    r = run_scenario(load_scenario(DEMO, away))
    assert r.termination == "leave_arena" and r.uav_pos[-1, 0, 0] < -50.0 <= r.uav_pos[-2, 0, 0]
    r = run_scenario(load_scenario(DEMO, [*away, "events.stop_on=[]", "duration=60"]))
    # it comes back toward the target; the exit is reported once and the run goes on
    assert r.termination == "duration" and r.events[0].kind == "leave_arena"
    assert sum(e.kind == "leave_arena" for e in r.events) == 1 and r.uav_pos[-1, 0, 0] > 0.0


def test_engagement_neutralises_after_the_dwell_time():
    s = load_scenario(DEMO, ["events.engage_radius=2000.0", "events.engage_time=1.5", "events.capture_radius=none"])
    r = run_scenario(s)
    (event,) = [e for e in r.events if e.kind == "neutralised"]
    assert event.t == pytest.approx(1.5) and "engaged by uav" in event.detail
    assert r.termination == "all_neutralised"


def test_planar_uav_keeps_its_altitude():
    s = load_scenario(DEMO, ["uav.dim=2", "uav.controller.altitude_offset=100.0"], quick=True)
    r = run_scenario(s)
    assert np.all(r.uav_pos[:, 0, 2] == 120.0) and np.all(r.uav_vel[:, 0, 2] == 0.0)
    assert r.uav_pos[-1, 0, 0] != r.uav_pos[0, 0, 0]


def test_ground_target_follows_terrain():
    hill = "target.terrain={hills = [{centre = [600.0, 500.0], height = 40.0, width = 150.0}]}"
    r = run_scenario(load_scenario(DEMO, [hill, "duration=30"]))
    xy = r.target_pos[:, 0, :2]
    h = 40.0 * np.exp(-np.sum((xy - [600.0, 500.0]) ** 2, axis=1) / (2 * 150.0**2))
    np.testing.assert_allclose(r.target_pos[:, 0, 2], h, atol=1e-9)
