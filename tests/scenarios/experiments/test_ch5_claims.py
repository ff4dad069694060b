"""The claims of the chapter 5 experiments (thesis 5.5-5.8): stated, and Table 5.1's resolved.

The quick-against-full comparison of the closed loops is with the other chapters' (test_experiment_claims, slow);
ch5-adaptive's claims read its campaign's ``table_5_1.json``: a fast test checks that they resolve in a table
built from hand-made run records.
"""
from __future__ import annotations

import numpy as np
import pytest

from chase.scenarios.campaigns.columns import RunColumns
from chase.scenarios.campaigns.store import RunRecord
from chase.scenarios.campaigns.table_5_1 import table_5_1
from chase.scenarios.config.claims import judge
from chase.scenarios.config.scenario import load_claims

CH5_RUNS = ("ch5-helix", "ch5-diamond", "ch5-climb", "ch5-zmanoeuvre", "ch5-evasive")
FIGURES = {"trajectories", "states", "distance", "manoeuvre", "altitude", "ch5_tracking"}
"""The figures a chapter 5 run writes (chase.scenarios.analysis.plots, .ch3_4.plots, .ch5.plots)."""
VARIANTS = ("original", "heuristic", "pd", "original_gust", "heuristic_gust", "pd_gust")


@pytest.mark.parametrize("name", CH5_RUNS)
def test_every_chapter_5_experiment_states_its_claims(name):
    claims = load_claims(name)
    assert 1 <= len(claims) <= 4 and all(c.comparable and not c.campaign for c in claims)
    assert {c.figure for c in claims} <= FIGURES
    assert all(c.thesis.startswith("5.") for c in claims)


def test_table_5_1_claims_resolve_in_the_campaign_table():
    """Every ch5-adaptive claim reads a number of table_5_1.json: a table of hand-made records, the PD variant
    clearly better on all three indices, the heuristic on none, gives a verdict for each."""
    records = []
    for i in range(4):
        for v in VARIANTS:
            better = v.startswith("pd")
            records.append(RunRecord(v, i, i, "ok", None, (), {
                "thesis_energy_mean": 160.0 - (5.0 + i if better else 0.0) + 0.1 * i,
                "thesis_score": 0.5 + (0.05 + 0.01 * i if better else 0.0),
                "dist_area": 500.0 + (50.0 + i if better else 0.0)}, 1.0))
    table = table_5_1(RunColumns.from_records(records), list(VARIANTS))
    claims = load_claims("ch5-adaptive")
    assert claims and all(c.file == "table_5_1.json" and c.thesis.startswith("5.") for c in claims)
    verdicts = {c.metric: judge(c, table).verdict for c in claims}
    assert "not comparable" not in verdicts.values()
    assert all(verdicts[f"comparisons.pd.{k}.p_thesis"] == "reproduced" for k in ("energy", "score", "area"))
    # the heuristic's score equals the original's: t = 0, p_thesis 0.5, not below it
    assert verdicts["comparisons.heuristic.score.p_thesis"] == "not reproduced"
    assert np.isclose(table["comparisons"]["heuristic"]["score"]["p_thesis"], 0.5)
