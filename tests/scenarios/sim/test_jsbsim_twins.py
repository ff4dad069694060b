"""The JSBSim twins of 3.5.3, 5.8.2 and 7.6.1 in their quick forms, against their point-mass originals.

Each quick form is the scenario's own (``quick_duration``): ch3-zigzag's whole 100 s, ch5-evasive's 55 s,
ch7-countermeasure's 90 s (its mission ends at about 33 s on the aircraft, 47 s on the point mass).
"""
import pytest

pytest.importorskip("jsbsim")

from chase.scenarios.analysis.extensions import run_metrics
from chase.scenarios.config.build import run_scenario
from chase.scenarios.config.claims import judge
from chase.scenarios.config.scenario import load_claims, load_scenario


def _metrics(name):
    scenario = load_scenario(name, quick=True)
    return run_metrics(scenario, run_scenario(scenario))


def test_the_zigzag_twin_keeps_the_target_in_the_band_at_least_80_percent_as_long_as_the_original():
    twin, original = _metrics("ch3-zigzag-jsbsim"), _metrics("ch3-zigzag")
    assert twin["frac_in_range"] >= 0.8 * original["frac_in_range"] > 0.0
    relative = next(c for c in load_claims("ch3-zigzag-jsbsim") if c.relative)
    assert judge(relative, twin, original).verdict == "reproduced"
    assert judge(relative, twin).verdict == "not comparable"  # no original beside it
    assert twin["solver_failures"] == 0 and twin["height_error_max"] <= 20.0


def test_the_mission_twin_neutralises_all_three_intruders():
    m = _metrics("ch7-countermeasure-jsbsim")
    assert m["targets_neutralised"] == 3 and m["mission_complete"] == 1 and m["targets_reached_facility"] == 0


def test_the_evasive_twin_keeps_the_safety_distance_and_logs_the_airframe():
    m = _metrics("ch5-evasive-jsbsim")
    assert m["min_sep_uav_target"] >= 10.0  # the safety layer's d_safe
    # The aircraft flies its planner's commands within its bank limit, never below its stall speed.
    assert m["bank_abs_max"] <= 0.5236 + 0.1 and m["airspeed_min"] > 17.5
    assert 0.0 < m["acc_rms_error"] < 5.0
