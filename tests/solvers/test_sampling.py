"""Sampling reference (thesis Algorithm 1): within 1 % of the brute force, projected Armijo descent, switching."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import tests.support.brute_force as bf
from chase.models.params import FixedWingParams, GroundTargetParams
from chase.ocp.minmax.evader import EvaderMaximiser, EvaderParams
from chase.ocp.minmax.tracker import MinMaxTracker, TrackerParams
from chase.ocp.nlp.layout import Layout
from chase.ocp.nlp.stage_problem import StageProblem
from chase.solvers.params import SamplingParams
from chase.solvers.sampling import (
    SamplingEvader,
    SamplingSolver,
    SamplingTracker,
    build_evader,
    build_tracker,
    kronecker,
)

REL_TOL = 1e-2  # the reference is a sampler: 1 % of the brute-force optimum
EVADER_TOL = 1e-4  # the sampling evader at its defaults (closed-form inner minimum, boundary polish)
GRID_TOL = 1e-4  # the brute force's own resolution: a sampler may beat it by this much, no more
FEAS_TOL = 1e-6


def _uav(lim: bf.UavLimits, dim: int = 2) -> FixedWingParams:
    return FixedWingParams(dim=dim, v_min=lim.v_min, v_max=lim.v_max, ux=lim.ux, uy=lim.uy, r_min=lim.r_min,
                           bank_max=lim.bank_max, turn_rate_max=lim.turn_rate_max)


def _target(lim: bf.TargetLimits) -> GroundTargetParams:
    return GroundTargetParams(dim=2, v_gmax=lim.v_gmax, ax=lim.ax, ay=lim.ay, turn_rate_max=lim.turn_rate_max)


@pytest.mark.parametrize("model, n", [("kim", 200), ("flee", 100)])
def test_tracker_within_one_percent(model, n):
    solvers = {name: SamplingTracker(TrackerParams(dt=bf.DT, v_gmax=bf.V_GMAX, target_model=model, uav=_uav(lim)))
               for name, lim in bf.TRACKER_SETS.items()}
    failures = []
    for i, case in enumerate(bf.tracker_cases(n)):
        sol = solvers[case.limits].solve(case.p_a, case.v_a, case.p_g, case.v_g)
        _, j_ref = bf.tracker_reference(case, model)
        j = bf.worst_case(bf.tracker_cost(case.p_a, case.v_a, case.p_g, bf.V_GMAX, bf.DT, model), sol.u, 1.0)
        violation = bf.TRACKER_SETS[case.limits].violation(case.v_a, sol.u[None], bf.DT)[0]
        if not sol.success or violation > FEAS_TOL or not j_ref * (1 - GRID_TOL) <= j <= j_ref * (1 + REL_TOL):
            failures.append((i, case.limits, violation, (j - j_ref) / j_ref))
        assert sol.cost == pytest.approx(j, rel=1e-7)
    assert not failures, failures


@pytest.mark.parametrize("model, n", [("kim", 200), ("flee", 45)])
def test_evader_at_its_defaults_within_1e4_of_the_brute_force(model, n):
    """Relative gaps ``(j - j_ref) / j_ref`` of the worst case at the answer, as the tracker's; ``kim`` has the
    closed-form inner minimum (3.20)-(3.23), ``flee`` the adversary grid."""
    solvers = {name: SamplingEvader(EvaderParams(dt=bf.DT, v_amax=bf.V_AMAX, target_model=model,
                                                 target=_target(lim)))
               for name, lim in bf.EVADER_SETS.items()}
    failures = []
    for i, case in enumerate(bf.evader_cases(n)):
        sol = solvers[case.limits].solve(case.p_a, case.v_a, case.p_g, case.v_g)
        _, j_ref = bf.evader_reference(case, model)
        j = bf.worst_case(bf.evader_cost(case.p_a, case.p_g, case.v_g, bf.V_AMAX, bf.DT, model), sol.u, -1.0)
        violation = bf.EVADER_SETS[case.limits].violation(case.v_g, sol.u[None], bf.DT)[0]
        if not sol.success or violation > FEAS_TOL or not j_ref * (1 - EVADER_TOL) <= j <= j_ref * (1 + GRID_TOL):
            failures.append((i, case.limits, violation, (j - j_ref) / j_ref))
        assert sol.cost == pytest.approx(j, rel=1e-7)
    assert not failures, failures


def test_evader_adversary_grid_stays_available():
    """``SamplingParams()`` is Algorithm 1 as printed, the 72-direction grid for the inner minimum: a sampler
    within 1 % (its old default), further from the optimum than the closed form."""
    target = _target(bf.EVADER_SETS["box"])
    params = EvaderParams(dt=bf.DT, v_amax=bf.V_AMAX, target=target)
    grid, default = SamplingEvader(params, SamplingParams()), SamplingEvader(params)
    assert not grid.solver.params.closed_form_inner and default.solver.params.closed_form_inner
    worse = 0
    for case in [c for c in bf.evader_cases(60) if c.limits == "box"]:
        _, j_ref = bf.evader_reference(case, "kim")
        cost = bf.evader_cost(case.p_a, case.p_g, case.v_g, bf.V_AMAX, bf.DT, "kim")
        j_grid = bf.worst_case(cost, grid.solve(case.p_a, case.v_a, case.p_g, case.v_g).u, -1.0)
        j_default = bf.worst_case(cost, default.solve(case.p_a, case.v_a, case.p_g, case.v_g).u, -1.0)
        assert j_ref * (1 - REL_TOL) <= j_grid <= j_ref * (1 + GRID_TOL)
        worse += j_grid < j_default - 1e-9 * j_ref
    assert worse > 0  # the grid's answers are measurably off where the closed form's are not


def test_native3d_sampling_is_feasible_and_close_to_opti(rng):
    uav = FixedWingParams(dim=3, v_min=20.0, v_max=40.0, ux=(-10.0, 8.0), uy=(-4.0, 4.0), uz=(-0.2, 0.5),
                          r_min=400.0, sigma_max=0.06)
    params = TrackerParams(mode="native3d", v_gmax=16.7, uav=uav, warm_start=False)
    sampling, opti = build_tracker(params, "sampling"), build_tracker(params, "opti")
    assert isinstance(sampling, SamplingTracker) and isinstance(opti, MinMaxTracker)
    for _ in range(6):
        v_a = np.append(rng.uniform(22, 38) * bf.unit(rng.uniform(-np.pi, np.pi)), rng.uniform(-1, 1))
        state = ([0, 0, 500.0], v_a, np.append(rng.normal(0, 300, 2), rng.uniform(0, 100)), np.zeros(3))
        s, o = sampling.solve(*state), opti.solve(*state)
        assert s.success and o.success and s.extra["violation"] <= 1e-8
        assert o.cost * (1 - 1e-6) <= s.cost <= o.cost * (1 + REL_TOL)


# ---------------------------------------------------------------------- the generic solver
def _quadratic(radius: float | None = None) -> StageProblem:
    """``min |u - p|^2`` over the box ``|u_i| <= 2`` (and the disc ``|u| <= radius``), no adversary."""
    u, w, p = ca.SX.sym("u", 2), ca.SX.sym("w", 0), ca.SX.sym("p", 2)
    g = [u - 2, -2 - u] + ([ca.sumsqr(u) - radius**2] if radius is not None else [])
    return StageProblem("quadratic", 2, 0, Layout([("target", 2)]),
                        ca.Function("J", [u, w, p], [ca.sumsqr(u - p)]), "min", None,
                        ca.Function("g", [u, p], [ca.vertcat(*g)]),
                        ca.Function("box", [p], [ca.DM([-2.0, -2.0]), ca.DM([2.0, 2.0])]))


def test_armijo_descent_reaches_an_interior_optimum():
    target = np.array([0.3137, -0.7711])
    solver = SamplingSolver(_quadratic())
    sol = solver.solve(target)
    unit = kronecker(SamplingParams().n_sam, 2)
    nearest_sample = np.min(np.linalg.norm(-2 + 4 * unit - target, axis=1))
    assert sol.success and sol.iterations > 0 and sol.extra["source"] == "interior"
    assert np.linalg.norm(sol.u - target) < 1e-5 < nearest_sample


def test_projected_descent_never_leaves_the_feasible_set():
    """The optimum of the cost, (3, 0), lies outside the unit disc: the answer is on its boundary."""
    sol = SamplingSolver(_quadratic(radius=1.0)).solve(np.array([3.0, 0.0]))
    assert sol.success and sol.extra["violation"] <= SamplingParams().feas_tol
    assert np.linalg.norm(sol.u) <= 1.0 + 1e-9
    assert 4.0 <= sol.cost <= 4.0 * (1 + 1e-3)


def test_no_feasible_sample_returns_the_least_violating():
    u, w, p = ca.SX.sym("u", 2), ca.SX.sym("w", 0), ca.SX.sym("p", 1)
    problem = StageProblem("empty", 2, 0, Layout([("q", 1)]), ca.Function("J", [u, w, p], [u[0]]), "min", None,
                           ca.Function("g", [u, p], [ca.sumsqr(u) + p]),
                           ca.Function("box", [p], [ca.DM([-1.0, -1.0]), ca.DM([1.0, 1.0])]))
    sol = SamplingSolver(problem).solve([1.0])
    assert not sol.success and sol.status == "no_feasible_sample"
    assert np.linalg.norm(sol.u) < 0.1


def test_kronecker_points_fill_the_unit_cube():
    pts = kronecker(1000, 3)
    assert pts.shape == (1000, 3) and np.all((pts >= 0) & (pts < 1))
    counts = np.histogramdd(pts, bins=2)[0]  # low discrepancy: each octant holds about 1/8
    assert np.all(np.abs(counts - 125) < 10)


@pytest.mark.parametrize("kwargs, field", [
    ({"n_sam": 0}, "n_sam"),
    ({"n_edge": 1}, "n_edge"),
    ({"n_rays": -1}, "n_rays"),
    ({"bisect_rounds": 0}, "bisect_rounds"),
    ({"n_adversary": 2}, "n_adversary"),
    ({"max_iter": -1}, "max_iter"),
    ({"armijo_c": 0.0}, "armijo_c"),
    ({"armijo_beta": 1.0}, "armijo_beta"),
    ({"step_tol": 0.0}, "step_tol"),
    ({"feas_tol": -1.0}, "feas_tol"),
    ({"closed_form_inner": 1}, "closed_form_inner"),
    ({"boundary_polish": "yes"}, "boundary_polish"),
])
def test_bad_parameters_rejected(kwargs, field):
    with pytest.raises(ValueError, match=rf"^{field}") as err:
        SamplingParams(**kwargs)
    assert "\n" not in str(err.value)


def test_builders_switch_solver_and_reject_unknown_names():
    assert isinstance(build_evader(EvaderParams(), "opti"), EvaderMaximiser)
    assert isinstance(build_evader(EvaderParams(), "sampling", SamplingParams(n_sam=200)), SamplingEvader)
    with pytest.raises(ValueError, match="^solver"):
        build_tracker(TrackerParams(), "gradient")


def test_boundary_turn_radius_equals_the_models_bit_for_bit():
    from chase.models.fixed_wing import FixedWing
    from chase.ocp.minmax.tracker_problem import effective_turn_radius
    rng = np.random.default_rng(3)
    for dim in (2, 3):
        model = FixedWing(FixedWingParams(dim=dim))
        for _ in range(300):
            v = rng.normal(0, 20, dim) * rng.choice([1e-3, 1, 10])
            r_min, bank = rng.uniform(10, 300), rng.uniform(0.05, 1.5)
            assert effective_turn_radius(v, r_min, bank, model.params.g) == float(model.r_eff(v, r_min, bank))
