"""Evader behaviours: the heuristic evader's regimes and script, path following, the simple targets."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from chase.models import AgileTarget, AgileTargetParams
from chase.scenarios.evaders import (
    ENTRIES,
    ClimbParams,
    ConstantVelocityParams,
    HeuristicEvasion,
    HeuristicEvasionParams,
    PathParams,
    VelocityHold,
    ZigZag,
    ZigZagParams,
    ZManoeuvreParams,
    limit_speed,
    predefined_path,
    z_manoeuvre,
)
from chase.solvers.observation import Observation

NONE = np.zeros((0, 3))


def _evader(seed: int = 0, **kwargs) -> HeuristicEvasion:
    evader = HeuristicEvasion(HeuristicEvasionParams(**kwargs))
    evader.reset(np.random.default_rng(seed))
    return evader


def _decide(evader, t, own_pos, uav_pos, own_vel=(0.0, 0.0, 0.0)):
    uav = np.atleast_2d(np.asarray(uav_pos, dtype=float))
    return evader(t, np.asarray(own_pos, dtype=float), np.asarray(own_vel, dtype=float), uav, np.zeros_like(uav))


@pytest.mark.parametrize(("distance", "phase", "gain"), [
    (80.0, "coast", 0.0),
    (50.1, "coast", 0.0),
    (50.0, "approach", 2.0),  # the middle band is 20 < d <= 50
    (30.0, "approach", 2.0),
    (20.0, "flee", -4.0),
    (5.0, "flee", -4.0),
])
def test_heuristic_regime_by_distance(distance, phase, gain):
    evader = _evader()
    own = np.array([1.0, 2.0, 3.0])
    direction = np.array([2.0, -1.0, 2.0]) / 3.0  # unit: e_uav of (5.19b)
    acc = _decide(evader, 5.0, own, own + distance * direction)
    assert evader.phase(5.0, distance) == phase
    np.testing.assert_allclose(acc, gain * direction, atol=1e-12)


def test_heuristic_reacts_to_the_nearest_pursuer():
    evader = _evader()
    acc = _decide(evader, 5.0, np.zeros(3), [[0.0, 30.0, 0.0], [10.0, 0.0, 0.0], [-45.0, 0.0, 0.0]])
    np.testing.assert_allclose(acc, [-4.0, 0.0, 0.0])  # flees the one 10 m away


def test_heuristic_episode_timing():
    """From t = 50 s: dive 4 s, climbing stall (drawn in [6, 8] s), escape 10 s, then the regimes again."""
    evader = _evader(seed=3)
    stall = evader.stall_time
    assert 6.0 <= stall <= 8.0
    own, uav = np.zeros(3), np.array([80.0, 0.0, 0.0])  # far: the regime alone would coast
    schedule = [
        (49.9, "coast", [0.0, 0.0, 0.0]),
        (50.0, "dive", [0.0, 0.0, -4.0]),
        (53.9, "dive", [0.0, 0.0, -4.0]),
        (54.1, "stall", [0.0, 0.0, 4.0]),
        (54.0 + stall - 0.05, "stall", [0.0, 0.0, 4.0]),
        (54.0 + stall + 0.05, "escape", [-4.0, 0.0, 0.0]),
        (64.0 + stall - 0.05, "escape", [-4.0, 0.0, 0.0]),
        (64.0 + stall + 0.05, "coast", [0.0, 0.0, 0.0]),
    ]
    for t, phase, expected in schedule:
        assert evader.phase(t, 80.0) == phase, t
        np.testing.assert_allclose(_decide(evader, t, own, uav), expected, atol=1e-12, err_msg=str(t))


def test_heuristic_sidestep_at_20_s():
    evader = _evader(seed=5)
    own, uav = np.zeros(3), np.array([80.0, 0.0, 0.0])
    r = evader.sidestep_direction
    assert np.linalg.norm(r) == pytest.approx(1.0)
    np.testing.assert_allclose(_decide(evader, 20.0, own, uav), 1.5 * r)
    np.testing.assert_allclose(_decide(evader, 20.9, own, uav), 1.5 * r)
    np.testing.assert_allclose(_decide(evader, 21.0, own, uav), 0.0)
    np.testing.assert_allclose(_decide(evader, 19.9, own, uav), 0.0)


def test_heuristic_must_be_reset_first():
    with pytest.raises(RuntimeError, match="reset"):
        _decide(HeuristicEvasion(), 0.0, np.zeros(3), [10.0, 0.0, 0.0])


def _closed_loop_evasion(seed: int) -> np.ndarray:
    """The agile target evading a UAV that circles it (80 s at 0.1 s)."""
    model = AgileTarget(AgileTargetParams())
    evader = _evader(seed)
    dt, p, v = 0.1, np.zeros(3), np.zeros(3)
    trace = np.zeros((800, 3))
    for k in range(800):
        t = k * dt
        uav = np.array([35.0 * np.cos(0.2 * t), 35.0 * np.sin(0.2 * t), 20.0])
        a = model.saturate(v, _decide(evader, t, p, uav, v), dt)
        p, v = p + v * dt + 0.5 * a * dt**2, v + a * dt
        trace[k] = p
    return trace


def test_heuristic_is_reproducible_by_seed():
    first, again, other = _closed_loop_evasion(11), _closed_loop_evasion(11), _closed_loop_evasion(12)
    np.testing.assert_array_equal(first, again)
    assert np.max(np.abs(first - other)) > 0.5
    a, b = _evader(11), _evader(12)
    assert a.stall_time != b.stall_time
    assert not np.allclose(a.sidestep_direction, b.sidestep_direction)


def test_speed_governor_never_overshoots():
    """(5.20b)'s clip as a governor: fleeing flat out, the speed settles at v_max.

    Along the velocity it cannot overshoot; a normal acceleration ``a_n``
    (here 1 m/s^2) adds at most ``a_n^2 dt / (2 k v_max)``.
    """
    v_max, k, dt = 7.0, 2.0, 0.1
    for a_n in (0.0, 1.0):
        v, peak = np.array([6.0, 0.0, 0.0]), 0.0
        for _ in range(200):
            e_v = v / np.linalg.norm(v)
            normal = a_n * np.cross(e_v, [0.0, 1.0, 0.0])
            v = v + limit_speed(v, 4.0 * e_v + normal, v_max, k) * dt
            peak = max(peak, float(np.linalg.norm(v)))
        bound = a_n**2 * dt / (2 * k * v_max)
        assert peak <= v_max + bound + 1e-12
        assert np.linalg.norm(v) == pytest.approx(v_max, abs=bound + 1e-9)
    above = np.array([9.0, 0.0, 0.0])
    assert limit_speed(above, np.zeros(3), v_max, k)[0] == pytest.approx(-4.0)  # brakes at k (v_max - |v|)


def _fly_point_mass(behaviour, p0, duration, dt=0.1, model=None):
    model = model or AgileTarget(AgileTargetParams())
    steps = int(round(duration / dt))
    p, v = np.asarray(p0, dtype=float), np.zeros(3)
    pos, vel = np.zeros((steps + 1, 3)), np.zeros((steps + 1, 3))
    pos[0] = p
    for k in range(steps):
        a = model.saturate(v, behaviour(k * dt, p, v, NONE, NONE), dt)
        p, v = p + v * dt + 0.5 * a * dt**2, v + a * dt
        pos[k + 1], vel[k + 1] = p, v
    return np.arange(steps + 1) * dt, pos, vel


@pytest.mark.parametrize("shape", ["helix", "diamond"])
def test_predefined_path_on_the_agile_target(shape):
    """Thesis 5.8.1's targets: the point mass, with thesis 5.8.2's limits, stays on the path."""
    behaviour = predefined_path(PathParams(shape=shape))
    t, pos, _ = _fly_point_mass(behaviour, behaviour.reference.derivative(0.0, 0), 40.0)
    ref = behaviour.reference.derivative(t, 0)
    assert np.linalg.norm(ref[0] - [5.0, 0.0, 0.0]) < 1e-9  # the thesis' start
    assert np.ptp(ref, axis=0).max() > 5.0  # the path really goes somewhere
    rms = np.sqrt(np.mean(np.sum((pos - ref) ** 2, axis=1)))
    assert rms < 0.2


@pytest.mark.parametrize("shape", ["helix", "diamond"])
def test_predefined_path_through_the_quadrotor_cascade(shape):
    """The same desired acceleration flown by the rigid body through its attitude loop (100 Hz)."""
    from chase.models import Quadrotor, QuadrotorController

    quad = Quadrotor()
    controller = QuadrotorController(quad)
    behaviour = predefined_path(PathParams(shape=shape, speed=2.0))
    dt, steps = 0.01, 2500
    x = quad.hover_state(behaviour.reference.derivative(0.0, 0))
    errors = np.zeros(steps)
    for k in range(steps):
        acc = behaviour(k * dt, x[0:3], x[3:6], NONE, NONE)
        x = np.asarray(quad.rk4(x, controller.from_acceleration(x, acc), dt)).ravel()
        errors[k] = np.linalg.norm(x[0:3] - behaviour.reference.derivative((k + 1) * dt, 0))
    assert np.sqrt(np.mean(errors**2)) < 0.2
    assert np.max(np.abs(x[6:8])) < 0.6


def test_z_manoeuvre_hovers_at_the_corners():
    params = ZManoeuvreParams(hover_time=4.0)
    behaviour = z_manoeuvre(params)
    chain = behaviour.reference
    corners = np.asarray(params.waypoints)
    ends = chain.starts + np.array([leg.duration for leg in chain.legs])
    for k, end in enumerate(ends):
        for t in (end, end + 2.0, end + 3.99):
            np.testing.assert_allclose(chain.derivative(t, 0), corners[k + 1], atol=1e-9)
            np.testing.assert_allclose(chain.derivative(t, 1), 0.0, atol=1e-9)
    t, pos, vel = _fly_point_mass(behaviour, corners[0], chain.duration + 2.0)
    ref = np.array([chain.derivative(ti, 0) for ti in t])
    rms = np.sqrt(np.mean(np.sum((pos - ref) ** 2, axis=1)))
    assert rms < 0.2
    hovering = (t > ends[0] + 1.0) & (t < ends[0] + 3.5)
    assert np.max(np.linalg.norm(vel[hovering], axis=1)) < 0.05


def test_climb_settles_on_its_angle_and_speed():
    params = ClimbParams(speed=4.0, climb_angle=0.3, heading=1.0)
    model = AgileTarget(AgileTargetParams(a_min=(-5, -5, -5), a_max=(5, 5, 5), v_max=10.0))
    _, _, vel = _fly_point_mass(VelocityHold(params), np.zeros(3), 20.0, model=model)
    v = vel[-1]
    assert np.linalg.norm(v) == pytest.approx(4.0, rel=1e-3)
    assert np.arctan2(v[2], np.hypot(v[0], v[1])) == pytest.approx(0.3, abs=1e-3)
    assert np.arctan2(v[1], v[0]) == pytest.approx(1.0, abs=1e-3)


def test_zigzag_swings_symmetrically_about_the_initial_heading():
    """Square-wave lateral acceleration: heading within +-a_lat T / (4 v) of the start, both sides reached."""
    params = ZigZagParams(speed=10.0, a_lat=1.0, period=20.0, heading=0.3)
    model = AgileTarget(AgileTargetParams(a_min=(-6, -6, -1), a_max=(6, 6, 1), v_max=12.5))
    behaviour = ZigZag(params)
    dt, p, v = 0.05, np.zeros(3), 10.0 * np.array([np.cos(0.3), np.sin(0.3), 0.0])
    headings = []
    for k in range(int(40.0 / dt)):
        a = model.saturate(v, behaviour(k * dt, p, v, NONE, NONE), dt)
        p, v = p + v * dt + 0.5 * a * dt**2, v + a * dt
        headings.append(np.arctan2(v[1], v[0]) - 0.3)
    swing = 1.0 * 20.0 / (4 * 10.0)
    assert max(headings) == pytest.approx(swing, rel=0.05)
    assert min(headings) == pytest.approx(-swing, rel=0.05)
    assert abs(v[2]) < 1e-12


def test_command_uses_the_active_pursuers_only():
    evader = _evader()
    own = np.zeros(3)
    uav_pos = np.array([[5.0, 0.0, 0.0], [0.0, 30.0, 0.0]])
    obs = Observation(5.0, 0, own[None], np.zeros((1, 3)), uav_pos, np.zeros((2, 3)), np.array([False, True]))
    np.testing.assert_allclose(evader.command(obs), [0.0, 2.0, 0.0])  # approaches the active one


@pytest.mark.parametrize("name", sorted(ENTRIES))
def test_every_entry_builds_from_defaults(name):
    params_cls, build = ENTRIES[name]
    behaviour = build(params_cls(), SimpleNamespace(rng=np.random.default_rng(1)))
    acc = behaviour(1.0, np.zeros(3), np.array([1.0, 0.0, 0.0]), [[30.0, 0.0, 0.0]], [[0.0, 0.0, 0.0]])
    assert acc.shape == (3,) and np.all(np.isfinite(acc))


@pytest.mark.parametrize(("cls", "kwargs", "field"), [
    (HeuristicEvasionParams, {"d_near": 60.0}, "d_near"),
    (HeuristicEvasionParams, {"a_flee": -1.0}, "a_flee"),
    (HeuristicEvasionParams, {"stall_time": (8.0, 6.0)}, "stall_time"),
    (HeuristicEvasionParams, {"v_max": 0.0}, "v_max"),
    (HeuristicEvasionParams, {"t_episode": float("nan")}, "t_episode"),
    (ConstantVelocityParams, {"velocity": (1.0, 2.0)}, "velocity"),
    (ClimbParams, {"climb_angle": 2.0}, "climb_angle"),
    (PathParams, {"shape": "star"}, "shape"),
    (PathParams, {"size": 0.0}, "size"),
    (PathParams, {"centre": (0.0, 0.0)}, "centre"),
    (PathParams, {"kd": -1.0}, "kd"),
    (ZManoeuvreParams, {"waypoints": ((0.0, 0.0, 0.0),)}, "waypoints"),
    (ZManoeuvreParams, {"waypoints": ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))}, "waypoints"),
    (ZManoeuvreParams, {"hover_time": -1.0}, "hover_time"),
    (ZigZagParams, {"period": 0.0}, "period"),
])
def test_invalid_parameters_name_the_field(cls, kwargs, field):
    with pytest.raises(ValueError, match=rf"^{field}\b") as info:
        cls(**kwargs)
    assert "\n" not in str(info.value)


def _scenario_table(behaviour: dict) -> dict:
    """A small engine scenario: a PN pursuer at 20 m above an agile target run by ``behaviour``."""
    return {
        "name": "evader-check", "description": "evader entries in the engine",
        "duration": 25.0, "dt_ctrl": 0.1, "dt_sim": 0.05, "seed": 4,
        "arena": {"lo": [-3000.0, -3000.0, -500.0], "hi": [3000.0, 3000.0, 1000.0]},
        "uav": {"name": "uav", "pos": [20.0, 30.0, 20.0], "vel": [8.0, 0.0, 0.0], "v_min": 5.0, "v_max": 10.0,
                "ux": [-5.0, 5.0], "uy": [-2.0, 5.0], "uz": [-0.2, 0.5], "r_min": 10.0,
                "controller": {"type": "pn"}},
        "target": {"name": "quad", "model": "agile", "pos": [0.0, 0.0, 0.0], "vel": [0.0, 0.0, 0.0],
                   "behaviour": behaviour},
    }


@pytest.mark.parametrize("behaviour", [
    {"type": "heuristic_evasion", "stall_time": [6.5, 7.0], "t_sidestep": 5.0},
    {"type": "velocity_hold", "velocity": [3.0, 1.0, 0.0]},
    {"type": "climb", "speed": 4.0, "climb_angle": 0.2},
    {"type": "predefined_path", "shape": "diamond", "size": 8.0, "centre": [-8.0, 0.0, 0.0]},
    {"type": "z_manoeuvre", "waypoints": [[0.0, 0.0, 0.0], [20.0, 0.0, 0.0], [0.0, 20.0, 5.0]]},
    {"type": "zigzag", "speed": 4.0, "period": 10.0},
])
def test_entries_run_in_the_engine_from_a_scenario_table(monkeypatch, behaviour):
    """The entries' parameter dataclasses are valid scenario schemas, and the engine drives them."""
    from chase.scenarios.config import registry
    from chase.scenarios.config.build import run_scenario
    from chase.scenarios.config.scenario import scenario_from_table

    for name, (params_cls, build) in ENTRIES.items():
        monkeypatch.setitem(registry.BEHAVIOURS, name, registry.Entry(params_cls, build))
    result = run_scenario(scenario_from_table(_scenario_table(behaviour)))
    assert result.t[-1] == pytest.approx(25.0)
    path = np.linalg.norm(np.diff(result.target_pos[:, 0], axis=0), axis=1).sum()
    assert path > 10.0 and np.all(np.isfinite(result.target_pos))
    speed = np.linalg.norm(result.target_vel[:, 0], axis=1)
    assert speed.max() <= AgileTargetParams().v_max * 1.001  # the box may keep saturate from an exact clip


def test_entries_reject_unknown_keys_with_the_key_path(monkeypatch):
    from chase.scenarios.config import registry
    from chase.scenarios.config.scenario import scenario_from_table

    for name, (params_cls, build) in ENTRIES.items():
        monkeypatch.setitem(registry.BEHAVIOURS, name, registry.Entry(params_cls, build))
    with pytest.raises(ValueError, match=r"^target\.behaviour\.d_near: must be < d_far"):
        scenario_from_table(_scenario_table({"type": "heuristic_evasion", "d_near": 80.0}))
    with pytest.raises(ValueError, match=r"^target\.behaviour\.radius: unknown key"):
        scenario_from_table(_scenario_table({"type": "predefined_path", "radius": 3.0}))
