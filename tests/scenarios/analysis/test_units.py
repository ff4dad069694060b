"""Units in the output files: every metric any bundled scenario produces has one, and ``log.npz`` names its frame.

The registry (:data:`chase.scenarios.analysis.metrics.UNITS`) is checked against what the scenarios really
produce, a short closed loop of each (a metric that a run adds and the table lacks fails here), and, slow, the
quick runs the report flies (the metrics that only appear late: neutralisations, a break-away's interception).
"""
from __future__ import annotations

import json

import numpy as np
import pytest

import chase
from chase.scenarios.analysis.metrics import UNITS, unit
from chase.scenarios.config.scenario import scenario_names

NAMES = sorted(name for name, _ in scenario_names())


def _check_run(run: chase.Run, tmp_path) -> None:
    missing = sorted(k for k in run.metrics if unit(k) is None)
    assert not missing, f"metrics without a unit in chase.scenarios.analysis.metrics.UNITS: {missing}"
    arrays = run.result.arrays()
    units = dict(arrays["units"])
    assert set(units) == set(arrays) - {"frame", "units"}  # one unit per array, no more
    assert set(units.values()) <= {"1", "s", "m", "m/s", "m/s^2", "m^2", "rad"}
    np.savez(tmp_path / "log.npz", **arrays)
    with np.load(tmp_path / "log.npz", allow_pickle=False) as log:  # strings, not pickled objects
        assert str(log["frame"]).startswith("ENU: x east, y north, z up")
        assert dict(log["units"]) == units


@pytest.mark.parametrize("name", NAMES)
def test_every_metric_and_array_of_a_short_run_has_a_unit(name, tmp_path):
    _check_run(chase.run(name, ["duration=2"]), tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_every_metric_of_a_quick_run_has_a_unit(name, tmp_path):
    _check_run(chase.run(name, quick=True), tmp_path)


@pytest.mark.parametrize(("name", "expected"), [
    # as computed: the sum of |u|^2 dt, the trapezoid of d over t, (7.20e), (5.30)-(5.34), (6.19a), counts
    ("control_effort", "m^2/s^3"), ("dist_area", "m s"), ("p_met", "1/s"), ("thesis_energy", "J/kg"),
    ("cluster_area_mean", "m^2"), ("uav1.filter_slack_max", "m/s^2"), ("steps", "1"), ("termination", "1"),
    # the per-agent prefix is the agent's; parametrised names take their family's unit
    ("target2.path_rms_error", "m"), ("uav0.t_neutralised", "s"), ("uav1.heading_sweep_after_300", "rad"),
    ("t_image_settle_5pct", "s"), ("target_lateral_ratio_300", "1"),
])
def test_units_are_those_of_the_computation(name, expected):
    assert unit(name) == expected


def test_the_table_is_one_unit_per_name_in_si_strings():
    assert set(UNITS.values()) <= {"1", "s", "m", "m s", "m^2", "m/s", "m/s^2", "m^2/s^3", "rad", "rad/s", "J/kg",
                                   "1/s"}


def test_a_run_folder_has_units_beside_its_flat_metrics(tmp_path):
    run = chase.run("demo-pursuit", ["duration=2"])
    run.write(tmp_path / "run")
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    units = json.loads((tmp_path / "run" / "units.json").read_text())
    assert list(units) == list(metrics) and all(isinstance(u, str) and u for u in units.values())
    assert all(not isinstance(v, dict) for v in metrics.values())  # metrics.json stays name -> value
    assert units["steps"] == "1" and isinstance(metrics["steps"], int) and units["dist_mean"] == "m"
