"""Chapter 6 Monte Carlo campaigns (`chase mc`) and the opti/sampling comparison (`chase compare`).

The acceptance campaigns (100 runs each) are slow; the default suite runs two --quick runs of
ch6-coop-single through the same campaign machinery and a short comparison, checking each run."""
from __future__ import annotations

import csv
import json

import pytest

from chase.scenarios.campaigns.breakaway import breakaway_report
from chase.scenarios.cli.main import main


def _runs(folder):
    with (folder / "runs.csv").open() as fh:
        return list(csv.DictReader(fh))


def _campaign(tmp_path, name, runs, *extra):
    out = tmp_path / f"mc-{name}"
    assert main(["mc", name, "--runs", str(runs), "--workers", "2", "--out", str(out), *extra]) == 0
    rows = _runs(out)
    assert len(rows) == runs and all(r["status"] == "ok" for r in rows)
    return rows, json.loads((out / "summary.json").read_text())


def _coop_single_holds(rows):
    for r in rows:
        assert float(r["min_sep_uav_uav"]) >= 6.0, r["run_index"]
        assert float(r["min_sep_uav_target"]) >= 10.0, r["run_index"]
        for i in range(3):  # each UAV, after its first acquisition
            assert float(r[f"uav{i}.frac_tracked"]) >= 0.9, (r["run_index"], i)
        assert float(r["uav0.solve_time_p90"]) >= float(r["uav0.solve_time_median"]) > 0


def test_coop_single_quick_campaign_runs_hold_every_requirement(tmp_path):
    rows, summary = _campaign(tmp_path, "ch6-coop-single", 2, "--quick")
    _coop_single_holds(rows)
    assert rows[0]["seed"] != rows[1]["seed"] and rows[0]["overrides"] != rows[1]["overrides"]  # randomised starts
    assert summary["variants"]["base"]["ok"] == 2


def test_compare_opti_and_sampling_on_the_same_states(tmp_path):
    out = tmp_path / "cmp"
    code = main(["compare", "ch6-coop-single", "--controllers", "opti,sampling", "--quick", "--out", str(out),
                 "--set", "duration=3.0", "--set", "uav.controller.n_sam=60"])
    assert code == 0
    steps = json.loads((out / "compare.json").read_text())["steps"]
    assert steps["steps"] == 3 * 15 and steps["both_successful"] == steps["steps"]
    # IPOPT's worst case is (up to its tolerance) never above the sampler's on the same parameters.
    assert steps["rel_gap_min"] > -1e-3 and steps["rel_gap_mean"] >= 0.0


def _stats(values):
    return {"n": len(values), "mean": sum(values) / len(values), "min": min(values),
            "median": sorted(values)[len(values) // 2], "max": max(values)}


def test_breakaway_report_counts_interceptions_over_every_run(tmp_path):
    # Four runs: three interceptions, one run in which no break-away was detected (a miss).
    hits = [1.0, 1.0, 0.0, 1.0]
    metrics = {"breakaway_intercepted": _stats(hits), "breakaway_detected": _stats(hits),
               "breakaway_min_dist": _stats([5.0, 6.0, 7.0]), "breakaway_frac_cluster_in_view": _stats([0.6, 0.9, 1.0])}
    summary = {"runs": 4, "variants": {"base": {"ok": 4, "failed": 0, "metrics": metrics}}}
    paths = breakaway_report(tmp_path, summary)
    table = json.loads((tmp_path / "breakaway.json").read_text())["base"]
    assert {p.name for p in paths} == {"breakaway.md", "breakaway.json"}
    assert (table["intercepted"], table["runs"], table["detected"]) == (3, 4, 3)
    assert table["intercepted_fraction"] == pytest.approx(0.75)
    assert table["cluster_in_view_min"] == pytest.approx(0.6)
    assert table["cluster_in_view_mean"] == pytest.approx(2.5 / 3)
    assert "3 of 4 (75 %)" in (tmp_path / "breakaway.md").read_text()
    # A campaign without a break-away gets no report.
    assert breakaway_report(tmp_path / "none", {"runs": 1, "variants": {"base": {"ok": 1, "metrics": {}}}}) == []


@pytest.mark.slow
def test_coop_single_100_run_campaign(tmp_path):
    rows, _ = _campaign(tmp_path, "ch6-coop-single", 100)
    _coop_single_holds(rows)


@pytest.mark.slow
def test_breakaway_100_run_campaign(tmp_path):
    rows, _ = _campaign(tmp_path, "ch6-breakaway", 100)
    intercepted = [float(r["breakaway_intercepted"]) for r in rows]
    assert sum(intercepted) >= 90
    report = json.loads((tmp_path / "mc-ch6-breakaway" / "breakaway.json").read_text())["base"]
    assert report["intercepted"] == sum(intercepted) and report["runs"] == 100
    # The others keep the cluster in view. Regression check: 0.924 mean, 0.805 worst over 100 runs without a
    # flight-path-angle limit; under the thesis' 0.26 rad limit the watchers need about 16 s to climb into their
    # band, and 4 full runs measured a 0.807 mean (the claim says "direction only", docs/deviations.md).
    assert report["cluster_in_view_mean"] >= 0.75 and report["cluster_in_view_min"] >= 0.5
    for r in rows:
        assert float(r["min_sep_uav_uav"]) >= 6.0 and float(r["min_sep_uav_target_kept"]) >= 10.0
