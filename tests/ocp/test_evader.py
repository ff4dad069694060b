"""Evader maximiser (thesis 3.16-3.23): optimal against an independent brute-force max-min (the Opti form and the
sampling reference at its defaults), rest, inputs, failures."""
from __future__ import annotations

import numpy as np
import pytest

import tests.support.brute_force as bf
from chase.models.params import GroundTargetParams
from chase.ocp.minmax.evader import EvaderMaximiser, EvaderParams, solve_evader
from chase.solvers.sampling import SamplingEvader

N_KIM, N_FLEE = 200, 45  # flee: 45 states in the default suite (three starts each), all 200 in the slow run
REL_TOL = 1e-3  # relative gap |j - j_ref| / j_ref of the Opti evader
SAMPLING_TOL = 1e-4  # the same relative gap of the sampling evader at its defaults (EVADER_SAMPLING)
FEAS_TOL = 1e-6


def target_params(limits: bf.TargetLimits) -> GroundTargetParams:
    return GroundTargetParams(dim=2, v_gmax=limits.v_gmax, ax=limits.ax, ay=limits.ay,
                              turn_rate_max=limits.turn_rate_max)


@pytest.fixture(scope="module")
def evaders() -> dict[tuple[str, str], EvaderMaximiser]:
    return {(name, model): EvaderMaximiser(EvaderParams(dt=bf.DT, v_amax=bf.V_AMAX, target_model=model,
                                                        target=target_params(lim), warm_start=False))
            for name, lim in bf.EVADER_SETS.items() for model in ("kim", "flee")}


@pytest.fixture(scope="module")
def sampling_evaders() -> dict[tuple[str, str], SamplingEvader]:
    return {(name, model): SamplingEvader(EvaderParams(dt=bf.DT, v_amax=bf.V_AMAX, target_model=model,
                                                       target=target_params(lim)))
            for name, lim in bf.EVADER_SETS.items() for model in ("kim", "flee")}


@pytest.mark.parametrize("solver", ["opti", "sampling"])
@pytest.mark.parametrize("model, n", [("kim", N_KIM), ("flee", N_FLEE),
                                      pytest.param("flee", N_KIM, marks=pytest.mark.slow)])
def test_optimal_against_brute_force(evaders, sampling_evaders, solver, model, n):
    failures, active = [], {name: [] for name in bf.EVADER_SETS}
    solvers, tol = (evaders, REL_TOL) if solver == "opti" else (sampling_evaders, SAMPLING_TOL)
    for i, case in enumerate(bf.evader_cases(n)):
        lim = bf.EVADER_SETS[case.limits]
        sol = solvers[(case.limits, model)].solve(case.p_a, case.v_a, case.p_g, case.v_g)
        _, j_ref = bf.evader_reference(case, model)
        cost = bf.evader_cost(case.p_a, case.p_g, case.v_g, bf.V_AMAX, bf.DT, model)
        j = bf.worst_case(cost, sol.u, -1.0)
        violation = lim.violation(case.v_g, sol.u[None], bf.DT)[0]
        if not sol.success or violation > FEAS_TOL or abs(j - j_ref) > tol * j_ref:
            failures.append((i, case.limits, sol.status, violation, (j - j_ref) / j_ref))
        assert sol.cost == pytest.approx(j, rel=1e-7)
        slack = lim.slack(case.v_g, sol.u[None], bf.DT)
        active[case.limits].append({k: bool(v[0] < 1e-5) for k, v in slack.items()})
    assert not failures, failures
    for name, key in (("speed", "speed"), ("box", "box"), ("turn_rate", "turn_rate")):
        share = np.mean([a[key] for a in active[name]])
        assert share >= 0.25, (name, share)


def test_closed_form_equals_dense_grid_minimum(evaders, rng):
    evader = evaders[("box", "kim")]
    for case in bf.evader_cases(30, seed=12):
        a = rng.uniform(-3.0, 3.0, size=(4, 2))
        p = evader.stage.parameters(case.p_a, case.v_a, case.p_g, case.v_g)
        closed = evader.stage.best_response(a, p)
        cost = bf.evader_cost(case.p_a, case.p_g, case.v_g, bf.V_AMAX, bf.DT, "kim")
        np.testing.assert_allclose(closed, [bf.worst_case(cost, ai, -1.0) for ai in a], rtol=1e-9)


def test_reported_uav_heading_attains_the_minimum(evaders):
    for model in ("kim", "flee"):
        case = bf.evader_cases(4, seed=3)[1]
        sol = evaders[(case.limits, model)].solve(case.p_a, case.v_a, case.p_g, case.v_g)
        cost = bf.evader_cost(case.p_a, case.p_g, case.v_g, bf.V_AMAX, bf.DT, model)
        assert cost(sol.u[None], np.array([[sol.extra["theta_a"]]]))[0, 0] == pytest.approx(sol.cost, rel=1e-8)


def test_target_at_rest_uses_a_world_aligned_box(evaders):
    """At rest the heading frame is +x: the box bounds a_x and a_y directly, the speed disc still applies."""
    lim = bf.EVADER_SETS["box"]
    for p_a in ([100.0, 30.0], [-80.0, -120.0], [5.0, 60.0]):
        sol = evaders[("box", "kim")].solve(p_a, [0, 0], [0, 0], [0, 0])
        assert sol.success
        assert lim.violation(np.zeros(2), sol.u[None], bf.DT)[0] <= FEAS_TOL
        assert lim.ax[0] - FEAS_TOL <= sol.u[0] <= lim.ax[1] + FEAS_TOL
        assert lim.ay[0] - FEAS_TOL <= sol.u[1] <= lim.ay[1] + FEAS_TOL


def test_3d_inputs_give_a_planar_acceleration(evaders):
    planar = evaders[("speed", "kim")].solve([120.0, 40.0], [0, 20.0], [0, 0], [10.0, 3.0])
    lifted = evaders[("speed", "kim")].solve([120.0, 40.0, 500.0], [0, 20.0, 0], [0, 0, 50.0], [10.0, 3.0, 0.2])
    assert lifted.u.shape == (3,) and lifted.u[2] == 0.0
    np.testing.assert_allclose(lifted.u[:2], planar.u, atol=1e-7)


def test_one_shot_and_bounds_override_agree():
    state = ([150.0, -60.0], [0, 20.0], [0, 0], [6.0, 2.0])
    narrow = EvaderParams(v_amax=25.0, target=GroundTargetParams(dim=2, v_gmax=10.0, ax=(-1.0, 2.0),
                                                                 ay=(-1.5, 1.5)), warm_start=False)
    wide = EvaderParams(warm_start=False)
    a = EvaderMaximiser(wide).solve(*state, bounds={"v_amax": 25.0, "v_gmax": 10.0, "ax": (-1.0, 2.0),
                                                    "ay": (-1.5, 1.5)})
    b = solve_evader(*state, params=narrow)
    assert a.allclose(b, atol=1e-6)


@pytest.mark.parametrize("kwargs, field", [
    ({"dt": -2.0}, "dt"),
    ({"v_amax": 0.0}, "v_amax"),
    ({"target": "fast"}, "target"),
    ({"target_model": "kim2"}, "target_model"),
    ({"n_starts": -1}, "n_starts"),
    ({"n_edge": 1}, "n_edge"),
    ({"n_grid": 1}, "n_grid"),
    ({"exchange_tol": -1.0}, "exchange_tol"),
    ({"max_rounds": 0}, "max_rounds"),
    ({"eps": 0.0}, "eps"),
    ({"warm_start": 1}, "warm_start"),
    ({"backend": "sqpmethod:gurobi"}, "backend.qpsol"),
])
def test_bad_parameters_rejected(kwargs, field):
    with pytest.raises(ValueError, match=rf"^{field}:") as err:
        EvaderParams(**kwargs)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("bounds, field", [({"v_min": 3.0}, "bounds"), ({"ax": (0.5, 1.0)}, "ax"),
                                           ({"v_gmax": -1.0}, "v_gmax")])
def test_bad_bounds_rejected(evaders, bounds, field):
    with pytest.raises(ValueError, match=rf"^{field}"):
        evaders[("box", "kim")].solve([100.0, 0], [0, 20.0], [0, 0], [5.0, 0], bounds=bounds)
