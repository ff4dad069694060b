"""The chapter 7 horizon pursuers in the engine: wiring against direct solves, limits from the airframe,
adaptive weights, warm-start resets at target switches, the open-loop mode, bad input at load, and a
solver failure mid-mission handled by the fallback chain."""
from __future__ import annotations

import numpy as np
import pytest

from chase.models import FixedWing, FixedWingParams
from chase.ocp.horizon.adaptive_weights import adapt_weights
from chase.ocp.horizon.cost import tracking_cost
from chase.ocp.horizon.nmpc import NMPC, NMPCParams
from chase.ocp.horizon.tracking import TrackingWeights, constant_velocity
from chase.scenarios.analysis.extensions import run_metrics
from chase.scenarios.cli.main import main
from chase.scenarios.config import registry
from chase.scenarios.config.build import run_scenario
from chase.scenarios.config.scenario import load_scenario, scenario_from_table
from chase.scenarios.pursuers.horizon import GradientPursuer, NMPCPursuer, RandomShootingPursuer
from chase.scenarios.pursuers.params import GradientPursuerParams, NMPCPursuerParams, RandomShootingPursuerParams
from chase.solvers.observation import Observation

AIRFRAME = FixedWing(FixedWingParams(v_min=5.0, v_max=15.0, ux=(-5.0, 5.0), uy=(-2.0, 5.0), uz=(-2.0, 2.0),
                                     r_min=10.0))
UAV = np.array([30.0, 10.0, 20.0, 5.0, 3.0, 2.0])
TARGETS = np.array([[15.0, 30.0, 40.0], [20.0, 60.0, 20.0]])
TARGET_VEL = np.array([[2.0, 1.0, 2.0], [-1.0, 2.0, 0.0]])


def observe(t: float, x: np.ndarray, active=(True, True), targets=TARGETS) -> Observation:
    return Observation(t, 0, [x[:3]], [x[3:]], targets, TARGET_VEL, np.array(active))


def direct(params: NMPCPursuerParams, x0, j, weights=None) -> NMPC:
    """The same problem built straight on chase.ocp.horizon.nmpc, for comparison."""
    mpc = NMPC(NMPCParams(**params.problem(AIRFRAME)))
    return mpc, mpc.solve(x0, (TARGETS[j], TARGET_VEL[j]), weights)


def test_limits_come_from_the_airframe_unless_given():
    p = NMPCPursuerParams().problem(AIRFRAME)
    assert p["u_min"] == (-2.0, -2.0, -2.0) and p["u_max"] == (2.0, 2.0, 2.0) and p["v_max"] == 15.0
    q = NMPCPursuerParams(u_min=(-1.0, -1.0, -0.5), u_max=(1.0, 1.0, 0.5), v_max=12.0).problem(AIRFRAME)
    assert q["u_min"] == (-1.0, -1.0, -0.5) and q["u_max"] == (1.0, 1.0, 0.5) and q["v_max"] == 12.0


def test_nmpc_pursuer_solves_the_problem_of_its_observation():
    params = NMPCPursuerParams()
    sol = NMPCPursuer(params, AIRFRAME).solve(observe(0.0, UAV, (False, True)))
    _, ref = direct(params, UAV, 1)
    assert sol.success and sol.extra["target"] == 1
    np.testing.assert_allclose(sol.U, ref.U, atol=1e-6)
    R = constant_velocity(TARGETS[1], TARGET_VEL[1], params.N, params.dt)
    cost = float(tracking_cost(params.N, params.dt)(sol.X[:, :3].T, sol.U.T, R.T, [1.0, 0.1, 10.0]))
    assert sol.cost == pytest.approx(cost, rel=1e-9)
    assert np.all(sol.U >= -2.0 - 1e-6) and np.all(sol.U <= 2.0 + 1e-6)


@pytest.mark.parametrize("backend", ["fatrop", "sqpmethod", "sqpmethod:hpipm", "osqp"])
def test_every_backend_gives_the_pursuer_the_same_command(backend):
    obs = observe(0.0, UAV)
    ipopt = NMPCPursuer(NMPCPursuerParams(), AIRFRAME).solve(obs)
    other = NMPCPursuer(NMPCPursuerParams(backend=backend), AIRFRAME).solve(obs)
    assert other.success and other.extra["backend"] == backend.split(":")[0]
    np.testing.assert_allclose(other.u, ipopt.u, atol=1e-5)


def test_adaptive_weights_follow_the_distance():
    params = NMPCPursuerParams(adaptive=True, e_ref=15.0, adapt_gain=2.0)
    sol = NMPCPursuer(params, AIRFRAME).solve(observe(0.0, UAV))
    d = float(np.linalg.norm(TARGETS[0] - UAV[:3]))
    w = adapt_weights(d, TrackingWeights(1.0, 0.1, 10.0), e_ref=15.0, gain=2.0)
    np.testing.assert_allclose(sol.extra["weights"], w.as_array())
    _, ref = direct(params, UAV, 0, w)
    np.testing.assert_allclose(sol.U, ref.U, atol=1e-6)
    assert w.w_pos > 1.0 and w.w_u < 0.1  # far away: chase harder


def test_a_target_switch_restarts_the_nmpc_cold():
    params = NMPCPursuerParams()
    pursuer = NMPCPursuer(params, AIRFRAME)
    first = pursuer.solve(observe(0.0, UAV, (True, False)))
    x1 = first.X[1]
    warm = pursuer.solve(observe(0.2, x1, (True, False)))
    switched = pursuer.solve(observe(0.4, x1, (False, True)))
    cold_mpc = NMPC(NMPCParams(**params.problem(AIRFRAME)))
    cold = cold_mpc.solve(x1, (TARGETS[1], TARGET_VEL[1]))
    assert warm.iterations < first.iterations
    assert switched.iterations == cold.iterations
    np.testing.assert_allclose(switched.U, cold.U, atol=1e-9)


def test_gradient_and_sampling_pursuers_reach_the_nmpc_cost():
    obs = observe(0.0, UAV)
    nmpc = NMPCPursuer(NMPCPursuerParams(), AIRFRAME).solve(obs)
    grad = GradientPursuer(GradientPursuerParams(max_iter=2000), AIRFRAME).solve(obs)
    rs = RandomShootingPursuer(RandomShootingPursuerParams(n_samples=400, n_iter=60), AIRFRAME,
                               np.random.default_rng(3)).solve(obs)
    assert grad.success and grad.cost <= nmpc.cost * 1.01
    assert rs.success and rs.cost <= nmpc.cost * 1.05
    assert grad.cost >= nmpc.cost * (1 - 1e-4)  # IPOPT's optimum is a lower bound


def test_open_loop_gradient_flies_its_plan_until_a_switch():
    pursuer = GradientPursuer(GradientPursuerParams(mode="open_loop"), AIRFRAME)
    plan = pursuer.solve(observe(0.0, UAV, (True, False)))
    moved = UAV + np.array([1.0, 2.0, 0.0, 0.5, 0.0, 0.0])  # open loop ignores the new state
    for t, k in ((0.2, 1), (0.3, 1), (1.0, 5), (3.8, 19)):
        step = pursuer.solve(observe(t, moved, (True, False)))
        assert step.iterations == 0 and step.extra["stage"] == k
        np.testing.assert_allclose(step.u, plan.U[k])
    replanned = pursuer.solve(observe(4.0, moved, (True, False)))  # the 4 s plan is used up
    assert replanned.iterations > 0
    switched = pursuer.solve(observe(4.2, moved, (False, True)))
    assert switched.iterations > 0 and switched.extra["target"] == 1


TURN = {"name": "turn", "description": "stall-speed turn-around", "duration": 40.0, "dt_ctrl": 0.2, "dt_sim": 0.05,
        "uav": {"name": "uav", "pos": [0.0, 0.0, 30.0], "vel": [-5.0, 0.0, 0.0], "v_min": 5.0, "v_max": 15.0,
                "ux": [-5.0, 5.0], "uy": [-2.0, 5.0], "uz": [-2.0, 2.0], "r_min": 10.0,
                "controller": {"type": "nmpc"}},
        "target": {"name": "q", "model": "agile", "pos": [100.0, 0.0, 30.0], "vel": [0.0, 0.0, 0.0],
                   "behaviour": {"type": "constant_velocity"}}}


def test_braking_at_the_stall_speed_becomes_a_turn_toward_the_target():
    pursuer = NMPCPursuer(NMPCPursuerParams(), AIRFRAME)
    x = np.array([0.0, 0.0, 30.0, -5.0, 0.0, 0.0])
    behind = Observation(0.0, 0, [x[:3]], [x[3:]], [[100.0, -1.0, 30.0]], [[0.0, 0.0, 0.0]], np.array([True]))
    plan = pursuer.nmpc.solve(x, (np.array([100.0, -1.0, 30.0]), np.zeros(3)))
    assert plan.u[0] > 1.9  # the point mass brakes to reverse, which the plant cannot fly at v_min
    sol = pursuer.solve(behind)
    # Flying -x, the left normal is -y and the target (at y = -1) lies to the left: a left turn at the
    # curvature limit v^2 / r_min = 2.5 m/s^2, inside the box's 5 m/s^2 to the left.
    limit = AIRFRAME.normal_accel_limit(x[3:])
    assert sol.extra["turn_around"] and limit == pytest.approx(2.5)
    np.testing.assert_allclose(sol.u, [0.0, -limit, plan.u[2]], atol=1e-12)


def test_no_turn_around_with_the_target_ahead_or_speed_to_spare():
    pursuer = NMPCPursuer(NMPCPursuerParams(), AIRFRAME)
    v = np.array([-5.0, 0.0, 0.0])
    assert pursuer.turn_around(v, np.array([-2.0, 0.0, 0.0]), np.array([-50.0, 0.0, 0.0])) is None  # ahead
    assert pursuer.turn_around(np.array([-9.0, 0.0, 0.0]), np.array([2.0, 0.0, 0.0]),
                               np.array([50.0, 0.0, 0.0])) is None  # 9 m/s - 0.4 m/s stays above v_min


def test_at_the_stall_speed_a_target_behind_is_reached_by_turning():
    result = run_scenario(scenario_from_table(TURN))
    d = np.linalg.norm(result.uav_pos[:, 0] - result.target_pos[:, 0], axis=1)
    assert d[int(10 / 0.05)] < 100.0  # without the rule it flies away at v_min: 150 m after 10 s
    assert d[int(20 / 0.05):].max() < 40.0 and d.min() < 5.0
    speed = np.hypot(result.uav_vel[:, 0, 0], result.uav_vel[:, 0, 1])
    assert speed.min() >= 5.0 - 1e-9


def test_no_target_left_coasts():
    sol = NMPCPursuer(NMPCPursuerParams(), AIRFRAME).solve(observe(0.0, UAV, (False, False)))
    assert sol.success and sol.status == "no_target" and np.all(sol.u == 0)


@pytest.mark.parametrize("override, message", [
    ("uav.controller.N=0", r"^uav.controller.N: must be an integer >= 1, got 0$"),
    ("uav.controller.dt=0.0", r"^uav.controller.dt: must be in \(0, 100\], got 0.0$"),
    ("uav.controller.dt=-0.1", r"^uav.controller.dt: must be in \(0, 100\], got -0.1$"),
    ("uav.controller.w_pos=-1.0", r"^uav.controller.w_pos: must be >= 0, got -1.0$"),
    ("uav.controller.w_u=-0.1", r"^uav.controller.w_u: must be >= 0, got -0.1$"),
    ("uav.controller.w_final=-10.0", r"^uav.controller.w_final: must be >= 0, got -10.0$"),
    ("uav.controller.u_min=[1.0, -2.0, -2.0]", r"^uav.controller.u_min: give both u_min and u_max"),
    ("uav.controller.backend=knitro",
     r"^uav.controller.backend: must be ipopt, fatrop, sqpmethod, .* osqp or gradient, got"),
    ("uav.controller.max_iter=0", r"^uav.controller.max_iter: must be an integer >= 1, got 0$"),
    ("uav.controller.e_ref=0.0", r"^uav.controller.e_ref: must be > 0, got 0.0$"),
])
def test_bad_controller_values_are_rejected_at_load(override, message):
    with pytest.raises(ValueError, match=message):
        load_scenario("ch7-countermeasure", [override])


def test_an_infeasible_bound_set_is_rejected_at_load():
    with pytest.raises(ValueError, match=r"^uav.controller.u_min\[0\]: must be <= u_max\[0\], got 3 > 2$"):
        load_scenario("ch7-countermeasure", ["uav.controller.u_min=[3.0, -2.0, -2.0]",
                                             "uav.controller.u_max=[2.0, 2.0, 2.0]"])


@pytest.mark.parametrize("override", ["uav.controller.N=0", "uav.controller.dt=-1.0", "uav.controller.w_u=-1.0",
                                      "uav.controller.u_min=[1.0, 1.0, 1.0]"])
def test_bad_input_exits_2_with_one_line(override, tmp_path, capsys):
    code = main(["run", "ch7-countermeasure", "--out", str(tmp_path / "out"), "--set", override])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and err.startswith("chase: error: uav.controller.")
    assert not (tmp_path / "out").exists()


class FailingEvery:
    """The real NMPC pursuer whose every n-th solve reports failure (a solver failure mid-mission)."""

    def __init__(self, inner: NMPCPursuer, every: int) -> None:
        self.inner, self.every, self.calls = inner, every, 0
        self.plan_dt = inner.plan_dt

    def solve(self, obs, time_limit=None):
        self.calls += 1
        sol = self.inner.solve(obs, time_limit)
        return sol if self.calls % self.every else sol.replace(success=False, status="Maximum_Iterations_Exceeded")


def test_solver_failures_mid_mission_are_counted_and_the_mission_goes_on(monkeypatch):
    monkeypatch.setitem(registry.CONTROLLERS, "failing_nmpc", registry.Entry(
        NMPCPursuerParams, lambda p, ctx: FailingEvery(NMPCPursuer(p, ctx.model), 4)))
    scenario = load_scenario("ch7-countermeasure", ["uav.controller.type=failing_nmpc"])
    result = run_scenario(scenario)
    m = run_metrics(scenario, result)
    assert m["solver_failures"] == m["solver_solves"] // 4 > 10
    assert m["fallback_previous_plan"] == m["solver_failures"]  # the shifted plan always covers one miss
    assert m["mission_complete"] == 1.0 and m["targets_reached_facility"] == 0


def test_iteration_cap_of_one_fails_every_solve_and_the_reference_takes_over():
    scenario = load_scenario("ch7-countermeasure", ["uav.controller.max_iter=1", "duration=2.0"])
    result = run_scenario(scenario)
    m = run_metrics(scenario, result)
    assert m["solver_failures"] == m["solver_solves"] == 10
    assert m["fallback_reference"] == 10 and m["fallback_safe_hold"] == 0  # no successful plan to shift
    assert result.termination == "duration" and result.t[-1] == pytest.approx(2.0)
    dist = np.linalg.norm(result.uav_pos[-1, 0] - result.target_pos[-1, 0])
    assert dist < np.linalg.norm(result.uav_pos[0, 0] - result.target_pos[0, 0])  # the reference still closes in


@pytest.mark.parametrize("kind", ["nmpc", "gradient", "random_shooting"])
def test_each_controller_flies_the_mission_file_by_its_type_alone(kind):
    scenario = load_scenario("ch7-countermeasure", [f"uav.controller.type={kind}", "duration=2.0"])
    result = run_scenario(scenario)
    updates = result.control_update
    assert result.success[updates].all() and (result.source[updates] == 0).all()
    d = np.linalg.norm(result.uav_pos[:, 0] - result.target_pos[:, 0], axis=1)
    assert d[-1] < d[0] - 5.0
