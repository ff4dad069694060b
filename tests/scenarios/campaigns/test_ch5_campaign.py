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

from chase.scenarios.campaigns.runner import run_campaign
from chase.scenarios.campaigns.store import RunRecord
from chase.scenarios.campaigns.table_5_1 import THESIS, applies, paired, table_5_1, table_markdown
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
        # pd: clearly lower energy, the same mean score, clearly larger area
        out.append(_record("pd", i, thesis_energy_mean=base["thesis_energy_mean"] - 20.0 + rng.normal(0, 1),
                           thesis_score=base["thesis_score"] + (0.01 if i % 2 else -0.01),
                           dist_area=base["dist_area"] + 300.0 + rng.normal(0, 10)))
    return out


def test_table_5_1_pairs_runs_and_gives_verdicts_against_the_thesis_direction():
    records = _records()
    table = table_5_1(records, ["original", "pd"])
    energy = table["comparisons"]["pd"]["energy"]
    assert energy["n"] == 6 and energy["verdict"] == "better" and energy["agrees_with_thesis"]
    assert energy["mean_diff"] == pytest.approx(np.mean([r.metrics["thesis_energy_mean"] for r in records[1::2]])
                                                - np.mean([r.metrics["thesis_energy_mean"] for r in records[::2]]))
    area = table["comparisons"]["pd"]["area"]
    assert area["verdict"] == "worse" and area["agrees_with_thesis"]  # the thesis' adaptive area is larger too
    assert table["comparisons"]["pd"]["score"]["verdict"] == "no clear difference"
    assert not table["comparisons"]["pd"]["score"]["agrees_with_thesis"]
    assert table["rows"]["original"]["energy"]["n"] == 6 and table["thesis"] == THESIS
    text = table_markdown(table, 6)
    assert "| thesis: original | 10.5 | 0.78 | 150 | 100 |" in text
    assert "- pd vs original, energy:" in text and "better; the direction agrees" in text


def test_table_5_1_pairs_only_shared_runs_and_skips_failures():
    records = _records(4)
    records[1] = RunRecord("pd", 0, 0, "failed", "ValueError: x", (), {}, 0.0)
    e = paired(records, "pd", "original", "thesis_energy_mean", -1)
    assert e["n"] == 3
    assert paired(records[:2], "pd", "original", "thesis_energy_mean", -1) == {
        "n": 0, "mean_diff": None, "se": None, "verdict": "no clear difference"}
    one = paired(records[:4], "pd", "original", "thesis_energy_mean", -1)
    assert one["n"] == 1 and math.isinf(one["se"]) and one["verdict"] == "no clear difference"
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


def test_chase_mc_ch5_adaptive_quick_writes_table_5_1(tmp_path, capsys):
    out = tmp_path / "mc"
    assert main(["mc", "ch5-adaptive", "--runs", "1", "--quick", "--workers", "2", "--out", str(out)]) == 0
    assert f"wrote {out / 'table_5_1.md'}" in capsys.readouterr().out
    _check_adaptive_campaign(out, 1)
    with (out / "runs.csv").open() as fh:
        area = {row["variant"]: float(row["dist_area"]) for row in csv.DictReader(fh)}
    assert area["original"] != area["original_gust"]  # the gust (10-15 s) acts inside the quick 20 s


@pytest.mark.slow
def test_chase_mc_ch5_adaptive_100_runs(tmp_path):
    out = tmp_path / "mc"
    assert main(["mc", "ch5-adaptive", "--runs", "100", "--workers", "2", "--out", str(out)]) == 0
    _check_adaptive_campaign(out, 100)
