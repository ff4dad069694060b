"""The claims of the chapter 3-7 experiments (thesis 3.5, 4.4, 5.8, 6.5-6.6, 7.6): stated, and judged alike
by the quick and full runs.

The full runs take 6-40 s of CPU each (about 2 min together for chapters 3-4, 1.5 min for chapter 6), so the
comparison is marked slow; the report (`chase report --quick`) judges the quick forms. Only the claims a run
decides (its ``metrics.json``) are compared here; those of the campaigns (ch6-breakaway's breakaway.json,
``summary.json``, ``comparison.json``) are judged on the campaigns' runs, which a quick campaign shares with the
full one (the same seeds and starts).
"""
from __future__ import annotations

import pytest

from chase.scenarios.analysis.extensions import run_metrics
from chase.scenarios.config.build import run_scenario
from chase.scenarios.config.claims import judge
from chase.scenarios.config.scenario import load_claims, load_scenario

CH3_4 = ("ch3-constraints", "ch3-straight", "ch3-zigzag", "ch3-evasive-3d", "ch4-fpa-options", "ch4-image-size",
         "ch4-below", "ch4-above")
CH5_RUNS = ("ch5-helix", "ch5-diamond", "ch5-climb", "ch5-zmanoeuvre", "ch5-evasive")
"""The chapter 5 closed loops (ch5-adaptive's claims are on its campaign's Table 5.1)."""
CH7 = ("ch7-countermeasure", "ch7-projectile", "ch7-compare")
FIGURES = {"trajectories", "states", "distance", "manoeuvre", "engagements", "altitude", "image_size"}
"""The figures a chapter 3-4 run writes (chase.scenarios.analysis.plots, .ch3_4.plots)."""
CH6 = ("ch6-coop-single", "ch6-swarm", "ch6-breakaway")
CH6_FIGURES = {"team_trajectories", "velocities", "accelerations", "separations", "altitude_band", "cluster",
               "altitude_cost"}
"""The figures a chapter 6 run writes (chase.scenarios.analysis.ch6.plots)."""


@pytest.mark.parametrize("name", CH3_4)
def test_every_chapter_3_4_experiment_states_its_claims(name):
    claims = load_claims(name)
    assert claims and all(c.comparable and not c.campaign for c in claims)
    assert {c.figure for c in claims} <= FIGURES
    assert all(c.thesis.startswith(("3.", "4.")) for c in claims)


@pytest.mark.parametrize("name", CH6)
def test_every_chapter_6_experiment_states_its_claims(name):
    claims = load_claims(name)
    assert any(not c.campaign for c in claims) and all(c.comparable for c in claims)
    assert {c.figure for c in claims} <= CH6_FIGURES | {""}
    assert all(c.thesis.startswith("6.") for c in claims)


@pytest.mark.parametrize("name", CH7)
def test_every_chapter_7_experiment_states_its_claims(name):
    claims = load_claims(name)
    assert 1 <= len(claims) <= 4 and all(c.thesis.startswith(("7.", "Table 7.", "Fig. 7.")) for c in claims)
    assert all(c.reason.strip() for c in claims if c.direction is not None)  # a weaker rule says why


@pytest.mark.slow
@pytest.mark.parametrize("name", CH3_4 + CH5_RUNS + CH6 + ("ch7-countermeasure", "ch7-projectile"))
def test_the_quick_form_judges_every_claim_as_the_full_run(name):
    claims = [c for c in load_claims(name) if not c.campaign]
    verdicts = {}
    for quick in (True, False):
        scenario = load_scenario(name, quick=quick)
        metrics = run_metrics(scenario, run_scenario(scenario))
        verdicts[quick] = [judge(c, metrics) for c in claims]
    assert [j.verdict for j in verdicts[True]] == [j.verdict for j in verdicts[False]]
    for j in verdicts[False]:
        assert j.verdict != "not comparable", j.claim.metric
        assert j.verdict == "reproduced" or j.claim.reason, f"{j.claim.metric}: a verdict but no measured reason"
