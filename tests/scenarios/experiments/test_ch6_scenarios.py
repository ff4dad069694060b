"""Chapter 6 scenarios through `chase run`: separations, tracking, altitude band, fields of view, hull
metrics, break-away interception and the figures. The default suite runs the --quick forms; the full
60 s swarm run is slow. Every check is recomputed here from log.npz, independently of team_metrics."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from chase.scenarios.cli.main import main
from chase.scenarios.team.spec import TaskAssignmentParams
from chase.scenarios.team.task_assignment import suitability

SENSOR = 0.036  # m, the square sensor the scenarios state


def _run(tmp_path_factory, name, *args):
    out = tmp_path_factory.mktemp(name) / "run"
    assert main(["run", name, "--out", str(out), *args]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    with np.load(out / "log.npz", allow_pickle=False) as npz:
        log = dict(npz)
    return metrics, log, out


@pytest.fixture(scope="module")
def coop(tmp_path_factory):
    return _run(tmp_path_factory, "ch6-coop-single", "--quick")


@pytest.fixture(scope="module")
def swarm(tmp_path_factory):
    return _run(tmp_path_factory, "ch6-swarm", "--quick")


@pytest.fixture(scope="module")
def breakaway(tmp_path_factory):
    return _run(tmp_path_factory, "ch6-breakaway", "--quick")


def _pairwise(a, b):
    return np.linalg.norm(a[:, :, None, :] - b[:, None, :, :], axis=3)


def _after_first(mask):
    """Fraction of samples 0..T-2 from the first true one that stay true (as the metrics count time)."""
    first = int(np.flatnonzero(mask[:-1])[0])
    return np.count_nonzero(mask[first:-1]) / (len(mask) - 1 - first)


def _in_view(log):
    """(T, Nu, Nq): target inside the cone atan(s / 2 f_c) of the UAV's nadir camera."""
    rel = log["target_pos"][:, None] - log["uav_pos"][:, :, None]
    tan = SENSOR / (2.0 * log["team_focal_lengths"])
    return (-rel[..., 2] > 0) & (np.linalg.norm(rel[..., :2], axis=3) <= -rel[..., 2] * tan[None, :, None])


# ------------------------------------------------------------------ ch6-coop-single
def test_coop_single_keeps_both_hard_separations_at_every_logged_step(coop):
    metrics, log, _ = coop
    uu = _pairwise(log["uav_pos"], log["uav_pos"]) + 1e9 * np.eye(3)
    ut = _pairwise(log["uav_pos"], log["target_pos"])
    assert uu.min() >= 6.0 and ut.min() >= 10.0
    assert metrics["min_sep_uav_uav"] == pytest.approx(uu.min())
    assert metrics["min_sep_uav_target"] == pytest.approx(ut.min())
    # ... without leaving the ball |u| <= 5 m/s^2 the scenario reads the thesis' limits as.
    assert np.nanmax(np.linalg.norm(log["uav_acc"], axis=2)) <= 5.0 + 1e-9


def test_coop_single_every_uav_tracks_the_target_after_acquiring_it(coop):
    metrics, log, _ = coop
    d = _pairwise(log["uav_pos"], log["target_pos"])[:, :, 0]
    for i in range(3):
        frac = _after_first(d[:, i] <= 100.0)
        assert frac >= 0.9
        assert metrics[f"uav{i}.frac_tracked"] == pytest.approx(frac)
    assert metrics["frac_tracked_min"] >= 0.9


def test_coop_single_reports_each_uavs_solve_time_and_the_update_cost(coop):
    metrics, log, _ = coop
    for i in range(3):
        times = log["solve_time"][:, i]
        times = times[np.isfinite(times)]
        assert metrics[f"uav{i}.solve_time_median"] == pytest.approx(np.median(times))
        assert metrics[f"uav{i}.solve_time_p90"] >= metrics[f"uav{i}.solve_time_median"] > 0
    assert metrics["update_time_median"] >= max(metrics[f"uav{i}.solve_time_median"] for i in range(3))
    updates = log["control_update"]
    cost = np.nansum(log["solve_time"][updates], axis=1) + log["team_filter_time"][updates]
    assert metrics["update_time_mean"] == pytest.approx(cost.mean())
    assert np.all(log["team_filter_time"][updates] > 0)
    # A solve fails where no control keeps the trackers' own (15 m) separation: rare, and the driver's
    # fallback flies then (the safety filter after it still holds the 10 m).
    assert metrics["solver_failures"] <= 0.05 * metrics["solver_solves"]
    assert metrics["fallbacks"] == metrics["solver_failures"]


def test_coop_single_commands_are_the_drivers_after_the_filter(coop):
    """The team layer logs what the drivers asked for; the plants got the filtered command, in the box."""
    _, log, _ = coop
    k = np.flatnonzero(log["control_update"])
    change = np.linalg.norm(log["uav_cmd"][k] - log["team_u_des"][k], axis=2)
    assert np.allclose(change, log["team_filter_change"][k], atol=1e-9)
    assert np.any(log["team_filter_active"][k] > 0)  # it did hold separations, not only project


def test_coop_single_writes_the_figures_of_6_5_to_6_7(coop):
    _, _, out = coop
    for name in ("team_trajectories", "velocities", "accelerations", "separations"):
        assert (out / f"{name}.png").stat().st_size > 10_000


# ------------------------------------------------------------------ ch6-swarm
def test_swarm_hull_metrics_equal_scipys(swarm):
    _, log, _ = swarm
    checked = 0
    for k in np.flatnonzero(log["control_update"])[::10]:
        xy = log["target_est_pos"][k, :, :2]
        hull = ConvexHull(xy)
        v = xy[hull.vertices]
        cross = v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1]
        centroid = np.sum((v + np.roll(v, -1, axis=0)) * cross[:, None], axis=0) / (3.0 * cross.sum())
        assert log["team_cluster_area"][k] == pytest.approx(hull.volume, rel=1e-12)
        assert log["team_cluster_perimeter"][k] == pytest.approx(hull.area, rel=1e-12)
        assert log["team_cluster_diameter"][k] == pytest.approx(2 * math.sqrt(hull.volume / math.pi), rel=1e-12)
        assert np.allclose(log["team_cluster_centre"][k], [*centroid, log["target_est_pos"][k, :, 2].mean()])
        checked += 1
    assert checked >= 10


def _band(log):
    h_c = log["target_pos"][..., 2].mean(axis=1)
    z = log["uav_pos"][..., 2]
    return (z >= h_c[:, None] + 50.0) & (z <= h_c[:, None] + 70.0)


def _band_fractions(log):
    inside = _band(log)
    return [_after_first(inside[:, i]) for i in range(inside.shape[1])]


def _in_view_after_the_climb(log):
    """Fraction of samples from the last UAV's first one inside the band on during which all seven are seen."""
    every = _in_view(log).any(axis=1).all(axis=1)
    start = max(int(np.flatnonzero(inside)[0]) for inside in _band(log).T)
    return np.count_nonzero(every[start:-1]) / (len(every) - 1 - start)


def test_swarm_uavs_hold_the_altitude_band_after_the_climb(swarm):
    metrics, log, out = swarm
    fractions = _band_fractions(log)
    assert min(fractions) >= 0.95
    assert metrics["frac_alt_in_band_min"] == pytest.approx(min(fractions))
    cost = log["team_alt_cost"]
    assert np.all(np.isfinite(cost[log["control_update"]]))  # Fig. 6.9's J_h of every UAV, every update
    assert (out / "altitude_cost.png").stat().st_size > 10_000
    assert (out / "altitude_band.png").stat().st_size > 10_000


def test_swarm_sees_all_seven_targets_after_the_climb(swarm):
    metrics, log, _ = swarm
    assert _in_view_after_the_climb(log) >= 0.9
    assert metrics["frac_all_in_fov_after_climb"] == pytest.approx(_in_view_after_the_climb(log))


@pytest.mark.slow
def test_swarm_full_run_band_and_all_seven_targets_in_view(tmp_path_factory):
    metrics, log, _ = _run(tmp_path_factory, "ch6-swarm")
    assert min(_band_fractions(log)) >= 0.95
    every = _in_view(log).any(axis=1).all(axis=1)
    assert _after_first(every) >= 0.9 and _in_view_after_the_climb(log) >= 0.9
    assert metrics["frac_all_in_fov_after_acq"] == pytest.approx(_after_first(every))
    assert metrics["frac_all_in_fov_after_climb"] == pytest.approx(_in_view_after_the_climb(log))


# ------------------------------------------------------------------ ch6-breakaway
def test_breakaway_the_most_suitable_uav_intercepts_before_the_facility(breakaway):
    metrics, log, _ = breakaway
    pursued = log["team_pursued"]
    k0 = int(np.flatnonzero(pursued >= 0)[0])
    b, a = int(pursued[k0]), int(log["team_pursuer"][k0])
    params = TaskAssignmentParams(facility=tuple(log["team_facility"]))
    s = suitability(log["uav_pos"][k0], log["uav_vel"][k0], log["target_est_pos"][k0, b], params)
    assert a == int(np.argmax(s))
    gap = np.linalg.norm(log["uav_pos"][k0:, a] - log["target_pos"][k0:, b], axis=1)
    to_facility = np.linalg.norm(log["target_pos"][k0:, b] - log["team_facility"], axis=1)
    reached = np.flatnonzero(to_facility <= 10.0)
    end = reached[0] if reached.size else len(gap) - 1
    assert gap[:end + 1].min() <= 10.0
    assert metrics["breakaway_intercepted"] == 1.0
    # The separations the team keeps (all but the pursuit pair) held throughout.
    ut = _pairwise(log["uav_pos"], log["target_pos"])
    ut[k0:, a, b] = np.inf
    assert ut.min() >= 10.0 and metrics["min_sep_uav_target_kept"] == pytest.approx(ut.min())


def test_breakaway_the_others_keep_the_cluster_in_view(breakaway):
    metrics, log, _ = breakaway
    k0 = int(np.flatnonzero(log["team_pursued"] >= 0)[0])
    a, b = int(log["team_pursuer"][k0]), int(log["team_pursued"][k0])
    reached = np.flatnonzero(np.linalg.norm(log["target_pos"][k0:, b] - log["team_facility"], axis=1) <= 10.0)
    end = k0 + (reached[0] if reached.size else len(log["t"]) - 1 - k0)
    view = _in_view(log)[k0:end + 1]
    others = [i for i in range(3) if i != a]
    members = [j for j in range(view.shape[2]) if j != b]
    kept = view[:, others][:, :, members].any(axis=1).all(axis=1)
    assert metrics["breakaway_frac_cluster_in_view"] == pytest.approx(kept.mean())
    # Watching from the loiter. Under the 0.26 rad FPA limit the two trackers need about 16 s after the assignment to
    # climb into the watch band and reach the orbit, with the cluster in view 0 % and 31 % of the first two 10 s, so
    # this 70 s run keeps it in view 67 % of the pursuit (59 % in 60 s; 84 % in 60 s without the limit; aimed at the
    # centre, passing over the cluster: 77 %). Regression checks from our runs: the whole pursuit, and every sample
    # once on station.
    assert kept.mean() >= 0.55
    on_station = log["t"][k0:end + 1] >= log["t"][k0] + 20.0
    assert kept[on_station].mean() >= 0.95


# ------------------------------------------------------------------ load-time errors
@pytest.mark.parametrize("override, words", [
    ("uav.controller.w1=0.6", "w1 + w2 + w3 must equal 1"),
    ("team.safety_filter.d_min_uav=-6.0", "team.safety_filter.d_min_uav: must be > 0"),
    ("uav.controller.d_min_uav=-6.0", "uav[0].controller.d_min_uav: must be > 0"),
    ("team.focal_lengths=[0.05, 0.06]", "team.focal_lengths: must have one entry per UAV (3), got 2"),
])
def test_invalid_cooperative_inputs_exit_2_with_one_line(override, words, tmp_path, capsys):
    code = main(["run", "ch6-coop-single", "--quick", "--out", str(tmp_path / "x"), "--set", override])
    err = capsys.readouterr().err
    assert code == 2 and words in err and err.count("\n") == 1
    assert not (tmp_path / "x").exists()


def test_watch_band_narrower_than_the_altitude_margins_is_rejected_at_load(tmp_path, capsys):
    code = main(["run", "ch6-breakaway", "--quick", "--out", str(tmp_path / "x"),
                 "--set", "uav.controller.watch_band=[65.0, 66.0]"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert "uav[0].controller.watch_band: must be wider than twice [team.altitude]'s margin (2)" in err
    assert not (tmp_path / "x").exists()
