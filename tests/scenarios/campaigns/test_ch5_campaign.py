"""Chapter 5 campaigns: the safety controller over randomised evasive engagements, and Table 5.1's analogue.

The default suite flies the ``--quick`` forms (a few runs of 20 s); the
100-run campaigns of thesis 5.8.2 are marked slow. The Table 5.1 logic is
checked exactly on hand-made run records.
"""
from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest
import tomllib

from chase.scenarios.campaigns.columns import RunColumns
from chase.scenarios.campaigns.runner import run_campaign
from chase.scenarios.campaigns.store import RunRecord
from chase.scenarios.campaigns.table_5_1 import (
    THESIS,
    VERDICTS,
    applies,
    p_thesis,
    paired,
    paired_t,
    table_5_1,
    table_markdown,
    verdict,
)
from chase.scenarios.campaigns.task import run_engine
from chase.scenarios.cli.main import main
from chase.scenarios.config.campaign import CampaignSpec
from chase.scenarios.config.scenario import resolve_path

D_SAFE = 10.0
MARGIN = 0.5  # m: how far inside d_safe a run may come with the safety controller on
VARIANTS = ("original", "heuristic", "pd", "original_gust", "heuristic_gust", "pd_gust")


def _spec(name: str) -> CampaignSpec:
    with resolve_path(name).open("rb") as fh:
        return CampaignSpec.from_table(tomllib.load(fh)["campaign"])


def _safety_campaign(tmp_path, runs: int, quick: bool) -> dict[str, dict[int, float]]:
    out = tmp_path / "mc"
    summary = run_campaign("ch5-evasive", _spec("ch5-evasive"), run_engine, out, runs=runs, workers=2, quick=quick,
                           progress=False)
    assert summary["variants"]["safety"]["failed"] == summary["variants"]["no_safety"]["failed"] == 0
    with (out / "runs.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    sep: dict[str, dict[int, float]] = {"safety": {}, "no_safety": {}}
    for row in rows:
        sep[row["variant"]][int(row["run_index"])] = float(row["min_sep_uav_target"])
        if row["variant"] == "no_safety":
            assert float(row["safety_activations"]) == 0
    assert len(sep["safety"]) == len(sep["no_safety"]) == runs
    return sep


def test_safety_campaign_quick_keeps_d_safe(tmp_path):
    sep = _safety_campaign(tmp_path, runs=3, quick=True)
    assert min(sep["safety"].values()) >= D_SAFE - MARGIN


@pytest.mark.slow
def test_safety_campaign_keeps_d_safe_in_100_runs_and_without_it_one_run_violates_it(tmp_path):
    sep = _safety_campaign(tmp_path, runs=100, quick=False)
    assert min(sep["safety"].values()) >= D_SAFE - MARGIN
    violations = {i: d for i, d in sep["no_safety"].items() if d < D_SAFE - MARGIN}
    print(f"without the safety layer, runs closer than {D_SAFE - MARGIN} m: {violations}")
    assert violations


# ------------------------------------------------------------------ Table 5.1 from hand-made records
def _record(variant: str, index: int, **metrics: float) -> RunRecord:
    return RunRecord(variant, index, index, "ok", None, (), dict(metrics), 1.0)


def _records(n: int = 6) -> list[RunRecord]:
    rng = np.random.default_rng(0)
    out = []
    for i in range(n):
        base = {"thesis_energy_mean": 100.0 + rng.normal(0, 5), "thesis_score": 0.5 + rng.normal(0, 0.02),
                "dist_area": 1500.0 + rng.normal(0, 100)}
        out.append(_record("original", i, **base))
        # pd: clearly lower energy, the same mean score (+-0.01 alternately), clearly larger area
        out.append(_record("pd", i, thesis_energy_mean=base["thesis_energy_mean"] - 20.0 + rng.normal(0, 1),
                           thesis_score=base["thesis_score"] + (0.01 if i % 2 else -0.01),
                           dist_area=base["dist_area"] + 300.0 + rng.normal(0, 10)))
    return out


def _pairs(diffs: list[float], metric: str = "thesis_score") -> list[RunRecord]:
    """Original at 0.5 and the pd variant at 0.5 + diffs[i] in run i."""
    return [r for i, d in enumerate(diffs) for r in (_record("original", i, **{metric: 0.5}),
                                                     _record("pd", i, **{metric: 0.5 + d}))]


def test_table_5_1_pairs_runs_and_gives_verdicts_against_the_thesis_direction():
    records = _records()
    table = table_5_1(RunColumns.from_records(records), ["original", "pd"])
    energy = table["comparisons"]["pd"]["energy"]
    assert energy["n"] == 6 and energy["verdict"] == "agrees" and energy["p"] < 1e-6  # lower, as the thesis'
    assert energy["mean_diff"] == pytest.approx(np.mean([r.metrics["thesis_energy_mean"] for r in records[1::2]])
                                                - np.mean([r.metrics["thesis_energy_mean"] for r in records[::2]]))
    area = table["comparisons"]["pd"]["area"]
    assert area["verdict"] == "agrees"  # larger, as the thesis' 175 vs 150 (a farther track, not a better one)
    score = table["comparisons"]["pd"]["score"]
    assert score["verdict"] == "not significant" and score["mean_diff"] == pytest.approx(0.0, abs=1e-12)
    assert table["rows"]["original"]["energy"]["n"] == 6 and table["thesis"] == THESIS
    text = table_markdown(table, 6)
    assert "| thesis: original | 10.5 | 0.78 | 150 | 100 |" in text
    assert "- pd vs original, energy:" in text and "(n = 6, p = " in text and text.count("): agrees") == 2
    assert "- pd vs original, score: " in text and text.count("): not significant") == 1
    assert "direction" not in text.split("Paired differences")[1].split("\n\n", 1)[1]


@pytest.mark.parametrize(("diffs", "metric", "expected"), [
    # paired t on n - 1 = 3 degrees of freedom: t = mean / (sd / 2)
    ([0.02, 0.03, 0.025, 0.035], "thesis_score", "agrees"),  # t = 8.52, p = 0.003: higher, as the thesis'
    ([-0.02, -0.03, -0.025, -0.035], "thesis_score", "disagrees"),  # lower, significantly
    ([0.05, -0.01, 0.04, -0.02], "thesis_score", "not significant"),  # t = 0.85, p = 0.46: the sign agrees ...
    ([-0.05, 0.01, -0.04, 0.02], "thesis_score", "not significant"),  # ... or not: neither is a verdict
    ([-5.0, -6.0, -5.5, -6.5], "thesis_energy_mean", "agrees"),  # lower energy is the thesis' direction
    ([5.0, 6.0, 5.5, 6.5], "thesis_energy_mean", "disagrees"),
    ([30.0, 40.0, 35.0, 45.0], "dist_area", "agrees"),  # the thesis' adaptive area is the larger
    ([0.03], "thesis_score", "not significant"),  # one pair: no test
    ([0.03, 0.03, 0.03], "thesis_score", "agrees"),  # identical non-zero differences: t infinite
    ([0.0, 0.0, 0.0], "thesis_score", "not significant"),
])
def test_verdict_rule_on_constructed_records(diffs, metric, expected):
    sign = {"thesis_score": 1.0, "thesis_energy_mean": -1.0, "dist_area": 1.0}[metric]
    e = paired(RunColumns.from_records(_pairs(diffs, metric)), "pd", "original", metric, sign)
    assert e["verdict"] == expected and e["verdict"] in VERDICTS
    assert e["n"] == len(diffs) and e["mean_diff"] == pytest.approx(np.mean(diffs))
    # the claims' number: below ALPHA / 2 exactly when the verdict agrees (a claim cannot read the word)
    assert (e["p_thesis"] is not None and e["p_thesis"] < 0.025) == (expected == "agrees")


def test_p_thesis_is_the_one_sided_p_value_of_the_thesis_direction():
    """t = 8.5206 on 3 degrees of freedom (above): two-sided p = 0.0034, so 0.0017 in the direction of t and
    1 - 0.0017 = 0.9983 against it; t = 0 gives 0.5 either way."""
    assert p_thesis(8.5206, 4, 1.0) == pytest.approx(0.0017, abs=1e-4)
    assert p_thesis(8.5206, 4, -1.0) == pytest.approx(0.9983, abs=1e-4)
    assert p_thesis(0.0, 4, -1.0) == pytest.approx(0.5) and p_thesis(-math.inf, 4, -1.0) == 0.0


def test_paired_t_matches_the_textbook_statistic():
    """d = 0.02, 0.03, 0.025, 0.035: mean 0.0275, sd 0.006455, t = 0.0275 / (0.006455 / 2) = 8.5206, p = 0.0034."""
    t, p = paired_t(np.array([0.02, 0.03, 0.025, 0.035]))
    assert t == pytest.approx(8.5206, rel=1e-4) and p == pytest.approx(0.0034, abs=1e-4)
    assert verdict(0.0275, 0.049, 1.0) == "agrees" and verdict(0.0275, 0.05, 1.0) == "not significant"
    assert verdict(None, None, 1.0) == "not significant"


def test_table_5_1_pairs_only_shared_runs_and_skips_failures():
    records = _records(4)
    records[1] = RunRecord("pd", 0, 0, "failed", "ValueError: x", (), {}, 0.0)
    e = paired(RunColumns.from_records(records), "pd", "original", "thesis_energy_mean", -1)
    assert e["n"] == 3
    assert paired(RunColumns.from_records(records[:2]), "pd", "original", "thesis_energy_mean", -1) == {
        "n": 0, "mean_diff": None, "se": None, "t": None, "p": None, "p_thesis": None, "verdict": "not significant"}
    one = paired(RunColumns.from_records(records[:4]), "pd", "original", "thesis_energy_mean", -1)
    assert one["n"] == 1 and math.isinf(one["se"]) and one["p"] is None and one["p_thesis"] is None
    assert one["verdict"] == "not significant"
    assert applies(["original", "heuristic_gust", "heuristic"]) and not applies(["safety", "no_safety"])


# ------------------------------------------------------------------ chase mc ch5-adaptive
def _check_adaptive_campaign(out, runs: int) -> None:
    table = json.loads((out / "table_5_1.json").read_text())
    summary = json.loads((out / "summary.json").read_text())
    assert set(table["rows"]) == set(VARIANTS) and set(table["comparisons"]) == set(VARIANTS) - {
        "original", "original_gust"}
    for variant in VARIANTS:
        stats = summary["variants"][variant]
        assert stats["ok"] == runs and stats["failed"] == 0
        for column, metric in (("energy", "thesis_energy_mean"), ("score", "thesis_score"), ("area", "dist_area")):
            assert table["rows"][variant][column]["mean"] == pytest.approx(stats["metrics"][metric]["mean"])
        adaptive = stats["metrics"]["adaptive_updates"]
        assert (adaptive["min"] > 0) == (not variant.startswith("original")) and adaptive["max"] <= 600
        assert (stats["metrics"]["wind_score_gust"]["n"] == runs) == variant.endswith("_gust")
    for name in ("table_5_1.md", "fig_5_3_energy.png", "fig_5_4_score.png", "fig_5_5_area.png"):
        assert (out / name).stat().st_size > 0
    assert (out / "table_5_1.md").read_text().startswith(f"# Table 5.1 analogue: {runs} paired")


def _run_metrics(out, metric: str) -> dict[str, float]:
    with (out / "runs.csv").open() as fh:
        return {row["variant"]: float(row[metric]) for row in csv.DictReader(fh)}


def test_chase_mc_ch5_adaptive_quick_writes_table_5_1(tmp_path, capsys):
    out = tmp_path / "mc"
    assert main(["mc", "ch5-adaptive", "--runs", "1", "--quick", "--workers", "2", "--out", str(out)]) == 0
    assert f"wrote {out / 'table_5_1.md'}" in capsys.readouterr().out
    _check_adaptive_campaign(out, 1)
    area, score, energy = (_run_metrics(out, m) for m in ("dist_area", "thesis_score", "thesis_energy_mean"))
    assert area["original"] != area["original_gust"]  # the gust (10-15 s) acts inside the quick 20 s
    # Regression checks, thresholds calibrated on our own run 0 (seed 5), not thesis numbers. The score is the
    # mean speed ratio (scenarios.analysis.ch5.indices), so it rises only if the adapted band is flown, not
    # only planned: run 0 measured +0.041 (heuristic) and +0.082 (pd), +0.033 and +0.144 in the gust, where
    # planning alone gave -0.001 and -0.005 (+0.004 and -0.012 in the gust).
    for layer in ("heuristic", "pd"):
        for wind in ("", "_gust"):
            assert score[layer + wind] - score["original" + wind] > 0.02, layer + wind
    # The PD band no longer collapses to [5, 5] m/s behind the target: run 0 measured +3.9 J/kg (+3.3 in the
    # gust) over the original; the collapsing band cost +26.4 J/kg (+41.2 in the gust).
    assert energy["pd"] - energy["original"] < 10.0 and energy["pd_gust"] - energy["original_gust"] < 10.0


@pytest.mark.slow
def test_chase_mc_ch5_adaptive_100_runs(tmp_path):
    out = tmp_path / "mc"
    assert main(["mc", "ch5-adaptive", "--runs", "100", "--workers", "2", "--out", str(out)]) == 0
    _check_adaptive_campaign(out, 100)
