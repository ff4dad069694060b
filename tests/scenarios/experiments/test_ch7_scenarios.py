"""The chapter 7 scenario files: the countermeasure mission (7.6.1) and the net projectile (7.6.3).

The decision scores are recomputed here from the logged states with (7.1)-(7.5) written out
independently, so the order of neutralisation is checked against the equations, not against the
mission's own bookkeeping.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from chase.scenarios.analysis.ch7.plots import mission_outputs
from chase.scenarios.analysis.ch7.run_files import shots
from chase.scenarios.analysis.extensions import run_metrics
from chase.scenarios.campaigns.runner import run_campaign
from chase.scenarios.campaigns.store import RunStore
from chase.scenarios.campaigns.task import read_scenario_file, run_engine
from chase.scenarios.cli.main import main
from chase.scenarios.config.build import run_scenario
from chase.scenarios.config.campaign import CampaignSpec
from chase.scenarios.config.scenario import load_scenario

FACILITY = np.array([40.0, 120.0, 0.0])


@pytest.fixture(scope="module")
def countermeasure():
    scenario = load_scenario("ch7-countermeasure")
    result = run_scenario(scenario)
    return scenario, result, run_metrics(scenario, result)


@pytest.fixture(scope="module")
def projectile():
    scenario = load_scenario("ch7-projectile")
    result = run_scenario(scenario)
    return scenario, result, run_metrics(scenario, result)


def scores_by_hand(uav, q, v, p, active):
    """(7.1)-(7.5): S_i = w_d d_i / d_eng + w_f d_fi / d_fo + w_t (d_fi / |v_i|) / t_fo."""
    out = []
    for i in range(len(q)):
        if not active[i]:
            out.append(math.inf)
            continue
        d = math.dist(uav, q[i])
        d_f = math.dist(q[i], p.facility)
        t_f = d_f / max(math.hypot(*v[i]), p.speed_floor)
        out.append(p.w_d * d / p.d_eng + p.w_f * d_f / p.d_fo + p.w_t * t_f / p.t_fo)
    return np.array(out)


def test_countermeasure_neutralises_all_three_and_none_reaches_the_facility(countermeasure):
    scenario, r, m = countermeasure
    assert r.termination == "mission_complete"
    assert m["mission_complete"] == 1.0 and m["targets_neutralised"] == 3 and m["targets_reached_facility"] == 0
    assert m["facility_dist_min"] > scenario.mission.facility_radius
    for j in range(3):
        assert 0.0 < m[f"target{j}.t_neutralised"] <= m["t_tot"]
    assert m["t_tot"] == pytest.approx(m["t_mission"])
    by = m["neutralised_by"].split(",")
    assert set(by) <= {"dwell", "capture"}
    for e in r.extensions["mission"].events:
        if e.kind == "neutralised":
            limit = scenario.mission.capture_radius if e.detail == "capture" else scenario.mission.d_eng
            assert e.distance <= limit


def test_countermeasure_order_is_the_decision_score_order(countermeasure):
    scenario, r, m = countermeasure
    selects = [e for e in r.extensions["mission"].events if e.kind == "select" and e.target is not None]
    assert len(selects) == 3
    active = np.ones(3, dtype=bool)
    for e in selects:
        k = int(round(e.t / r.dt_sim))
        expected = scores_by_hand(r.uav_pos[k, 0], r.target_pos[k], r.target_vel[k], scenario.mission, active)
        np.testing.assert_allclose(e.scores, expected, rtol=1e-12)
        assert e.target == int(np.argmin(expected))
        active[e.target] = False  # the next selection is made when this one has left
    order = [e.target for e in r.extensions["mission"].events if e.kind == "neutralised"]
    assert order == [e.target for e in selects] == [0, 1, 2]  # the thesis' order (7.6.1)
    assert m["selection_order"] == m["neutralised_order"] == "0,1,2"


def test_the_pursuer_tracks_the_selected_target_until_it_leaves(countermeasure):
    _, r, _ = countermeasure
    events = [e for e in r.extensions["mission"].events if e.kind in ("select", "neutralised")]
    for e in (e for e in events if e.kind == "select" and e.target is not None):
        start = int(round(e.t / r.dt_sim))
        end = next(int(round(n.t / r.dt_sim)) for n in events if n.kind == "neutralised" and n.target == e.target)
        assert np.all(r.extensions["mission"].tracked[start:end] == e.target)


def test_mission_files_hold_the_scores_and_figures(countermeasure, tmp_path):
    scenario, r, _ = countermeasure
    paths = mission_outputs(scenario, r, tmp_path)
    names = {p.name for p in paths}
    assert names == {"events.json", "mission_trajectories.png", "mission_distances.png", "mission_states.png",
                     "path_lengths.png"}
    for p in paths:
        assert p.stat().st_size > (10_000 if p.suffix == ".png" else 100)
    doc = json.loads((tmp_path / "events.json").read_text())
    selects = [e for e in doc["mission"] if e["kind"] == "select" and e["target"] is not None]
    assert [e["target"] for e in selects] == ["target-1", "target-2", "target-3"]
    assert selects[1]["scores"]["target-1"] is None and selects[1]["scores"]["target-2"] > 0
    assert [e["kind"] for e in doc["events"]].count("neutralised") == 3


def test_chase_run_writes_the_mission_metrics(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "ch7-countermeasure", "--out", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["mission_complete"] == 1.0 and metrics["neutralised_order"] == "0,1,2"
    for key in ("s_utot", "s_qtot", "eps_f", "d_rel", "t_tot", "p_met", "solve_time_median", "solve_time_p90",
                "solve_time_max", "solver_failures"):
        assert key in metrics
    log = np.load(out / "log.npz")
    assert log["tracked"].shape == log["t"].shape and set(np.unique(log["tracked"])) == {0, 1, 2, -1}
    assert log["tracked"][-1] == -1 and (log["tracked"][:-1] >= 0).all()  # none left at the end only


def test_projectile_nets_every_intruder_within_2m(projectile):
    scenario, r, m = projectile
    p = scenario.mission.projectile
    assert m["mission_complete"] == 1.0 and m["neutralised_by"] == "net,net,net"
    assert m["net_launches"] == m["net_hits"] == 3 and m["net_misses"] == 0 and m["net_success_rate"] == 1.0
    assert m["net_hit_range_max"] <= p.capture_radius
    launches = [e for e in r.extensions["mission"].events if e.kind == "launch"]
    assert all(e.distance <= p.launch_range for e in launches)
    assert launches[0].distance > 0.9 * p.launch_range  # the UAV flew in and launched at the range, not later
    for _start, _j, closest, outcome in shots(r):
        assert outcome == "net" and closest < p.capture_radius + 1.0  # sampled at 0.05 s, ~1 m at 20 m/s


def test_a_slow_projectile_misses_and_its_miss_distance_is_reported():
    scenario = load_scenario("ch7-projectile", ["mission.projectile.u_pmax=1.0", "mission.projectile.v_launch=2.0",
                                                "duration=60.0"])
    r = run_scenario(scenario)
    m = run_metrics(scenario, r)
    record = shots(r)
    misses = [closest for _, _, closest, outcome in record if outcome == "miss"]
    assert m["net_misses"] == len(misses) >= 2
    assert m["net_launches"] == len(record) >= m["net_hits"] + m["net_misses"]
    assert m["net_miss_distance_min"] == pytest.approx(min(misses)) and min(misses) > 2.0
    assert [f"{x:.2f}" for x in misses] == m["net_miss_distances"].split(",")


def _projectile_campaign(tmp_path, runs: int, workers: int):
    table, campaign = read_scenario_file("ch7-projectile")
    spec = CampaignSpec.from_table(campaign)
    run_campaign("ch7-projectile", spec, run_engine, tmp_path, runs=runs, workers=workers, progress=False)
    with RunStore(tmp_path / "runs.sqlite") as store:
        return list(store.records())


def _check_campaign(records, runs: int) -> None:
    """Ours nets >= 95 % of its launches; the thesis' launch (the paired `thesis_launch` variant) is flown beside it."""
    assert len(records) == 2 * runs and all(r.status == "ok" for r in records)
    rates = {}
    for variant in ("ours", "thesis_launch"):
        chosen = [r for r in records if r.variant == variant]
        assert len(chosen) == runs
        launches = sum(r.metrics["net_launches"] for r in chosen)
        rates[variant] = sum(r.metrics["net_hits"] for r in chosen) / launches
        assert launches >= 3 * runs if variant == "ours" else launches >= runs
        for r in chosen:
            if r.metrics["net_misses"]:
                assert r.metrics["net_miss_distance_min"] > 2.0
    assert rates["ours"] >= 0.95
    # Launched at the UAV's own velocity (7.6.3) PN, which steers only across the line of sight, rarely recovers:
    # 1 net in 269 launches over our 20-run campaign. A regression check from our runs, not a thesis number.
    assert rates["thesis_launch"] <= 0.5


def test_quick_projectile_campaign_nets_at_least_95_percent(tmp_path):
    _check_campaign(_projectile_campaign(tmp_path, runs=4, workers=2), 4)


@pytest.mark.slow
def test_projectile_campaign_of_100_runs_nets_at_least_95_percent(tmp_path):
    _check_campaign(_projectile_campaign(tmp_path, runs=100, workers=2), 100)
