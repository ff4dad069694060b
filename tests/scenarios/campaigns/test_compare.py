"""``chase compare``: closed-loop metrics side by side and the per-step gap between tracker backends."""
from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from chase.scenarios.campaigns.compare import compare
from chase.scenarios.cli.main import main


def _steps(folder) -> list[dict[str, str]]:
    with (folder / "steps.csv").open() as fh:
        return list(csv.DictReader(fh))


@pytest.mark.parametrize("quick", [pytest.param(True, id="quick"),
                                   pytest.param(False, id="full", marks=pytest.mark.slow)])
def test_opti_against_sampling_on_the_evasive_scenario(tmp_path, capsys, quick):
    out = tmp_path / "cmp"
    args = ["compare", "ch3-evasive-3d", "--controllers", "opti,sampling", "--out", str(out)]
    # The quick form of ch3-evasive-3d flies 200 s; 20 s is enough to compare the two tracker backends step by step.
    assert main(args + (["--quick", "--set", "duration=20.0"] if quick else [])) == 0
    printed = capsys.readouterr().out
    assert "opti" in printed and "sampling" in printed and "per step" in printed and "uav0.horiz_dist_mean" in printed
    doc = json.loads((out / "compare.json").read_text())
    assert doc["controllers"] == ["opti", "sampling"] and set(doc["metrics"]) == {"opti", "sampling"}
    for name in ("opti", "sampling"):
        keys = {"dist_mean", "uav0.horiz_dist_mean", "uav1.horiz_dist_mean", "solver_solves"}
        assert keys <= set(doc["metrics"][name])
    rows = _steps(out)
    duration = 20.0 if quick else 300.0
    assert len(rows) == doc["steps"]["steps"] == 2 * int(duration / 0.5)  # two UAVs, every 0.5 s
    cost_a = np.array([float(r["cost_a"]) for r in rows])
    cost_b = np.array([float(r["cost_b"]) for r in rows])
    ok = np.array([r["success_a"] == "True" and r["success_b"] == "True" for r in rows])
    assert ok.mean() > 0.95
    rel = (cost_b - cost_a) / cost_a
    # The same exact worst case for both: IPOPT is within 0.1 % of the optimum (thesis 3.13-3.14; the lower speed
    # band makes the set non-convex, so sampling may win by a hair), the sampling reference within 1 %.
    assert np.all(rel[ok] > -1e-3) and np.all(rel[ok] < 0.01)
    assert doc["steps"]["rel_gap_min"] == pytest.approx(rel.min())
    assert doc["steps"]["rel_gap_max"] == pytest.approx(rel.max())
    assert all(float(r["solve_time_a"]) > 0 and float(r["solve_time_b"]) > 0 for r in rows)
    assert (out / "compare.png").read_bytes()[:4] == b"\x89PNG"


def test_controller_types_compare_without_a_step_gap(tmp_path):
    result = compare("ch3-zigzag", ("minmax", "pn"), quick=True, overrides=("duration=10.0",))
    assert result.records == [] and result.summary == {}
    for name in ("minmax", "pn"):
        assert result.metrics[name]["steps"] == 200 and np.isfinite(result.metrics[name]["dist_mean"])
    assert result.metrics["minmax"]["dist_mean"] != result.metrics["pn"]["dist_mean"]


@pytest.mark.parametrize("args, message", [
    (["ch3-zigzag", "--controllers", "opti,magic"], "unknown controller 'magic'"),
    (["ch3-zigzag", "--controllers", "opti,opti"], "must differ"),
    (["ch3-zigzag", "--controllers", "opti"], "expected two names"),
    (["demo-pursuit", "--controllers", "opti,sampling"], "also use ['pn']"),
    (["no-such-scenario", "--controllers", "opti,sampling"], "unknown scenario"),
    (["ch3-zigzag", "--controllers", "opti,sampling", "--runs", "0"], "--runs: must be >= 1"),
])
def test_bad_compare_requests_exit_2_with_one_line(tmp_path, capsys, args, message):
    out = tmp_path / "never"
    assert main(["compare", *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and not out.exists()
