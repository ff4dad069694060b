"""Min-max tracker (thesis 3.12-3.15): optimal against an independent brute force, warm starts, 3D modes, failures."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import minimize

import tests.support.brute_force as bf
from chase.models.params import FixedWingParams
from chase.ocp.minmax.tracker import MinMaxTracker, TrackerParams, solve_minmax
from chase.ocp.minmax.tracker_stage import TRACKER_BACKEND
from chase.ocp.nlp.backend import Backend
from chase.ocp.nlp.solution import FALLBACK_FROM

N_KIM, N_FLEE = 200, 100  # flee: 100 states in the default suite, all 200 in the slow run
REL_TOL = 1e-3  # 0.1 % of the brute-force optimum
FEAS_TOL = 1e-6  # m/s, m/s^2


def uav_params(limits: bf.UavLimits, dim: int = 2) -> FixedWingParams:
    return FixedWingParams(dim=dim, v_min=limits.v_min, v_max=limits.v_max, ux=limits.ux, uy=limits.uy,
                           r_min=limits.r_min, bank_max=limits.bank_max, turn_rate_max=limits.turn_rate_max)


@pytest.fixture(scope="module")
def trackers() -> dict[tuple[str, str], MinMaxTracker]:
    return {(name, model): MinMaxTracker(TrackerParams(dt=bf.DT, v_gmax=bf.V_GMAX, target_model=model,
                                                       uav=uav_params(lim), warm_start=False))
            for name, lim in bf.TRACKER_SETS.items() for model in ("kim", "flee")}


@pytest.mark.parametrize("model, n", [("kim", N_KIM), ("flee", N_FLEE),
                                      pytest.param("flee", N_KIM, marks=pytest.mark.slow)])
def test_optimal_against_brute_force(trackers, model, n):
    failures, active = [], {name: [] for name in bf.TRACKER_SETS}
    for i, case in enumerate(bf.tracker_cases(n)):
        lim = bf.TRACKER_SETS[case.limits]
        sol = trackers[(case.limits, model)].solve(case.p_a, case.v_a, case.p_g, case.v_g)
        _, j_ref = bf.tracker_reference(case, model)
        cost = bf.tracker_cost(case.p_a, case.v_a, case.p_g, bf.V_GMAX, bf.DT, model)
        j = bf.worst_case(cost, sol.u, 1.0)
        violation = lim.violation(case.v_a, sol.u[None], bf.DT)[0]
        if not sol.success or violation > FEAS_TOL or abs(j - j_ref) > REL_TOL * j_ref:
            failures.append((i, case.limits, sol.status, violation, (j - j_ref) / j_ref))
        assert sol.cost == pytest.approx(j, rel=1e-7)
        slack = lim.slack(case.v_a, sol.u[None], bf.DT)
        active[case.limits].append({k: bool(v[0] < 1e-5) for k, v in slack.items()})
    assert not failures, failures
    # Each constraint set exercises its own constraint at the optimum in a good share of the states.
    for name, key in (("speed", "speed"), ("curvature", "curvature"), ("box", "box")):
        share = np.mean([a[key] for a in active[name]])
        assert share >= 0.25, (name, share)


def test_closed_form_equals_dense_grid_2d(trackers, rng):
    tracker = trackers[("curvature", "kim")]
    for case in bf.tracker_cases(30, seed=11):
        u = rng.uniform(-6.0, 6.0, size=(4, 2))
        closed = tracker.worst_case(u, case.p_a, case.v_a, case.p_g, case.v_g)
        cost = bf.tracker_cost(case.p_a, case.v_a, case.p_g, bf.V_GMAX, bf.DT, "kim")
        grid = [bf.worst_case(cost, ui, 1.0) for ui in u]
        np.testing.assert_allclose(closed, grid, rtol=1e-9)


def _sphere_max(f, n_el: int = 91, n_az: int = 180) -> float:
    """``max f(e)`` over the unit sphere: a latitude-longitude grid, then Nelder-Mead on the angles."""
    el, az = np.meshgrid(np.linspace(-np.pi / 2, np.pi / 2, n_el), np.linspace(-np.pi, np.pi, n_az), indexing="ij")
    e = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], axis=-1)
    vals = f(e.reshape(-1, 3))
    k = int(np.argmax(vals))

    def neg(x: np.ndarray) -> float:
        d = np.array([math.cos(x[0]) * math.cos(x[1]), math.cos(x[0]) * math.sin(x[1]), math.sin(x[0])])
        return -float(f(d[None])[0])

    res = minimize(neg, [el.ravel()[k], az.ravel()[k]], method="Nelder-Mead",
                   options={"xatol": 1e-12, "fatol": 1e-14, "maxiter": 4000})
    return max(-res.fun, float(vals[k]))


def test_native3d_closed_form_equals_dense_sphere_grid(rng):
    tracker = MinMaxTracker(TrackerParams(mode="native3d", v_gmax=bf.V_GMAX))
    c = bf.V_GMAX * bf.DT
    for _ in range(12):
        p_a, v_a = rng.normal(0, 50, 3), np.append(rng.uniform(-15, 15, 2), rng.uniform(-1, 1))
        p_g, u = p_a + rng.normal(0, 120, 3), rng.uniform(-4, 4, 3)
        p_a1 = p_a + v_a * bf.DT
        p_a2 = p_a1 + (v_a + u * bf.DT) * bf.DT

        def j(e: np.ndarray, p_g=p_g, p_a1=p_a1, p_a2=p_a2) -> np.ndarray:
            g1 = p_g + c * e
            return np.sum((g1 - p_a1) ** 2, axis=1) + np.sum((g1 - p_a2) ** 2, axis=1)

        closed = tracker.worst_case(u, p_a, v_a, p_g, np.zeros(3))[0]
        assert closed == pytest.approx(_sphere_max(j), rel=1e-9)


@pytest.mark.parametrize("model", ["kim", "flee"])
def test_warm_start_takes_fewer_iterations(model):
    uav = FixedWingParams(dim=2, v_min=10.0, v_max=20.0, r_min=100.0)
    warm = MinMaxTracker(TrackerParams(target_model=model, uav=uav))
    cold = MinMaxTracker(TrackerParams(target_model=model, uav=uav, warm_start=False))
    p_a, v_a, p_g, v_g = np.zeros(2), np.array([15.0, 0.0]), np.array([150.0, 80.0]), np.array([5.0, 3.0])
    its_warm = its_cold = 0
    for _ in range(25):  # a slowly evolving closed loop, 0.2 s per step
        sw = warm.solve(p_a, v_a, p_g, v_g)
        sc = cold.solve(p_a, v_a, p_g, v_g)
        assert sw.success and sc.success
        assert sw.cost == pytest.approx(sc.cost, rel=1e-6)
        its_warm += sw.iterations
        its_cold += sc.iterations
        p_a, v_a, p_g = p_a + v_a * 0.2 + 0.02 * sw.u, v_a + 0.2 * sw.u, p_g + 0.2 * v_g
    assert its_warm < 0.8 * its_cold, (its_warm, its_cold)


@pytest.mark.parametrize("model", ["kim", "flee"])
def test_refine_keeps_the_last_result_without_solving_it_again(trackers, model):
    tracker = trackers[("speed", model)]
    nlp, problem = tracker._nlp, tracker.problem
    # slow, with the target behind: the lower speed band binds and the reverse turn competes
    p = tracker.stage.state([0.0, 0.0], [10.5, 0.0], [-60.0, 30.0], [2.0, 1.0]).p
    first = nlp.solve(p, warm=False)
    same = nlp.refine(p, [])
    assert same.iterations == 0 and np.array_equal(same.u, first.u) and same.phi == first.phi
    starts = problem.boundary(p, 40)[::7]
    best = nlp.refine(p, starts)
    assert best.iterations > 0 and best.phi <= first.phi + 1e-9 * max(1.0, abs(first.phi))
    assert min(nlp.solve(p, [s], warm=False).phi for s in starts) >= best.phi - 1e-9 * max(1.0, abs(best.phi))
    with pytest.raises(ValueError, match="refine: p must be"):
        nlp.refine(p + 1.0, starts)


# ---------------------------------------------------------------------- 3D
def _lift(v: np.ndarray) -> np.ndarray:
    return np.append(v, 0.0)


@pytest.mark.parametrize("model", ["kim", "flee"])
def test_moving_frame_and_native3d_reduce_to_2d_when_planar(trackers, model):
    lim = bf.TRACKER_SETS["curvature"]
    frame = MinMaxTracker(TrackerParams(mode="moving_frame", target_model=model, v_gmax=bf.V_GMAX,
                                        uav=uav_params(lim, dim=3)))
    native = MinMaxTracker(TrackerParams(mode="native3d", target_model=model, v_gmax=bf.V_GMAX,
                                         uav=uav_params(lim, dim=3)))
    for case in bf.tracker_cases(12, seed=7)[1::3]:  # the "curvature" cases
        flat = trackers[("curvature", model)].solve(case.p_a, case.v_a, case.p_g, case.v_g)
        state = [_lift(case.p_a) + [0, 0, 300.0], _lift(case.v_a), _lift(case.p_g) + [0, 0, 300.0], _lift(case.v_g)]
        for sol in (frame.solve(*state), native.solve(*state)):
            assert sol.success
            assert sol.cost == pytest.approx(flat.cost, rel=1e-6)
            if model == "kim":
                np.testing.assert_allclose(sol.u, np.append(flat.u, 0.0), atol=2e-5)
            # flee's worst case is known to the exchange tolerance (1e-6 of its value) and is flat near its
            # minimiser (1e-8 of the value over 1e-2 m/s^2 of u): only its value is sharply defined.
        assert frame.solve(*state).extra["frame"] == "moving"


def test_moving_frame_follows_algorithm_2(rng):
    """Non-planar: the control is D_Rm [u_m, 0] with u_m the planar answer in the frame of (3.24)."""
    frame = MinMaxTracker(TrackerParams(mode="moving_frame", v_gmax=bf.V_GMAX))
    planar = MinMaxTracker(TrackerParams(v_gmax=bf.V_GMAX))
    from chase.ocp.minmax.moving_frame import MAX_TILT

    checked = 0
    while checked < 5:
        p_a, p_g = np.array([0.0, 0.0, 500.0]), rng.normal(0, 150, 3) + [0, 0, 50.0]
        v_a = np.array([15.0, 0.0, 0.0]) + rng.normal(0, 1, 3)
        v_g = rng.normal(0, 6, 3)
        x_m = v_g / np.linalg.norm(v_g)
        z_m = np.cross(v_a, v_g) / np.linalg.norm(np.cross(v_a, v_g))
        z_m *= np.sign(z_m[2])
        if z_m[2] < np.cos(MAX_TILT):
            continue  # a near-vertical plane: the horizontal fallback applies (tested separately)
        checked += 1
        d = np.column_stack([x_m, np.cross(z_m, x_m), z_m])
        ref = planar.solve([0, 0], (d.T @ v_a)[:2], (d.T @ (p_g - p_a))[:2], (d.T @ v_g)[:2])
        sol = frame.solve(p_a, v_a, p_g, v_g)
        np.testing.assert_allclose(sol.u, d @ np.append(ref.u, 0.0), atol=2e-5)
        assert abs(sol.u @ z_m) < 1e-9


@pytest.mark.parametrize("v_g", [[30.0, 6.0, 2.0], [0.0, 0.0, 0.0], [-15.0, -3.0, -1.0]],
                         ids=["parallel", "target_at_rest", "antiparallel"])
def test_moving_frame_degenerate_velocities_fall_back_to_horizontal(v_g):
    lim = bf.TRACKER_SETS["curvature"]
    uav = uav_params(lim, dim=3)
    tracker = MinMaxTracker(TrackerParams(mode="moving_frame", v_gmax=bf.V_GMAX, uav=uav))
    v_a = np.array([15.0, 3.0, 1.0])
    sol = tracker.solve([0, 0, 500.0], v_a, [200.0, -100.0, 60.0], v_g)
    assert sol.success and sol.extra["frame"] == "horizontal"
    assert np.all(np.isfinite(sol.u)) and sol.u[2] == 0.0
    assert lim.violation(v_a[:2], sol.u[None, :2], bf.DT)[0] <= FEAS_TOL
    assert sol.extra["violation"] <= FEAS_TOL


def test_native3d_respects_the_3d_envelope(rng):
    uav = FixedWingParams(dim=3, v_min=20.0, v_max=40.0, ux=(-10.0, 8.0), uy=(-4.0, 4.0), uz=(-0.2, 0.5),
                          r_min=400.0, sigma_max=0.06)
    tracker = MinMaxTracker(TrackerParams(mode="native3d", v_gmax=16.7, uav=uav, warm_start=False))
    lim = bf.UavLimits(v_min=20.0, v_max=40.0, ux=(-10.0, 8.0), uy=(-4.0, 4.0), r_min=400.0)
    for _ in range(10):
        v_a = np.append(rng.uniform(22, 38) * bf.unit(rng.uniform(-np.pi, np.pi)), rng.uniform(-1, 1))
        p_g = np.append(rng.normal(0, 300, 2), rng.uniform(0, 100))
        sol = tracker.solve([0, 0, 500.0], v_a, p_g, np.zeros(3))
        assert sol.success
        assert lim.violation(v_a[:2], sol.u[None, :2], bf.DT)[0] <= FEAS_TOL
        assert -0.2 - FEAS_TOL <= sol.u[2] <= 0.5 + FEAS_TOL
        v1 = v_a + sol.u * bf.DT
        assert abs(v1[2]) <= math.tan(0.06) * math.hypot(v1[0], v1[1]) + FEAS_TOL
        assert np.linalg.norm(sol.extra["direction"]) == pytest.approx(1.0)


# ---------------------------------------------------------------------- failures and inputs
@pytest.mark.parametrize("model", ["kim", "flee"])
def test_unreachable_speed_band_returns_least_violating(model):
    """From 10 m/s with u_x <= 2 the band [20, 30] m/s cannot be reached in one 2 s step."""
    lim = bf.UavLimits(v_min=20.0, v_max=30.0, ux=(-2.0, 2.0), uy=(-3.0, 3.0))
    tracker = MinMaxTracker(TrackerParams(target_model=model, uav=uav_params(lim), v_gmax=bf.V_GMAX))
    v_a = np.array([10.0, 0.0])
    sol = tracker.solve([0, 0], v_a, [150.0, 60.0], [0, 0])
    assert not sol.success and sol.extra["violation"] > 0
    grid = np.stack(np.meshgrid(np.linspace(-2, 2, 81), np.linspace(-3, 3, 121)), -1).reshape(-1, 2)
    best = lim.violation(v_a, grid, bf.DT).min()
    assert lim.violation(v_a, sol.u[None], bf.DT)[0] <= best + 1e-6
    # full thrust, and a full turn, which also adds speed in the Euler step
    np.testing.assert_allclose(np.abs(sol.u), [2.0, 3.0], atol=1e-4)


def test_iteration_limit_never_raises():
    tracker = MinMaxTracker(TrackerParams(target_model="flee", backend=Backend(max_iter=1), fallback=None))
    sol = tracker.solve([0, 0], [15.0, 0.0], [120.0, 90.0], [0, 0])
    assert not sol.success and FALLBACK_FROM not in sol.extra
    assert np.all(np.isfinite(sol.u)) and np.isfinite(sol.cost)


@pytest.mark.parametrize("model", ["kim", "flee"])
def test_the_fallback_backend_solves_where_the_backend_fails_and_says_so(model):
    state = ([0, 0], [15.0, 0.0], [120.0, 90.0], [0, 0])
    failing = Backend("sqpmethod", max_iter=1)
    tracker = MinMaxTracker(TrackerParams(target_model=model, backend=failing, warm_start=False))
    reference = MinMaxTracker(TrackerParams(target_model=model, backend="ipopt", fallback=None, warm_start=False))
    sol, ref = tracker.solve(*state), reference.solve(*state)
    assert sol.success and sol.extra[FALLBACK_FROM].startswith("sqpmethod: ")
    assert sol.cost == pytest.approx(ref.cost, rel=1e-7)
    fine = MinMaxTracker(TrackerParams(target_model=model, warm_start=False)).solve(*state)
    assert fine.success and FALLBACK_FROM not in fine.extra


def test_the_fallback_starts_warm_from_the_sqp_solution_with_its_cone_multiplier_carried_over():
    # kim's cone row is |a| <= tau for the SQP and |a|^2 / tau <= tau for IPOPT: at |a| = tau the second's
    # gradient is twice the first's, so IPOPT's multiplier is half the SQP's
    state = ([0, 0], [15.0, 0.0], [120.0, 90.0], [0, 0])
    sqp = MinMaxTracker(TrackerParams(warm_start=False))
    ipopt = MinMaxTracker(TrackerParams(backend="ipopt", fallback=None, warm_start=False))
    a, b = sqp.solve(*state), ipopt.solve(*state)
    assert a.success and b.success and FALLBACK_FROM not in a.extra
    mine, theirs = sqp._nlp._previous, ipopt._nlp._previous
    row = sqp._nlp._cone_row
    assert row >= 0 and abs(mine.lam_g[row]) > 1.0
    carried = sqp._nlp._dual(mine, sqp._nlp.fallback_compiled())
    np.testing.assert_allclose(carried, theirs.lam_g, rtol=1e-4, atol=1e-6 * np.abs(theirs.lam_g).max())
    assert sqp._nlp._dual(mine, sqp._nlp.compiled) is mine.lam_g  # the same form: as it is


def test_a_failing_backend_is_answered_by_the_fallbacks_warm_chain():
    # every SQP solve fails; IPOPT answers each update warm from the previous answer, as IPOPT alone would
    failing = Backend("sqpmethod", "qpoases", max_iter=1, options=TRACKER_BACKEND.options)
    tracker = MinMaxTracker(TrackerParams(backend=failing))
    alone = MinMaxTracker(TrackerParams(backend="ipopt", fallback=None))
    p_a, v_a, p_g, v_g = np.zeros(2), np.array([15.0, 0.0]), np.array([150.0, 80.0]), np.array([5.0, 3.0])
    for _ in range(8):
        sol, ref = tracker.solve(p_a, v_a, p_g, v_g), alone.solve(p_a, v_a, p_g, v_g)
        assert sol.success and sol.extra[FALLBACK_FROM].startswith("sqpmethod: ")
        assert sol.cost == pytest.approx(ref.cost, rel=1e-7)
        p_a, v_a, p_g = p_a + v_a * 0.2 + 0.02 * sol.u, v_a + 0.2 * sol.u, p_g + 0.2 * v_g
    assert True in tracker._nlp.fallback_compiled()._solvers  # IPOPT's warm-start solver was used


def test_a_converged_solve_beats_an_unconverged_one_within_the_solvers_accuracy(trackers):
    # ch5-climb: an SQP restarted at its own optimum stalled 1e-12 (relative) below it
    from chase.ocp.nlp.minmax_nlp import _Candidate
    nlp = trackers[("box", "kim")]._nlp
    u, x, phi = np.array([-5.0, 0.013]), np.zeros(3), 570.5279302

    def candidate(value: float, success: bool) -> _Candidate:
        return _Candidate(u, value, None, 0.0, success, "Solve_Succeeded" if success else "stalled", 1, x=x)

    done = candidate(phi, True)
    assert nlp._pick([done, candidate(phi * (1 - 1e-12), False)]) is done
    lower = candidate(phi * (1 - 1e-6), False)  # beyond the accuracy the better point is kept
    assert nlp._pick([done, lower]) is lower


def test_bounds_override_matches_a_rebuilt_tracker():
    base = TrackerParams(uav=FixedWingParams(dim=2, v_min=10.0, v_max=40.0, r_min=100.0), warm_start=False)
    narrow = TrackerParams(uav=FixedWingParams(dim=2, v_min=10.0, v_max=15.0, ux=(-2.0, 3.0), r_min=150.0),
                           v_gmax=12.0, warm_start=False)
    state = ([0, 0], [14.0, 2.0], [250.0, -40.0], [0, 0])
    a = MinMaxTracker(base).solve(*state, bounds={"v_max": 15.0, "ux": (-2.0, 3.0), "r_min": 150.0,
                                                  "v_gmax": 12.0})
    b = MinMaxTracker(narrow).solve(*state)
    np.testing.assert_allclose(a.u, b.u, atol=1e-6)
    assert a.cost == pytest.approx(b.cost, rel=1e-9)
    assert solve_minmax(*state, params=narrow).allclose(b, atol=1e-6)


def test_worst_case_is_vectorised_and_matches_the_solution(trackers, rng):
    for model in ("kim", "flee"):
        tracker = trackers[("box", model)]
        case = bf.tracker_cases(3, seed=3)[2]
        sol = tracker.solve(case.p_a, case.v_a, case.p_g, case.v_g)
        u = np.vstack([sol.u, rng.uniform(-3, 3, size=(6, 2))])
        values = tracker.worst_case(u, case.p_a, case.v_a, case.p_g, case.v_g)
        assert values.shape == (7,) and values[0] == pytest.approx(sol.cost, rel=1e-9)
        cost = bf.tracker_cost(case.p_a, case.v_a, case.p_g, bf.V_GMAX, bf.DT, model)
        np.testing.assert_allclose(values, [bf.worst_case(cost, ui, 1.0) for ui in u], rtol=1e-8)
        # The reported worst heading attains the worst case.
        theta = np.array([sol.extra["theta"]])
        assert cost(sol.u[None], theta[None])[0, 0] == pytest.approx(sol.cost, rel=1e-8)


@pytest.mark.parametrize("kwargs, field", [
    ({"dt": 0.0}, "dt"),
    ({"v_gmax": -1.0}, "v_gmax"),
    ({"target_model": "smart"}, "target_model"),
    ({"mode": "4d"}, "mode"),
    ({"mode": "native3d", "uav": FixedWingParams(dim=2)}, "uav"),
    ({"n_grid": 2}, "n_grid"),
    ({"n_grid": 32, "n_dense": 16}, "n_dense"),
    ({"exchange_tol": 0.0}, "exchange_tol"),
    ({"max_rounds": 0}, "max_rounds"),
    ({"eps": -1e-3}, "eps"),
    ({"warm_start": "yes"}, "warm_start"),
    ({"n_starts": -1}, "n_starts"),
    ({"backend": "snopt"}, "backend.name"),
])
def test_bad_parameters_rejected(kwargs, field):
    with pytest.raises(ValueError, match=rf"^{field}:") as err:
        TrackerParams(**kwargs)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("call, field", [
    (lambda t: t.solve([0, 0], [15, 0], [100, 0], [0, 0], bounds={"v_stall": 9.0}), "bounds"),
    (lambda t: t.solve([0, 0], [15, 0], [100, 0], [0, 0], bounds={"v_min": 30.0}), "bounds"),
    (lambda t: t.solve([0, 0], [15, 0], [100, 0], [0, 0], bounds={"ux": (1.0, 2.0)}), "ux"),
    (lambda t: t.solve([0, 0, 0], [15, 0], [100, 0], [0, 0]), "uav_pos"),
    (lambda t: t.solve([0, 0], [15, np.nan], [100, 0], [0, 0]), "uav_vel"),
])
def test_bad_inputs_rejected(trackers, call, field):
    with pytest.raises(ValueError, match=rf"^{field}") as err:
        call(trackers[("speed", "kim")])
    assert "\n" not in str(err.value)


def test_r_min_override_needs_the_curvature_limit(trackers):
    with pytest.raises(ValueError, match="r_min"):
        trackers[("box", "kim")].solve([0, 0], [15, 0], [100, 0], [0, 0], bounds={"r_min": 50.0})


def test_the_default_backend_is_sqp_with_an_ipopt_fallback():
    params = TrackerParams()
    assert (params.backend.name, params.backend.qpsol) == ("sqpmethod", "qpoases")
    assert params.fallback is not None and params.fallback.name == "ipopt"


@pytest.mark.parametrize("backend", ["sqpmethod", "sqpmethod:osqp", TRACKER_BACKEND])
def test_sqp_backends_agree_with_ipopt(backend):
    for model in ("kim", "flee"):
        kwargs = {"dt": bf.DT, "v_gmax": bf.V_GMAX, "target_model": model, "fallback": None, "warm_start": False,
                  "uav": uav_params(bf.TRACKER_SETS["curvature"])}
        sqp = MinMaxTracker(TrackerParams(backend=backend, **kwargs))
        ipopt = MinMaxTracker(TrackerParams(backend="ipopt", **kwargs))
        for case in bf.tracker_cases(6, seed=9)[1::3]:
            a = sqp.solve(case.p_a, case.v_a, case.p_g, case.v_g)
            b = ipopt.solve(case.p_a, case.v_a, case.p_g, case.v_g)
            assert a.success and a.cost == pytest.approx(b.cost, rel=1e-6)


def test_moving_frame_falls_back_when_the_plane_would_tilt_past_the_limit():
    """Equal planar headings, different climb rates: (3.24)'s plane is near vertical.

    Without the tilt limit the upward flip of ``z_m`` reverses the frame's lateral
    axis between two nearly equal states; with it both use the horizontal plane.
    """
    from chase.ocp.minmax.moving_frame import MAX_TILT, moving_frame

    v_g = np.array([10.0, 0.0, 0.0])
    frames = [moving_frame(np.array([20.0, side * 1e-3, 1.0]), v_g) for side in (1.0, -1.0)]
    for rotation, fell_back in frames:
        assert fell_back
        np.testing.assert_allclose(rotation[:, 2], [0.0, 0.0, 1.0])
    np.testing.assert_allclose(frames[0][0], frames[1][0])
    # A moderately tilted engagement keeps the thesis' frame.
    rotation, fell_back = moving_frame(np.array([20.0, 5.0, 1.0]), np.array([10.0, 0.0, 0.5]))
    assert not fell_back and rotation[2, 2] >= np.cos(MAX_TILT)
