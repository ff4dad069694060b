"""Adaptive optimisation (thesis 5.6): the heuristic steps and clamps, the PD adaptation, the layer."""
from __future__ import annotations

import math

import numpy as np
import pytest

from chase.models import FixedWingParams
from chase.ocp.minmax.tracker import MinMaxTracker, TrackerParams
from chase.ocp.nlp.solution import Solution
from chase.solvers.adaptive import (
    TRACKER_KEYS,
    AdaptiveLayer,
    HeuristicAdaptive,
    HeuristicAdaptiveParams,
    PDAdaptive,
    PDAdaptiveParams,
)
from chase.solvers.observation import Observation


def _at(adapter, d: float) -> dict:
    """Update with the target ``d`` metres east of a UAV at the origin."""
    return adapter.update(np.zeros(3), np.array([8.0, 0.0, 0.0]), np.array([d, 0.0, 0.0]), np.zeros(3))


def _values(b: dict) -> tuple:
    return b["v_min"], b["v_max"], b["r_min"], b["n_sam"]


# Chapter 5's tracker (5-10 m/s, r_min 10 m), 1000 samples; default clamps (v_stall 4, v_max_limit 20).
HEURISTIC_SEQUENCE = [
    (5.0, (4.0, 9.0, 10.5, 1050)),  # d < 10: slow down, widen, sample more; v_min stops at v_stall
    (5.0, (4.0, 8.0, 11.0, 1100)),  # cumulative: v_max steps again, v_min stays clamped
    (10.0, (4.0, 8.0, 11.0, 1100)),  # 10 <= d <= 20: unchanged
    (20.0, (4.0, 8.0, 11.0, 1100)),
    (30.0, (5.0, 9.0, 10.5, 1050)),  # d > 20: speed up, tighten, sample less
    (30.0, (6.0, 10.0, 10.0, 1000)),
    (30.0, (7.0, 11.0, 9.5, 950)),
]


def test_heuristic_steps_by_distance():
    adapter = HeuristicAdaptive(HeuristicAdaptiveParams(), v_min=5.0, v_max=10.0, r_min=10.0, n_sam=1000)
    for d, expected in HEURISTIC_SEQUENCE:
        assert _values(_at(adapter, d)) == pytest.approx(expected), d
    adapter.reset()
    assert _values(_at(adapter, 15.0)) == (5.0, 10.0, 10.0, 1000)


@pytest.mark.parametrize(("initial", "d", "expected"), [
    ((4.5, 10.0, 10.0, 1000), 5.0, (4.0, 9.0, 10.5, 1050)),  # v_min >= v_stall, not 3.5 (nor -10)
    ((4.5, 4.5, 10.0, 1000), 5.0, (4.0, 4.0, 10.5, 1050)),  # v_max >= v_stall too, and v_min <= v_max
    ((5.0, 19.5, 10.0, 1000), 30.0, (6.0, 20.0, 9.5, 950)),  # v_max <= v_max_limit (5.25b)
    ((19.5, 19.8, 10.0, 1000), 30.0, (20.0, 20.0, 9.5, 950)),  # v_min <= v_max at the top
    ((5.0, 10.0, 1.2, 1000), 30.0, (6.0, 11.0, 1.0, 950)),  # r_min >= 1 (5.25c)
    ((5.0, 10.0, 99.8, 1000), 5.0, (4.0, 9.0, 100.0, 1050)),  # r_min <= r_min_ceiling
    ((5.0, 10.0, 10.0, 80), 30.0, (6.0, 11.0, 9.5, 50)),  # n_sam >= 50 (5.25d)
    ((5.0, 10.0, 10.0, 4990), 5.0, (4.0, 9.0, 10.5, 5000)),  # n_sam <= n_sam_max
])
def test_heuristic_clamps(initial, d, expected):
    v_min, v_max, r_min, n_sam = initial
    adapter = HeuristicAdaptive(HeuristicAdaptiveParams(), v_min, v_max, r_min, n_sam)
    assert _values(_at(adapter, d)) == pytest.approx(expected)


def test_heuristic_printed_reading_offsets_the_initial_values():
    adapter = HeuristicAdaptive(HeuristicAdaptiveParams(cumulative=False), 6.0, 10.0, 10.0, 1000)
    for _ in range(3):
        assert _values(_at(adapter, 5.0)) == (5.0, 9.0, 10.5, 1050)
    assert _values(_at(adapter, 30.0)) == (7.0, 11.0, 9.5, 950)


def test_heuristic_bounds_always_valid(rng):
    p = HeuristicAdaptiveParams(v_stall=4.0, v_max_limit=15.0)
    for _ in range(20):
        v_min = rng.uniform(4.0, 15.0)
        adapter = HeuristicAdaptive(p, v_min, rng.uniform(v_min, 15.0), rng.uniform(1.0, 100.0),
                                    int(rng.integers(50, 5000)))
        for d in rng.uniform(0.0, 40.0, size=60):
            b = _at(adapter, d)
            assert p.v_stall <= b["v_min"] <= b["v_max"] <= p.v_max_limit
            assert p.r_min_floor <= b["r_min"] <= p.r_min_ceiling
            assert p.n_sam_min <= b["n_sam"] <= p.n_sam_max and isinstance(b["n_sam"], int)


def test_pd_first_update_by_hand():
    """At rest, target due east: v_err = 10 e, u_ap = u_max e, v_ap = u_ap t_pred = 5 m/s: the band's floor."""
    adapter = PDAdaptive(PDAdaptiveParams(k_p=1.0, k_d=0.2, t_pred=1.0, u_max=5.0, v_max_limit=10.0),
                         v_min=5.0, v_max=10.0, r_min=10.0)
    b = adapter.update(np.zeros(3), np.zeros(3), np.array([100.0, 0.0, 0.0]), np.zeros(3))
    np.testing.assert_allclose(b["u_ap"], [5.0, 0.0, 0.0])
    np.testing.assert_allclose(b["v_ap"], [5.0, 0.0, 0.0])
    assert (b["v_min"], b["v_max"], b["r_min"]) == pytest.approx((5.0, 10.0, 10.0))


@pytest.mark.parametrize(("target_x", "expected"), [
    # ahead: v_err = 10 - 8 + 0.2 (0 - 8) = 0.4, u_ap = 0.4, v_ap = 8.4 m/s: fly at least 8.4 m/s
    (100.0, (8.4, 10.0)),
    # behind: v_err = -10 - 8 - 1.6 = -19.6, u_ap = -5, v_ap = 3 m/s, below the stall speed: the floor stays
    # at v_stall and the band open to v_a_max (the re-centred band of the old reading was [5, 5])
    (-100.0, (5.0, 10.0)),
])
def test_pd_required_speed_is_the_floor_of_the_band(target_x, expected):
    """UAV at 8 m/s East, target hovering 100 m East or West; k_p 1, k_d 0.2, t_pred 1 s, u_max 5, band [5, 10]."""
    adapter = PDAdaptive(PDAdaptiveParams(v_stall=5.0, v_max_limit=10.0), 5.0, 10.0, 10.0)
    b = adapter.update(np.zeros(2), np.array([8.0, 0.0]), np.array([target_x, 0.0]), np.zeros(2))
    assert (b["v_min"], b["v_max"]) == pytest.approx(expected)
    assert float(np.linalg.norm(b["v_ap"])) == pytest.approx(8.4 if target_x > 0 else 3.0)


def test_pd_derivative_term_by_hand():
    """Second update: u_req = k_p (v_err + k_d (v_err - v_err_prev) / t_pred), then the norm clip (5.28)."""
    p = PDAdaptiveParams(k_p=1.0, k_d=0.2, t_pred=1.0, u_max=5.0, v_max_limit=10.0)
    adapter = PDAdaptive(p, 5.0, 10.0, 10.0)
    adapter.update(np.zeros(2), np.zeros(2), np.array([100.0, 0.0]), np.zeros(2))  # v_err = (10, 0)
    b = adapter.update(np.zeros(2), np.zeros(2), np.array([0.0, 100.0]), np.zeros(2))  # v_err = (0, 10)
    u_req = np.array([0.0, 10.0]) + 0.2 * (np.array([0.0, 10.0]) - np.array([10.0, 0.0]))
    np.testing.assert_allclose(b["u_ap"], 5.0 * u_req / np.linalg.norm(u_req))


def test_pd_required_velocity_points_at_the_target_and_respects_v_max(rng):
    p = PDAdaptiveParams(t_pred=5.0, v_max_limit=12.0)
    adapter = PDAdaptive(p, 5.0, 10.0, 10.0)
    b = adapter.update(np.zeros(3), np.zeros(3), np.array([30.0, -40.0, 10.0]), np.zeros(3))
    los = np.array([30.0, -40.0, 10.0]) / np.linalg.norm([30.0, -40.0, 10.0])
    np.testing.assert_allclose(b["v_ap"], 12.0 * los)  # 25 m/s requested, clipped to v_max (5.29b)
    for _ in range(200):
        adapter.reset()
        b = adapter.update(rng.normal(0, 50, 3), rng.normal(0, 8, 3), rng.normal(0, 50, 3), rng.normal(0, 5, 3))
        assert np.linalg.norm(b["v_ap"]) <= p.v_max_limit + 1e-9
        assert np.linalg.norm(b["u_ap"]) <= p.u_max + 1e-9
        assert p.v_stall <= b["v_min"] <= b["v_max"] == p.v_max_limit  # never a collapsed band below the top


def test_adapted_bounds_reach_the_tracker_without_rebuilding():
    """One tracker, its band stepped up by the heuristic: the planned next-step speed follows v_max."""
    uav = FixedWingParams(dim=2, v_min=5.0, v_max=10.0, ux=(-5.0, 5.0), uy=(-2.0, 5.0), r_min=10.0)
    tracker = MinMaxTracker(TrackerParams(mode="2d", dt=1.0, v_gmax=7.0, uav=uav))
    adapter = HeuristicAdaptive(HeuristicAdaptiveParams(v_max_limit=12.0), 5.0, 10.0, 10.0)
    p_a, v_a, p_g = np.zeros(2), np.array([8.0, 0.0]), np.array([60.0, 0.0])  # far ahead: fly flat out
    for expected_v_max in (11.0, 12.0, 12.0):
        b = adapter.update(p_a, v_a, p_g, np.zeros(2))
        assert b["v_max"] == expected_v_max
        sol = tracker.solve(p_a, v_a, p_g, np.zeros(2), bounds={k: b[k] for k in TRACKER_KEYS})
        assert sol.success
        assert np.linalg.norm(v_a + sol.u * 1.0) == pytest.approx(expected_v_max, abs=1e-6)


class _Recorder:
    plan_dt = 0.5

    def __init__(self) -> None:
        self.bounds: list = []

    def solve(self, obs, time_limit=None, bounds=None) -> Solution:
        self.bounds.append(bounds)
        return Solution(u=np.zeros(3), cost=1.0, success=True, status="ok", iterations=1, solve_time=0.0,
                        extra={"theta": 0.0})


def test_layer_passes_the_nearest_targets_bounds():
    inner = _Recorder()
    layer = AdaptiveLayer(inner, HeuristicAdaptive(HeuristicAdaptiveParams(), 5.0, 10.0, 10.0))
    assert layer.plan_dt == 0.5
    obs = Observation(0.0, 0, [[0, 0, 0]], [[8, 0, 0]], [[5, 0, 0], [50, 0, 0]], np.zeros((2, 3)), [True, True])
    sol = layer.solve(obs)
    assert inner.bounds[-1]["v_max"] == 9.0  # the target 5 m away set the step
    assert sol.extra["adaptive_bounds"] == inner.bounds[-1] and sol.extra["theta"] == 0.0
    gone = Observation(0.0, 0, [[0, 0, 0]], [[8, 0, 0]], [[5, 0, 0]], np.zeros((1, 3)), [False])
    layer.solve(gone)
    assert inner.bounds[-1] is None


class _PlanarRecorder(_Recorder):
    """A controller that, like the min-max pursuer in "2d" mode, plans on the horizontal components."""

    def tracker_inputs(self, obs):
        j = obs.nearest_opponent()
        return None if j is None else (j, tuple(np.array(x[:2]) for x in (
            obs.position, obs.velocity, obs.opponent_pos[j], obs.opponent_vel[j])))


def test_layer_shows_the_adapter_the_trackers_view():
    """UAV 15 m above a target 5 m East: 15.8 m in 3D (unchanged band), 5 m to the planar tracker (d < 10)."""
    obs = Observation(0.0, 0, [[0, 0, 15]], [[8, 0, 0]], [[5, 0, 0]], np.zeros((1, 3)), [True])
    for inner, v_max in ((_Recorder(), 10.0), (_PlanarRecorder(), 9.0)):
        AdaptiveLayer(inner, HeuristicAdaptive(HeuristicAdaptiveParams(), 5.0, 10.0, 10.0)).solve(obs)
        assert inner.bounds[-1]["v_max"] == v_max
    pd = PDAdaptive(PDAdaptiveParams(v_max_limit=10.0), 5.0, 10.0, 10.0)
    sol = AdaptiveLayer(_PlanarRecorder(), pd).solve(obs)
    assert sol.extra["adaptive_bounds"]["u_ap"].shape == (2,)  # the PD's velocities are the planar tracker's too
    gone = Observation(0.0, 0, [[0, 0, 0]], [[8, 0, 0]], [[5, 0, 0]], np.zeros((1, 3)), [False])
    inner = _PlanarRecorder()
    AdaptiveLayer(inner, HeuristicAdaptive(HeuristicAdaptiveParams(), 5.0, 10.0, 10.0)).solve(gone)
    assert inner.bounds[-1] is None


@pytest.mark.parametrize(("cls", "kwargs", "field"), [
    (HeuristicAdaptiveParams, {"d_near": 30.0}, "d_near"),
    (HeuristicAdaptiveParams, {"v_stall": 0.0}, "v_stall"),
    (HeuristicAdaptiveParams, {"v_stall": 25.0}, "v_stall"),
    (HeuristicAdaptiveParams, {"r_min_floor": 0.0}, "r_min_floor"),
    (HeuristicAdaptiveParams, {"r_min_floor": 200.0}, "r_min_floor"),
    (HeuristicAdaptiveParams, {"n_sam_min": 2.5}, "n_sam_min"),
    (HeuristicAdaptiveParams, {"n_sam_min": 6000}, "n_sam_min"),
    (HeuristicAdaptiveParams, {"dn": -50}, "dn"),
    (HeuristicAdaptiveParams, {"cumulative": 1}, "cumulative"),
    (PDAdaptiveParams, {"t_pred": 0.0}, "t_pred"),
    (PDAdaptiveParams, {"u_max": -1.0}, "u_max"),
    (PDAdaptiveParams, {"k_d": math.inf}, "k_d"),
])
def test_invalid_parameters_name_the_field(cls, kwargs, field):
    with pytest.raises(ValueError, match=rf"^{field}: ") as info:
        cls(**kwargs)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(("args", "field"), [
    ((10.0, 5.0, 10.0), "v_min"),
    ((5.0, 10.0, 0.0), "r_min"),
])
def test_invalid_initial_values_name_the_field(args, field):
    with pytest.raises(ValueError, match=rf"^{field}: "):
        PDAdaptive(PDAdaptiveParams(), *args)
    with pytest.raises(ValueError, match=rf"^{field}: "):
        HeuristicAdaptive(HeuristicAdaptiveParams(), *args)
    with pytest.raises(ValueError, match=r"^n_sam: "):
        HeuristicAdaptive(HeuristicAdaptiveParams(), 5.0, 10.0, 10.0, n_sam=0)
