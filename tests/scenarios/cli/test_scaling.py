"""``chase bench --scaling --quick``: bench.json's ``scaling`` holds every sweep with the units of its fields, the
four figures are written beside it, every NMPC backend gives IPOPT's answers at every horizon, and the teams,
the altitude loops and the campaigns did what their points say. No timing is asserted (timings live in
benchmarks/)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from chase.scenarios.cli.bench_problems import NMPC_BACKENDS, scenario_table
from chase.scenarios.cli.main import main
from chase.scenarios.cli.scaling import QUICK, TEAM_SCENARIO, scaling_checks, team_of

SWEEPS = {"nmpc": ("N", QUICK.horizons), "cooperative": ("uavs", QUICK.team_sizes),
          "altitude": ("targets", QUICK.target_counts), "campaign": ("runs", QUICK.campaign_runs)}


@pytest.fixture(scope="module")
def quick_scaling(tmp_path_factory):
    out = tmp_path_factory.mktemp("scaling") / "bench.json"
    assert main(["bench", "--scaling", "--quick", "--out", str(out)]) == 0
    return json.loads(out.read_text()), out.parent


def test_bench_json_has_every_sweep_with_units_and_the_figures(quick_scaling):
    result, folder = quick_scaling
    assert result["quick"] is True and {"nproc", "cpu", "load_avg", "load_avg_start"} <= set(result["machine"])
    scaling = result["scaling"]
    for sweep, (size, sizes) in SWEEPS.items():
        entry = scaling[sweep]
        assert entry["size"] == size and entry["what"]
        assert sorted({p[size] for p in entry["points"]}) == list(sizes)
        for point in entry["points"]:
            assert set(point) <= set(entry["units"]), (sweep, set(point) - set(entry["units"]))
        assert (folder / f"scaling_{sweep}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    checks = scaling["checks"]
    assert checks["nmpc_linear_ok"] is None and checks["campaign_ok"] is None  # the quick sizes stop short of both
    assert checks["coop_per_uav_growth"][str(QUICK.team_sizes[0])] == 1.0


@pytest.mark.parametrize("backend", NMPC_BACKENDS)
def test_every_backend_agrees_with_ipopt_at_every_horizon(quick_scaling, backend):
    """The 10 quick steps end before the transient steps 15-18 where fatrop's known gap shows (test_bench.py)."""
    points = {(p["backend"], p["N"]): p for p in quick_scaling[0]["scaling"]["nmpc"]["points"]}
    for n in QUICK.horizons:
        point, ipopt = points[backend, n], points["ipopt", n]
        assert point["steps"] == QUICK.nmpc_steps and ipopt["failures"] == 0
        assert point["max_du"] <= 1e-4
        assert math.isclose(point["cost"], ipopt["cost"], rel_tol=1e-6)
        assert 0.0 < point["cpu_median_ms"] and 0.0 < point["median_ms"] <= point["p90_ms"] <= point["max_ms"]


def test_teams_altitude_loops_and_campaigns_did_their_work(quick_scaling):
    scaling = quick_scaling[0]["scaling"]
    for point in scaling["cooperative"]["points"]:
        assert point["updates"] == round(QUICK.team_duration / 0.2) and point["failures"] == 0
        assert point["min_separation_m"] >= 6.0  # the thesis' UAV-UAV safe distance (6.6.1)
        assert point["per_uav_cpu_mean_ms"] == pytest.approx(point["cpu_mean_ms"] / point["uavs"])
    for point in scaling["altitude"]["points"]:
        assert point["steps"] == QUICK.altitude_steps and point["failures"] == 0
        assert point["final_altitude_m"] > 20.0  # climbing from 20 m toward the band 50-70 m above the cluster
    for point in scaling["campaign"]["points"]:
        assert point["ok"] == point["runs"] and point["real_runs"] == QUICK.real_runs
        assert point["replicated"] is (point["runs"] > QUICK.real_runs)
        assert point["files"] >= 5  # runs.sqlite, runs.csv, summary.json, timing.json, histograms
        assert point["summary_report_s"] == pytest.approx(point["summary_s"] + point["report_s"])
        assert 0.0 < point["rss_start_mib"] <= point["rss_after_store_mib"] <= point["rss_peak_mib"]


def test_team_of_spreads_the_first_uav_over_n_slots():
    table = scenario_table(TEAM_SCENARIO)
    team = team_of(table, 8)
    assert [u["name"] for u in team["uav"]] == [f"uav{i}" for i in range(1, 9)]
    pos = np.array([u["pos"] for u in team["uav"]])
    assert np.allclose(np.diff(pos[:, 0]), 30.0) and pos[:, 0].mean() == pytest.approx(50.0)
    assert all(u["controller"] == table["uav"][0]["controller"] for u in team["uav"])
    assert team["team"]["focal_lengths"] == [0.05, 0.06, 0.07] * 2 + [0.05, 0.06]
    assert len(table["uav"]) == 3  # the file's table is left alone


def _point(backend: str, n: int, cpu: float) -> dict:
    return {"backend": backend, "N": n, "cpu_median_ms": cpu}


def test_checks_take_the_best_structure_exploiting_backend_and_per_uav_growth():
    result = {"nmpc": {"points": [_point("ipopt", 20, 1.0), _point("ipopt", 80, 2.0),
                                  _point("fatrop", 20, 1.0), _point("fatrop", 80, 5.0),
                                  _point("sqpmethod:hpipm", 20, 2.0), _point("sqpmethod:hpipm", 80, 8.8)]},
              "cooperative": {"points": [{"uavs": 2, "per_uav_cpu_mean_ms": 1.0},
                                         {"uavs": 8, "per_uav_cpu_mean_ms": 4.2}]},
              "altitude": {"points": [{"targets": 3, "cpu_median_ms": 2.0}, {"targets": 30, "cpu_median_ms": 3.0}]},
              "campaign": {"points": [{"runs": 10_000, "summary_report_s": 29.0, "summary_report_cpu_s": 28.0,
                                       "rss_peak_mib": 1100.0}]}}
    checks = scaling_checks(result)
    assert checks["nmpc_ratio_20_80"]["ipopt"] == 2.0  # reported, but IPOPT is not structure-exploiting
    assert checks["nmpc_structured_best"] == "sqpmethod:hpipm" and checks["nmpc_structured_ratio"] == 4.4
    assert checks["nmpc_linear_ok"] is True
    assert checks["coop_per_uav_growth"] == {2: 1.0, 8: 4.2} and checks["coop_linear_ok"] is False
    assert checks["altitude_growth"] == {3: 1.0, 30: 1.5}
    assert checks["campaign_ok"] is False  # 29 s is within 30 s, 1100 MiB is over 1 GiB
