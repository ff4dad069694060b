"""The ``[[claim]]`` tables: their rules, their verdicts, their validation, and every experiment states some."""
from __future__ import annotations

import math

import pytest

from chase.scenarios.config.claims import VERDICTS, judge, lookup, parse_claims, split_twin
from chase.scenarios.config.scenario import (
    load_claims,
    load_scenario,
    read_table,
    resolve_path,
    scenario_from_table,
    scenario_names,
)


def _claim(**extra):
    table = {"thesis": "Fig. 1", "text": "a claim", "metric": "m", "reproduced": {"below": 10.0}, **extra}
    return parse_claims([table])[0]


@pytest.mark.parametrize("rule, value, holds", [
    ({"below": 10.0}, 9.99, True), ({"below": 10.0}, 10.0, False),
    ({"above": 1.0}, 1.0, False), ({"at_least": 1.0}, 1.0, True), ({"at_most": 1.0}, 1.0, True),
    ({"between": [2.0, 3.0]}, 3.0, True), ({"between": [2.0, 3.0]}, 3.01, False),
    ({"equals": 1.0}, 1.0, True), ({"equals": 1.0}, 0.0, False),
    ({"above": 0.0, "below": 1.0}, 0.5, True), ({"above": 0.0, "below": 1.0}, 1.5, False),
])
def test_a_rule_holds_when_every_bound_does(rule, value, holds):
    assert (judge(_claim(reproduced=rule), {"m": value}).verdict == "reproduced") is holds


def test_within_is_relative_to_the_thesis_number():
    claim = _claim(reproduced={"within": 0.1}, thesis_value=-20.0)
    assert judge(claim, {"m": -21.9}).verdict == "reproduced"
    assert judge(claim, {"m": -22.1}).verdict == "not reproduced"
    assert "within 10 % of -20" in judge(claim, {"m": 0.0}).rule


def test_the_four_verdicts():
    claim = _claim(direction={"below": 100.0}, reason="measured: the orbit is 40 m wide")
    assert [judge(claim, doc).verdict for doc in ({"m": 5.0}, {"m": 50.0}, {"m": 500.0}, {}, {"m": math.nan},
                                                  None)] == ["reproduced", "direction only", "not reproduced",
                                                             "not comparable", "not comparable", "not comparable"]
    assert judge(claim, {"m": 50.0}).detail == "measured: the orbit is 40 m wide"
    assert judge(claim, {"m": 5.0}).detail == ""  # a reproduced claim needs no reason
    assert judge(_claim(comparable=False, reason="the thesis prints no number"), {"m": 1.0}).verdict == VERDICTS[3]


def test_a_metric_path_reaches_into_nested_files_and_dotted_keys():
    summary = {"variants": {"pd": {"metrics": {"thesis_energy_mean": {"mean": 8.9}}}}}
    assert lookup(summary, "variants.pd.metrics.thesis_energy_mean.mean") == 8.9
    assert lookup({"uav0.dist_mean": 3.0}, "uav0.dist_mean") == 3.0
    assert lookup({"a": {"b.c": 1}}, "a.b.c") == 1
    assert lookup({"a": 1}, "a.b") is None


@pytest.mark.parametrize("table, match", [
    ({"thesis": "Fig. 1", "text": "t", "metric": "m"}, r"claim\[0\].reproduced: required key missing"),
    ({"thesis": "Fig. 1", "text": "t", "metric": "m", "reproduced": {}}, "needs at least one bound"),
    ({"thesis": "Fig. 1", "text": "t", "metric": "m", "reproduced": {"blow": 1}}, r"reproduced.blow: unknown key"),
    ({"thesis": "Fig. 1", "text": "t", "metric": "m", "reproduced": {"within": 0.1}}, "needs the claim's thesis_val"),
    ({"thesis": "Fig. 1", "text": "t", "metric": "m", "reproduced": {"below": 1}, "file": "x.json"}, "file: must"),
    ({"thesis": "", "text": "t", "metric": "m", "reproduced": {"below": 1}}, "thesis: must not be empty"),
    ({"thesis": "F", "text": "t", "metric": "m", "reproduced": {"below": 1}, "comparable": False}, "must say why"),
])
def test_a_bad_claim_is_an_error_of_its_file(table, match):
    with pytest.raises(ValueError, match=match):
        parse_claims([table])


def test_every_thesis_experiment_states_its_claims():
    """Every bundled scenario of a thesis experiment says what it reproduces, and its claims load."""
    for name, description in scenario_names():
        claims = load_claims(name)
        load_scenario(name)  # the claims do not get in the way of the run
        if description.startswith("Thesis"):
            assert claims, f"{name}: states no claim"
            for c in claims:
                assert c.comparable or c.reason, name


def test_a_relative_claim_is_judged_on_the_ratio_to_the_original():
    claim = _claim(relative=True, reproduced={"at_least": 0.8})
    assert judge(claim, {"m": 0.6}, {"m": 0.72}).value == pytest.approx(0.6 / 0.72)
    assert judge(claim, {"m": 0.6}, {"m": 0.72}).verdict == "reproduced"
    assert judge(claim, {"m": 0.5}, {"m": 0.72}).verdict == "not reproduced"
    for original in (None, {}, {"m": 0.0}):
        assert judge(claim, {"m": 0.6}, original).verdict == "not comparable"
    with pytest.raises(ValueError, match=r"^claim\[0\]\.relative: only a run's metrics.json"):
        _claim(relative=True, file="summary.json")


def test_twin_of_names_a_bundled_scenario():
    table = read_table(resolve_path("ch3-zigzag-jsbsim"))
    assert split_twin(dict(table)) == "ch3-zigzag"
    with pytest.raises(ValueError, match="^twin_of: 'nope' is not a bundled scenario"):
        scenario_from_table({**table, "twin_of": "nope"})
    with pytest.raises(ValueError, match="^twin_of: must be the name"):
        split_twin({"twin_of": 3})
