"""Metrics against closed forms on hand-built logs (no simulation)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from chase.scenarios.analysis.metrics import compute_metrics, in_field_of_view, label_unit, tracking_distance, unit
from chase.scenarios.analysis.output import json_ready
from chase.scenarios.config.scenario import MetricParams
from chase.scenarios.sim.engine import ClosedLoopResult
from chase.scenarios.sim.events import Event
from chase.solvers.receding_horizon import DriverStats

DT = 0.01


def flyover(T: float = 20.0, h: float = 50.0, v: float = 20.0, x0: float = -200.0, a=(0.0, 0.0, 0.0),
            n_uav: int = 1, solve_times=None, stats=None) -> ClosedLoopResult:
    """UAVs flying straight and level at height h over a target at the origin."""
    t = np.arange(0.0, T + DT / 2, DT)
    n = len(t)
    uav_pos = np.zeros((n, n_uav, 3))
    for i in range(n_uav):
        uav_pos[:, i] = np.stack([x0 + v * t, np.full(n, 30.0 * i), np.full(n, h)], axis=1)
    uav_vel = np.tile([v, 0.0, 0.0], (n, n_uav, 1))
    uav_acc = np.tile(np.asarray(a, dtype=float), (n, n_uav, 1))
    uav_acc[-1] = np.nan
    zeros = np.zeros((n, 1, 3))
    st = np.full((n, n_uav), np.nan) if solve_times is None else solve_times
    return ClosedLoopResult(
        t=t, uav_pos=uav_pos, uav_vel=uav_vel, uav_acc=uav_acc, uav_cmd=uav_acc.copy(), target_pos=zeros,
        target_vel=zeros, target_acc=zeros, target_est_pos=zeros, target_est_vel=zeros,
        target_active=np.ones((n, 1), bool), control_update=np.ones(n, bool), solve_time=st,
        success=np.ones((n, n_uav), bool), source=np.zeros((n, n_uav), np.int8),
        events=(Event(1.0, 100, "capture", ("uav0", "target0")), Event(1.0, 100, "leave_arena", ("uav0",))),
        termination="duration", stats=stats or tuple(DriverStats() for _ in range(n_uav)),
        uav_names=tuple(f"uav{i}" for i in range(n_uav)), target_names=("target0",), dt_sim=DT, dt_ctrl=DT)


def test_distance_statistics_and_area_of_a_flyover():
    h, v, x0, T = 50.0, 20.0, -200.0, 20.0
    m = compute_metrics(flyover(T, h, v, x0), MetricParams(track_range=(0.0, 100.0)))
    d = lambda s: math.hypot(x0 + v * s, h)  # noqa: E731
    assert m["dist_min"] == pytest.approx(h, abs=1e-3)
    assert m["dist_max"] == pytest.approx(d(T))
    assert m["dist_final"] == pytest.approx(d(T))
    # integral of sqrt(x^2 + h^2) dx / v from x0 to x0 + v T
    F = lambda x: 0.5 * (x * math.hypot(x, h) + h**2 * math.asinh(x / h))  # noqa: E731
    assert m["dist_area"] == pytest.approx((F(x0 + v * T) - F(x0)) / v, rel=1e-6)
    # within 100 m while |x| <= sqrt(100^2 - h^2): a window of 2 sqrt(7500) / v seconds
    window = 2 * math.sqrt(100.0**2 - h**2) / v
    assert m["time_in_range"] == pytest.approx(window, abs=2 * DT)
    assert m["frac_in_range"] == pytest.approx(window / T, abs=2 * DT / T)
    assert m["t_first_in_range"] == pytest.approx((-math.sqrt(7500.0) - x0) / v, abs=DT)
    assert m["path_length"] == pytest.approx(v * T)
    assert m["min_sep_uav_target"] == pytest.approx(h, abs=1e-3)
    assert m["target0.path_length"] == 0.0


def test_time_in_field_of_view_is_the_cone_crossing():
    h, v = 50.0, 20.0
    half = math.radians(45.0)
    m = compute_metrics(flyover(h=h, v=v), MetricParams(fov_half_angle=half))
    # the target is in the nadir cone while |x| <= h tan(45 deg) = 50 m
    assert m["time_in_fov"] == pytest.approx(2 * h * math.tan(half) / v, abs=2 * DT)
    above = flyover(h=-10.0)  # flying below the target: never in a downward camera's view
    assert not in_field_of_view(above, half).any()


def test_control_effort_is_the_exact_integral_of_a_held_acceleration():
    a = (0.3, -0.4, 1.2)
    T = 20.0
    m = compute_metrics(flyover(T=T, a=a), MetricParams())
    assert m["control_effort"] == pytest.approx(np.dot(a, a) * T)


def test_several_uavs_give_per_uav_keys_and_separation():
    m = compute_metrics(flyover(n_uav=3), MetricParams())
    assert m["min_sep_uav_uav"] == pytest.approx(30.0)
    assert m["uav2.dist_min"] == pytest.approx(math.hypot(50.0, 60.0), abs=1e-3)
    assert m["dist_min"] == pytest.approx(50.0, abs=1e-3)  # the closest UAV
    assert m["path_length"] == pytest.approx(np.mean([m[f"uav{i}.path_length"] for i in range(3)]))


def test_solver_statistics():
    rng = np.random.default_rng(3)
    n = len(flyover().t)
    times = np.full((n, 1), np.nan)
    times[::10, 0] = rng.exponential(0.01, size=len(times[::10]))
    stats = (DriverStats(solves=201, failures=5, unsuccessful=3, exceptions=2, previous_plan=4, safe_hold=1),)
    m = compute_metrics(flyover(solve_times=times, stats=stats), MetricParams())
    finite = times[np.isfinite(times)]
    assert m["solve_time_median"] == pytest.approx(np.median(finite))
    assert m["solve_time_p90"] == pytest.approx(np.percentile(finite, 90))
    assert m["solve_time_max"] == pytest.approx(finite.max())
    assert (m["solver_solves"], m["solver_failures"], m["failures_exceptions"]) == (201, 5, 2)
    assert (m["fallback_previous_plan"], m["fallback_safe_hold"], m["fallbacks"]) == (4, 1, 5)
    assert m["events_capture"] == 1 and m["events_leave_arena"] == 1 and m["events_collision"] == 0


def test_solve_time_total_sums_every_solve_and_skips_the_samples_without_one():
    n = len(flyover().t)
    times = np.full((n, 1), np.nan)
    times[[0, 5, 9], 0] = [0.010, 0.002, 0.0005]  # three solves: 12.5 ms in all
    m = compute_metrics(flyover(solve_times=times), MetricParams())
    assert m["solve_time_total"] == pytest.approx(0.0125)
    assert unit("solve_time_total") == "s" and unit("duration_capped") == "1" and unit("duration") == "s"
    assert "solve_time_total" not in compute_metrics(flyover(), MetricParams())  # no solve, no total


def test_inactive_targets_do_not_count():
    r = flyover()
    active = r.target_active.copy()
    active[500:] = False
    r2 = ClosedLoopResult(**{**r.__dict__, "target_active": active})
    d = tracking_distance(r2)
    assert np.all(np.isnan(d[500:])) and np.all(np.isfinite(d[:500]))
    m = compute_metrics(r2, MetricParams())
    assert m["dist_final"] == pytest.approx(d[499, 0])


def test_metrics_are_strict_json_and_have_units():
    r = flyover(h=500.0)  # never within 100 m
    m = compute_metrics(r, MetricParams())
    assert math.isnan(m["t_first_in_range"])
    text = json.dumps(json_ready(m), allow_nan=False)
    assert json.loads(text)["t_first_in_range"] == "nan"
    assert all(isinstance(v, (int, float, str)) for v in m.values())
    assert all(unit(k) is not None for k in m)  # every metric of the engine's has a unit
    assert unit("dist_area") == "m s" and unit("uav1.dist_mean") == "m" and unit("frac_in_range") == "1"
    assert unit("solve_time_p90") == "s" and unit("solver_failures") == "1" and unit("target0.path_length") == "m"
    assert unit("uav1.t_enter_band") == "s" and unit("turn_rate_max") == "rad/s" and unit("horiz_dist_mean") == "m"
    assert unit("image_size_err_final") == "1" and unit("image_size_final") == "m"
    assert unit("target_lateral_near_300") == "m/s^2" and unit("uav0.t_settle_2m") == "s"
    # chapter 5's pursuit metrics: the undulation count is not a distance
    assert unit("dist_undulations") == "1" and unit("speed_max") == "m/s" and unit("height_above_min") == "m"
    assert unit("alt_dip") == "m" and unit("target_descent") == "m" and unit("frac_in_fov") == "1"
    # a name chase does not define has none (null in the files), and a label no unit
    assert unit("no_such_metric") is None and label_unit("no_such_metric") == "" and label_unit("steps") == ""
    assert label_unit("uav2.dist_mean") == "m"


@pytest.mark.parametrize("kwargs, message", [
    ({"track_range": (50.0, 10.0)}, "track_range: must satisfy lo <= hi"),
    ({"track_range": (-5.0, 10.0)}, "track_range: must satisfy 0 <= lo"),
    ({"fov_half_angle": 0.0}, "fov_half_angle: must be in"),
])
def test_bad_metric_parameters(kwargs, message):
    with pytest.raises(ValueError, match=message):
        MetricParams(**kwargs)
