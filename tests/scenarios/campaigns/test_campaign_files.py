"""A campaign's files carry their types and units: integers stay integers in ``runs.csv``, ``summary.json`` has
a ``units`` map, and the bar of the runs appears only when asked for."""
from __future__ import annotations

import csv
import json
import math

from chase.scenarios.campaigns.monte_carlo import monte_carlo
from chase.scenarios.campaigns.runner import run_campaign
from chase.scenarios.config.campaign import CampaignSpec

SPEC = CampaignSpec.from_table({"runs": 3, "variants": {"a": {}, "b": {}}})
UNITS = {"steps": "1", "captured": "1", "area": "m s", "t_capture": "s", "outcome": "1"}


def typed(scenario, overrides, seed, quick):
    """A stand-in run with one metric of every kind: an int, a bool flag, a float, a NaN and a label."""
    return {"steps": 200 + seed % 7, "captured": seed % 2 == 0, "area": 1.5, "t_capture": math.nan,
            "outcome": "escaped"}


def _csv(path):
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def test_integers_stay_integers_and_a_missing_number_is_an_empty_cell(tmp_path):
    run_campaign("typed", SPEC, typed, tmp_path, workers=1, unit=UNITS.get)
    rows = _csv(tmp_path / "runs.csv")
    assert len(rows) == 6
    for row in rows:
        assert int(row["steps"]) >= 200 and row["steps"].isdigit()  # 200, not 200.0
        assert row["captured"] in ("0", "1")  # a flag is 0 or 1
        assert int(row["run_index"]) >= 0 and row["seed"].isdigit()
        assert row["area"] == "1.5" and row["t_capture"] == "" and row["outcome"] == "escaped"
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["units"] == UNITS  # every metric it summarises, from the unit function


def test_a_metric_without_a_known_unit_is_null(tmp_path):
    run_campaign("typed", SPEC, typed, tmp_path, workers=1)
    assert set(json.loads((tmp_path / "summary.json").read_text())["units"].values()) == {None}


def test_the_bar_of_the_runs_is_off_unless_asked(tmp_path, capsys):
    run_campaign("typed", SPEC, typed, tmp_path / "quiet", workers=1)
    assert "%|" not in capsys.readouterr().err
    run_campaign("typed", SPEC, typed, tmp_path / "shown", workers=1, progress=True)
    assert "mc typed: 100%|" in capsys.readouterr().err


def test_a_bundled_campaign_gives_every_metric_a_unit_and_integer_steps(tmp_path):
    summary, _ = monte_carlo("demo-pursuit", tmp_path, runs=2, quick=True, workers=1)
    units = json.loads((tmp_path / "summary.json").read_text())["units"]
    metrics = summary["variants"]["base"]["metrics"]
    assert set(units) == set(metrics) and None not in units.values()
    assert units["dist_area"] == "m s" and units["steps"] == "1"
    for row in _csv(tmp_path / "runs.csv"):
        assert row["steps"].isdigit() and row["solver_failures"].isdigit() and "." in row["dist_mean"]
