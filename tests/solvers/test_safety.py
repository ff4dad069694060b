"""Safety controller (thesis 5.5): closest approach, the avoidance law, and the layer in a head-on loop."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from chase.models import FixedWing, FixedWingParams
from chase.ocp.nlp.solution import Solution
from chase.scenarios.pursuers.baselines import PurePursuit
from chase.scenarios.pursuers.params import PurePursuitParams
from chase.solvers.observation import Observation
from chase.solvers.safety.layer import SafetyLayer, SafetyParams, closest_approach, safety_command

# Thesis 5.8.2's aircraft.
CH5 = FixedWingParams(v_min=5.0, v_max=10.0, ux=(-5.0, 5.0), uy=(-2.0, 5.0), uz=(-0.2, 0.5), r_min=10.0)


def test_closest_approach_by_hand():
    r = np.array([[100.0, 0.0, 0.0], [100.0, 0.0, 0.0], [0.0, 30.0, 0.0], [40.0, 30.0, 0.0]])
    v = np.array([[-17.0, 0.0, 0.0], [-17.0, 0.0, 0.0], [0.0, 5.0, 0.0], [-10.0, 0.0, 0.0]])
    miss, tau = closest_approach(r, v, np.array(3.0))
    np.testing.assert_allclose(miss[:1], [49.0])  # still closing at the horizon
    np.testing.assert_allclose(tau[:1], [3.0])
    miss, tau = closest_approach(r, v, 10.0)
    np.testing.assert_allclose(miss, [0.0, 0.0, 30.0, 30.0], atol=1e-12)  # head-on hits; receding stays
    np.testing.assert_allclose(tau, [100 / 17, 100 / 17, 0.0, 4.0])


def test_inactive_when_the_miss_is_wide():
    cmd = safety_command([0, 0, 0], [10, 0, 0], [[0.0, 40.0, 0.0]], [[10.0, 0.0, 0.0]], SafetyParams(), 10.0)
    assert not cmd.active
    assert cmd.separation == pytest.approx(40.0) and cmd.miss_distance == pytest.approx(40.0)
    np.testing.assert_array_equal(cmd.u, 0.0)
    assert not safety_command([0, 0, 0], [10, 0, 0], np.zeros((0, 3)), np.zeros((0, 3)), SafetyParams(), 10.0).active


def test_head_on_turns_away_and_brakes():
    """Exactly head-on: theta = pi, the default side (left), and the P term against the velocity."""
    p = SafetyParams(k_p=1.0, k_h=3.0, turn_side=1)
    cmd = safety_command([0, 0, 0], [10, 0, 0], [[30.0, 0.0, 0.0]], [[-7.0, 0.0, 0.0]], p, 10.0)
    assert cmd.active and cmd.threat == 0
    np.testing.assert_allclose(cmd.u, [1.0 * (-10.0 - 10.0), 3.0 * math.pi, 0.0])
    right = safety_command([0, 0, 0], [10, 0, 0], [[30.0, 0.0, 0.0]], [[-7.0, 0.0, 0.0]],
                           SafetyParams(turn_side=-1), 10.0)
    assert right.u[1] == pytest.approx(-3.0 * math.pi)


@pytest.mark.parametrize(("offset", "side"), [(2.0, -1.0), (-2.0, 1.0)])
def test_turns_toward_the_side_it_will_pass_on(offset, side):
    """Threat slightly left of the nose (offset > 0): pass it on the right, so turn right."""
    cmd = safety_command([0, 0, 0], [10, 0, 0], [[30.0, offset, 0.0]], [[-7.0, 0.0, 0.0]], SafetyParams(), 10.0)
    assert cmd.active
    assert np.sign(cmd.u[1]) == side


def test_no_turn_when_already_flying_away():
    """theta = 0: at v_des = v_max e_q the command vanishes."""
    cmd = safety_command([0, 0, 0], [10, 0, 0], [[-5.0, 0.0, 0.0]], [[20.0, 0.0, 0.0]], SafetyParams(), 10.0)
    assert cmd.active
    np.testing.assert_allclose(cmd.u, 0.0, atol=1e-12)


@dataclass(frozen=True)
class SafePursuitParams:
    """A scenario table for pure pursuit under the safety layer (nested tables ``pursuit``, ``safety``)."""

    pursuit: PurePursuitParams = PurePursuitParams()
    safety: SafetyParams = SafetyParams()


class _Pursuit:
    """A stand-in tracker: fly at the target at full speed (no avoidance of its own)."""

    plan_dt = 0.1

    def __init__(self) -> None:
        self.calls = 0

    def solve(self, obs: Observation, time_limit: float | None = None) -> Solution:
        self.calls += 1
        r = obs.opponent_pos[0] - obs.position
        u = 1.0 * (10.0 * r / np.linalg.norm(r) - obs.velocity)
        return Solution(u=u, cost=0.0, success=True, status="ok", iterations=1, solve_time=0.0,
                        extra={"theta": 0.5})


def _head_on(params: SafetyParams | None, offset: float, dt: float = 0.1, duration: float = 20.0):
    """UAV at 10 m/s against a quadrotor point mass at 7 m/s on a collision course (offset m off it)."""
    model = FixedWing(CH5)
    inner = _Pursuit()
    controller = inner if params is None else SafetyLayer(inner, params, model, dt)
    p_a, v_a = np.array([0.0, 0.0, 20.0]), np.array([10.0, 0.0, 0.0])
    p_q, v_q = np.array([150.0, offset, 20.0]), np.array([-7.0, 0.0, 0.0])
    separation, flags = [], []
    for k in range(int(round(duration / dt))):
        obs = Observation(k * dt, 0, p_a[None], v_a[None], p_q[None], v_q[None], np.ones(1, bool))
        sol = controller.solve(obs)
        flags.append(sol.extra.get("safety_active", False))
        u = model.saturate(v_a, sol.u, dt)
        p_a, v_a = p_a + v_a * dt + 0.5 * u * dt**2, v_a + u * dt
        p_q = p_q + v_q * dt
        separation.append(np.linalg.norm(p_q - p_a))
    return np.array(separation), np.array(flags), controller, inner


@pytest.mark.parametrize("offset", [0.0, 3.0, -3.0])
def test_layer_keeps_the_safe_distance_head_on(offset):
    params = SafetyParams(d_safe=10.0)
    with_layer, flags, layer, inner = _head_on(params, offset)
    without, _, _, _ = _head_on(None, offset)
    assert without.min() < params.d_safe  # the tracker alone flies into it
    assert without.min() < 4.0
    assert with_layer.min() >= params.d_safe - 0.5
    assert 0 < layer.activations == flags.sum() < len(flags)
    assert inner.calls == len(flags) - layer.activations  # overridden steps need no solve


def test_distance_only_trigger_reacts_too_late_head_on():
    """The thesis' trigger (lookahead 0) leaves under a second at 17 m/s closing: why we look ahead."""
    separation, flags, _, _ = _head_on(SafetyParams(d_safe=10.0, lookahead=0.0), 0.0)
    assert flags.any()
    assert separation.min() < 10.0 - 0.5


def test_layer_solution_contract():
    model = FixedWing(CH5)
    layer = SafetyLayer(_Pursuit(), SafetyParams(), model, 0.1)
    assert layer.plan_dt == 0.1
    far = Observation(0.0, 0, [[0, 0, 20]], [[10, 0, 0]], [[200, 50, 20]], [[0, 0, 0]], [True])
    sol = layer.solve(far)
    assert sol.status == "ok" and sol.extra["theta"] == 0.5  # the tracker's own outputs pass through
    assert not sol.extra["safety_active"] and sol.extra["safety_activations"] == 0
    assert sol.extra["miss_distance"] == pytest.approx(math.hypot(200.0 - 3 * 10.0, 50.0))  # at the 3 s horizon
    near = Observation(0.0, 0, [[0, 0, 20]], [[10, 0, 0]], [[25, 0, 20]], [[-7, 0, 0]], [True])
    sol = layer.solve(near)
    assert sol.success and sol.status == "safety_override" and sol.U is None
    assert sol.extra["safety_active"] and sol.extra["safety_activations"] == 1
    raw = safety_command([0, 0, 20], [10, 0, 0], [[25, 0, 20]], [[-7, 0, 0]], SafetyParams(), 10.0).u
    np.testing.assert_allclose(sol.u, model.saturate(np.array([10.0, 0, 0]), raw, 0.1))
    inactive_target = Observation(0.0, 0, [[0, 0, 20]], [[10, 0, 0]], [[25, 0, 20]], [[-7, 0, 0]], [False])
    assert not layer.solve(inactive_target).extra["safety_active"]  # a neutralised target is no threat


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"d_safe": 0.0}, "d_safe"),
    ({"lookahead": -1.0}, "lookahead"),
    ({"k_p": float("nan")}, "k_p"),
    ({"k_h": -2.0}, "k_h"),
    ({"turn_side": 0}, "turn_side"),
])
def test_invalid_parameters_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=rf"^{field}: ") as info:
        SafetyParams(**kwargs)
    assert "\n" not in str(info.value)


def test_layer_in_the_engine_against_a_head_on_target(monkeypatch):
    """Through the scenario schema, the receding-horizon driver and the plant: no fallback, safe distance kept."""
    from chase.scenarios.config import registry
    from chase.scenarios.config.build import run_scenario
    from chase.scenarios.config.scenario import scenario_from_table
    from chase.scenarios.evaders import ENTRIES

    def build(p, ctx):
        return SafetyLayer(PurePursuit(p.pursuit, ctx.model, ctx.dt_ctrl), p.safety, ctx.model, ctx.dt_ctrl)

    monkeypatch.setitem(registry.CONTROLLERS, "safe_pursuit", registry.Entry(SafePursuitParams, build))
    monkeypatch.setitem(registry.BEHAVIOURS, "velocity_hold", registry.Entry(*ENTRIES["velocity_hold"]))
    table = {
        "name": "safety-check", "description": "head-on", "duration": 20.0, "dt_ctrl": 0.1, "dt_sim": 0.05,
        "seed": 2, "arena": {"lo": [-1000.0, -1000.0, -100.0], "hi": [1000.0, 1000.0, 500.0]},
        "uav": {"name": "uav", "pos": [0.0, 0.0, 20.0], "vel": [10.0, 0.0, 0.0], "v_min": 5.0, "v_max": 10.0,
                "ux": [-5.0, 5.0], "uy": [-2.0, 5.0], "uz": [-0.2, 0.5], "r_min": 10.0,
                "controller": {"type": "safe_pursuit", "safety": {"d_safe": 10.0}}},
        "target": {"name": "quad", "model": "agile", "pos": [150.0, 0.0, 20.0], "vel": [-7.0, 0.0, 0.0],
                   "behaviour": {"type": "velocity_hold", "velocity": [-7.0, 0.0, 0.0]}},
    }
    result = run_scenario(scenario_from_table(table))
    separation = np.linalg.norm(result.uav_pos[:, 0] - result.target_pos[:, 0], axis=1)
    assert result.t[-1] == pytest.approx(20.0)
    assert separation.min() >= 10.0 - 0.5
    assert separation[-1] > 10.0
    assert result.stats[0].fallbacks == 0
    table["uav"]["controller"] = {"type": "pure_pursuit"}
    bare = run_scenario(scenario_from_table(table))
    assert np.linalg.norm(bare.uav_pos[:, 0] - bare.target_pos[:, 0], axis=1).min() < 10.0
