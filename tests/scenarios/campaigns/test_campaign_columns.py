"""The campaign files read the store once, in columns: ``runs.csv``, ``summary.json``, ``timing.json`` and
Table 5.1 equal what a direct, row-by-row reading of ``runs.sqlite`` gives, whatever the chunk size.

The expected values are computed here from the rows read with ``sqlite3`` and plain numpy, independently of
:mod:`chase.scenarios.campaigns.columns`; the comparisons are exact (floats included), as the files were before
the summary read columns.
"""
from __future__ import annotations

import csv
import io
import json
import math
import sqlite3
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy import stats

from chase.scenarios.campaigns import columns as columns_module
from chase.scenarios.campaigns import summary as summary_module
from chase.scenarios.campaigns.columns import RunColumns
from chase.scenarios.campaigns.monte_carlo import monte_carlo
from chase.scenarios.campaigns.reports import campaign_reports
from chase.scenarios.campaigns.runner import run_campaign
from chase.scenarios.campaigns.store import RunStore
from chase.scenarios.campaigns.summary import is_timing, write_report
from chase.scenarios.campaigns.table_5_1 import table_5_1, table_markdown
from chase.scenarios.config.campaign import CampaignSpec

VARIANTS = ("original", "pd", "original_gust", "pd_gust")
SPEC = CampaignSpec.from_table({"seed": 0, "randomise": {"x": {"low": 0.0, "high": 1.0}},
                                "variants": {"original": {}, "pd": {"bonus": 1.0}, "original_gust": {"gust": 1},
                                             "pd_gust": {"bonus": 1.0, "gust": 1}}})
STORED, SUMMARISED = 10, 8  # the store holds more runs than the summary reads (a campaign resumed shorter)
FILES = ("runs.csv", "summary.json", "timing.json", "table_5_1.json", "table_5_1.md", "hist_dist_area.png",
         "fig_5_3_energy.png", "fig_5_4_score.png", "fig_5_5_area.png")


def every_kind(scenario: str, overrides: tuple, seed: int, quick: bool) -> dict[str, Any]:
    """A stand-in ch5 run with metrics of every kind; some runs fail, some metrics only some runs have."""
    cfg = dict(overrides)
    x, bonus = cfg["x"], cfg.get("bonus", 0.0)
    if x > 0.8 or (bonus and x < 0.15):
        raise ValueError(f"x = {x:.3f}: stand-in failure")
    rng = np.random.default_rng(seed)
    shared, own = rng.normal(size=2)  # the run's noise, and the variant's own on top of it
    metrics: dict[str, Any] = {
        "thesis_energy_mean": 100.0 + 10.0 * x + shared - bonus * (3.0 + own), "thesis_score": 0.5 + 0.1 * bonus * x,
        "dist_area": 1500.0 + 300.0 * x + 5.0 * shared + 20.0 * bonus * own, "steps": 200 + seed % 7,
        "captured": x < 0.4,
        "big": 2**60 + seed % 5, "t_capture": 3.0 * x if x < 0.4 else math.nan, "outcome": "captured" if x < 0.4
        else "escaped", "label": "low" if x < 0.5 else x, "never": math.nan, "solve_time_mean": 1e-3 * (1 + x)}
    if x < 0.5:
        metrics["t_reach"] = 10.0 * x  # a metric first seen after some runs
    if cfg.get("gust"):
        metrics["wind_score_gust"] = 0.3 + 0.1 * x  # a metric of some variants only
    return metrics


def _write(out: Path, store: RunStore) -> None:
    """The summary files and the reports of the store's campaign, as ``chase mc`` writes them."""
    columns = RunColumns.from_store(store, list(VARIANTS), SUMMARISED)
    summary = write_report(out, columns, identity=store.identity() or {}, runs=SUMMARISED, histograms=(),
                           preferred=("dist_area",))
    campaign_reports(out, summary, columns)


@pytest.fixture(scope="module")
def campaign(tmp_path_factory) -> Path:
    """:data:`STORED` runs of every variant, then the files of the first :data:`SUMMARISED` (default chunks)."""
    out = tmp_path_factory.mktemp("columns")
    run_campaign("every-kind", SPEC, every_kind, out, runs=STORED, workers=1)
    run_campaign("every-kind", SPEC, every_kind, out, runs=SUMMARISED, workers=1, resume=True, preferred_histograms=(
        "dist_area",), reports=campaign_reports)
    return out


def _rows(out: Path, runs: int, variants: tuple[str, ...]) -> dict[str, list[tuple]]:
    """Each variant's stored runs below ``runs``, by index: (index, seed, status, error, overrides, metrics, wall)."""
    with sqlite3.connect(out / "runs.sqlite") as db:
        rows = db.execute("SELECT variant, run_index, seed, status, error, overrides, metrics, wall_time FROM runs"
                          " WHERE run_index < ? ORDER BY variant, run_index", (runs,)).fetchall()
    return {v: [(i, s, st, e, json.loads(o), json.loads(m), w) for name, i, s, st, e, o, m, w in rows if name == v]
            for v in variants}


def _names(rows: dict[str, list[tuple]]) -> list[str]:
    names: dict[str, None] = {}
    for runs in rows.values():
        for run in runs:
            names.update(dict.fromkeys(run[5]))
    return list(names)


def _finite(runs: list[tuple], metric: str) -> dict[int, float]:
    return {r[0]: float(v) for r in runs if r[2] == "ok" and isinstance(v := r[5].get(metric), (int, float))
            and not isinstance(v, bool) and math.isfinite(v)}


def _stats(x: list[float]) -> dict[str, Any]:
    if not x:
        return {"n": 0, "mean": None, "std": None, "min": None, "median": None, "max": None}
    a = np.array(x)
    return {"n": len(x), "mean": float(np.mean(a)), "std": float(np.std(a, ddof=1)) if len(x) > 1 else None,
            "min": float(np.min(a)), "median": float(np.median(a)), "max": float(np.max(a))}


def _diffs(rows: dict[str, list[tuple]], variant: str, reference: str, metric: str) -> list[float]:
    a, b = _finite(rows[reference], metric), _finite(rows[variant], metric)
    return [b[i] - a[i] for i in sorted(a.keys() & b.keys())]


def expected_summary(rows: dict[str, list[tuple]], runs: int, identity: dict[str, Any]) -> dict[str, Any]:
    names = [m for m in _names(rows) if not is_timing(m)]
    out: dict[str, Any] = {**identity, "runs": runs, "variants": {}}
    for variant, mine in rows.items():
        metrics = {}
        for m in names:
            present = [r[5][m] for r in mine if r[2] == "ok" and r[5].get(m) is not None]
            if present and all(isinstance(v, str) for v in present):
                metrics[m] = {"n": len(present), "counts": {w: present.count(w) for w in sorted(set(present))}}
            else:
                metrics[m] = _stats(list(_finite(mine, m).values()))
        out["variants"][variant] = {"ok": sum(r[2] == "ok" for r in mine),
                                    "failed": sum(r[2] == "failed" for r in mine), "metrics": metrics}
    base, *others = rows
    if others:
        out["paired"] = {f"{v} - {base}": {m: _stats(d) for m in names if (d := _diffs(rows, v, base, m))}
                         for v in others}
    return out


def expected_timing(rows: dict[str, list[tuple]]) -> dict[str, Any]:
    names = [m for m in _names(rows) if is_timing(m)]
    return {v: {"wall_time": _stats([r[6] for r in mine if r[2] == "ok"]),
                **{m: _stats(list(_finite(mine, m).values())) for m in names}} for v, mine in rows.items()}


def expected_csv(rows: dict[str, list[tuple]]) -> str:
    names = _names(rows)
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["variant", "run_index", "seed", "status", "error", "wall_time", "overrides", *names])
    for variant, mine in rows.items():
        for i, seed, status, error, overrides, metrics, wall in mine:
            writer.writerow([variant, i, seed, status, error or "", f"{wall:.6g}",
                             json.dumps(dict(overrides), separators=(",", ":")),
                             *("" if metrics.get(m) is None else metrics[m] for m in names)])
    return buf.getvalue()


def _json(path: Path) -> Any:
    return json.loads(path.read_text())


def _check_summary_files(out: Path, runs: int, variants: tuple[str, ...]) -> dict[str, list[tuple]]:
    """The files against the rows; returns the rows. ``summary.json``'s units are the unit function's, not the
    rows': only their keys are compared (every summarised metric)."""
    rows = _rows(out, runs, variants)
    with sqlite3.connect(out / "runs.sqlite") as db:
        identity = json.loads(db.execute("SELECT value FROM campaign WHERE key = 'identity'").fetchone()[0])
    summary = _json(out / "summary.json")
    units = summary.pop("units")
    assert summary == expected_summary(rows, runs, identity)
    assert list(units) == [m for m in _names(rows) if not is_timing(m)]
    assert _json(out / "timing.json") == expected_timing(rows)
    assert (out / "runs.csv").read_text() == expected_csv(rows)
    return rows


def test_summary_and_runs_csv_are_those_of_the_rows_read_directly(campaign):
    rows = _check_summary_files(campaign, SUMMARISED, VARIANTS)
    # what the stand-in was built to exercise: a failed first row, failures not shared by every variant, the
    # runs beyond SUMMARISED left out, every kind of cell in runs.csv
    assert rows["original"][0][2] == "failed" and any(r[2] == "failed" for r in rows["pd"])
    assert [r[2] for r in rows["pd"]] != [r[2] for r in rows["original"]]
    assert all(len(v) == SUMMARISED for v in rows.values())
    csv_rows = list(csv.DictReader((campaign / "runs.csv").open()))
    ok = [r for r in csv_rows if r["status"] == "ok"]
    assert {r["captured"] for r in ok} == {"0", "1"} and all(int(r["big"]) >= 2**60 for r in ok)
    assert {r["never"] for r in ok} == {""} and "low" in {r["label"] for r in ok}
    summary = _json(campaign / "summary.json")
    assert set(summary["units"].values()) == {None}  # the stand-in's metrics have no known unit
    assert summary["variants"]["original"]["metrics"]["outcome"]["counts"]
    assert summary["variants"]["original"]["metrics"]["wind_score_gust"]["n"] == 0


def test_table_5_1_is_that_of_the_rows_read_directly(campaign):
    rows = _rows(campaign, SUMMARISED, VARIANTS)
    table = _json(campaign / "table_5_1.json")
    for variant in VARIANTS:
        for column, metric in (("energy", "thesis_energy_mean"), ("score", "thesis_score"), ("area", "dist_area")):
            x = np.array(list(_finite(rows[variant], metric).values()))
            assert table["rows"][variant][column] == {"n": x.size, "mean": float(x.mean()),
                                                      "std": float(x.std(ddof=1)), "metric": metric,
                                                      "unit": table["rows"][variant][column]["unit"]}
    for variant, reference in (("pd", "original"), ("pd_gust", "original_gust")):
        for column, metric in (("energy", "thesis_energy_mean"), ("score", "thesis_score"), ("area", "dist_area")):
            d = np.array(_diffs(rows, variant, reference, metric))
            entry = table["comparisons"][variant][column]
            assert (entry["n"], entry["mean_diff"], entry["se"]) == (
                d.size, float(d.mean()), float(d.std(ddof=1) / math.sqrt(d.size)))
            t, p = stats.ttest_rel(d, np.zeros_like(d))
            assert entry["t"] == pytest.approx(t, rel=1e-12) and entry["p"] == pytest.approx(p, rel=1e-9)
    assert (campaign / "table_5_1.md").read_text() == table_markdown(table, SUMMARISED)
    with RunStore(campaign / "runs.sqlite") as store:
        in_memory = RunColumns.from_records(store.records(), VARIANTS, SUMMARISED)
    assert json.loads(json.dumps(table_5_1(in_memory, VARIANTS))) == table


@pytest.mark.parametrize("chunk", [1, 3])
def test_the_files_do_not_depend_on_the_chunks_the_store_is_read_in(campaign, tmp_path, monkeypatch, chunk):
    """Chunks of 1 and 3 rows: a metric first seen, and a string cell, in a later chunk than the first."""
    monkeypatch.setattr(columns_module, "CHUNK", chunk)
    monkeypatch.setattr(summary_module, "CHUNK", chunk)
    (tmp_path / "runs.sqlite").write_bytes((campaign / "runs.sqlite").read_bytes())
    with RunStore(tmp_path / "runs.sqlite") as store:
        _write(tmp_path, store)
    for name in FILES:
        assert (tmp_path / name).read_bytes() == (campaign / name).read_bytes(), name


def test_a_real_campaign_s_files_are_those_of_its_rows(tmp_path):
    monte_carlo("demo-pursuit", tmp_path, runs=3, quick=True, workers=1)
    _check_summary_files(tmp_path, 3, ("base",))
