"""The chapter 7 mission inside the closed loop: what the pursuer sees, falling targets, events, stop, errors.

A cheap real pursuer (PN guidance at 6 m/s, which neutralises all three intruders of the thesis 7.6.1
start) flies the mission so these tests exercise the engine hook alone;
the horizon controllers and the thesis scenarios are in test_ch7_scenarios.py.
"""
from __future__ import annotations

import copy

import numpy as np
import pytest

from chase.scenarios.analysis.extensions import run_metrics
from chase.scenarios.config import registry
from chase.scenarios.config.build import run_scenario
from chase.scenarios.config.scenario import scenario_from_table
from chase.scenarios.mission import MissionParams
from chase.scenarios.pursuers.baselines import ProportionalNavigation
from chase.scenarios.pursuers.params import ProportionalNavigationParams

G = 9.81

TABLE = {
    "name": "mission-engine", "description": "engine hook", "duration": 120.0, "dt_ctrl": 0.2, "dt_sim": 0.05,
    "arena": {"lo": [-1000.0, -1000.0, -10.0], "hi": [1000.0, 1000.0, 500.0]},
    "mission": {"facility": [40.0, 120.0, 0.0], "rules": ["dwell", "capture"]},
    "uav": {"name": "uav", "pos": [30.0, 10.0, 20.0], "vel": [5.0, 3.0, 2.0], "v_min": 5.0, "v_max": 15.0,
            "ux": [-5.0, 5.0], "uy": [-2.0, 5.0], "uz": [-2.0, 2.0], "r_min": 10.0,
            "controller": {"type": "pn", "speed": 6.0}},
    "target": [
        {"name": f"q{i}", "model": "agile", "pos": pos, "vel": [2.0, 1.0, 2.0],
         "a_min": [-1.5, -2.0, -1.0], "a_max": [1.5, 2.0, 1.0], "behaviour": {"type": "intruder"}}
        for i, pos in enumerate(([15.0, 30.0, 40.0], [20.0, 60.0, 20.0], [50.0, 60.0, 40.0]))
    ],
}


class Recording(ProportionalNavigation):
    """PN guidance that records the targets it was shown at each update."""

    seen: list[tuple[float, np.ndarray]] = []

    def solve(self, obs, time_limit=None):
        Recording.seen.append((obs.t, np.array(obs.opponent_active)))
        return super().solve(obs, time_limit)


@pytest.fixture(scope="module")
def run():
    with pytest.MonkeyPatch.context() as mp:
        Recording.seen = []
        mp.setitem(registry.CONTROLLERS, "recording", registry.Entry(
            ProportionalNavigationParams, lambda p, ctx: Recording(p, ctx.model, ctx.dt_ctrl)))
        table = copy.deepcopy(TABLE)
        table["uav"]["controller"] = {"type": "recording", "speed": 6.0}
        scenario = scenario_from_table(table)
        result = run_scenario(scenario)
        return scenario, result, list(Recording.seen)


def test_pursuer_sees_only_the_tracked_target(run):
    _, r, seen = run
    assert len(seen) > 50
    for t, mask in seen:
        k = int(round(t / r.dt_sim))
        expected = np.zeros(len(r.target_names), bool)
        if r.extensions["mission"].tracked[k] >= 0:
            expected[r.extensions["mission"].tracked[k]] = True
        np.testing.assert_array_equal(mask, expected)


def test_targets_leave_the_monitor_and_the_run_ends_with_the_mission(run):
    _, r, _ = run
    left = [e for e in r.events if e.kind in ("neutralised", "reached_facility")]
    kinds = sorted(e.kind for e in left)
    assert kinds == ["neutralised", "neutralised", "reached_facility"]  # PN at 6 m/s is too slow for the third
    assert r.termination == "mission_complete"
    assert max(e.step for e in left) == len(r.t) - 1  # the run ends at the sample the last one leaves
    for e in left:
        j = r.target_names.index(e.agents[0])
        assert r.target_active[e.step, j] and not r.target_active[e.step + 1:, j].any()
        assert r.extensions["mission"].neutralised[e.step, j] == (e.kind == "neutralised")
        assert not r.extensions["mission"].neutralised[e.step - 1, j]
    reached = next(e for e in left if e.kind == "reached_facility")
    j = r.target_names.index(reached.agents[0])
    assert np.linalg.norm(r.target_pos[reached.step, j] - [40.0, 120.0, 0.0]) <= 5.0


def test_a_neutralised_target_falls_ballistically_then_rests(run):
    _, r, _ = run
    first = min((e for e in r.events if e.kind == "neutralised"), key=lambda e: e.t)
    j, k0 = r.target_names.index(first.agents[0]), first.step
    p0, v0 = r.target_pos[k0, j], r.target_vel[k0, j]
    s = r.t[k0:] - r.t[k0]
    z = p0[2] + v0[2] * s - 0.5 * G * s**2
    falling = z > 0
    np.testing.assert_allclose(r.target_pos[k0:, j][falling, 2], z[falling], atol=1e-9)
    np.testing.assert_allclose(r.target_pos[k0:, j][falling, :2], p0[:2] + np.outer(s[falling], v0[:2]), atol=1e-9)
    assert not falling.all(), "the run should outlast the fall"
    rest = r.target_pos[k0:, j][~falling]
    np.testing.assert_allclose(rest[:, 2], 0.0)
    np.testing.assert_allclose(rest, np.broadcast_to(rest[0], rest.shape))
    np.testing.assert_allclose(r.target_vel[k0:, j][~falling], 0.0)


def test_metrics_and_log_carry_the_mission(run):
    scenario, r, _ = run
    m = run_metrics(scenario, r)
    assert m["mission_complete"] == 0.0 and m["targets_neutralised"] == 2 and m["targets_reached_facility"] == 1
    assert r.termination == "mission_complete" and m["duration_capped"] == 0.0  # ended with no target left
    assert m["selection_order"].startswith(m["neutralised_order"])
    times = [m[f"target{j}.t_neutralised"] for j in range(3)]
    assert sum(np.isnan(times)) == 1 and all(0 < t <= m["t_tot"] for t in times if not np.isnan(t))
    arrays = r.arrays()
    assert arrays["tracked"].shape == r.t.shape and arrays["projectile_pos"].shape == (len(r.t), 3)
    selects = arrays["mission_event_kind"] == "select"
    scores = arrays["mission_event_scores"]
    assert np.isfinite(scores[selects]).any(axis=1).all() and np.isnan(scores[~selects]).all()


def test_a_run_stopped_at_its_duration_is_flagged_capped():
    table = copy.deepcopy(TABLE)
    table["duration"] = 5.0  # the first dwell takes longer
    scenario = scenario_from_table(table)
    r = run_scenario(scenario)
    m = run_metrics(scenario, r)
    assert r.termination == "duration" and m["duration_capped"] == 1.0 and m["mission_complete"] == 0.0


def test_a_run_without_a_mission_has_no_mission_log():
    table = copy.deepcopy(TABLE)
    del table["mission"]
    table["duration"] = 2.0
    r = run_scenario(scenario_from_table(table))
    assert "mission" not in r.extensions and "s_utot" not in run_metrics(scenario_from_table(table), r)


@pytest.mark.parametrize("change, message", [
    (lambda t: t.update(uav=[t["uav"], {**t["uav"], "name": "uav2"}]), r"^mission: needs exactly one UAV, got 2$"),
    (lambda t: t.update(events={"capture_radius": 2.0}), r"^events.capture_radius: leave it unset with a \[mission\]"),
    (lambda t: t.update(target=[]), r"^mission: needs at least one target$"),
    (lambda t: t["mission"].update(d_eng=-1.0), r"^mission.d_eng: must be > 0, got -1.0$"),
    (lambda t: t["mission"].update(rules=["laser"]), r"^mission.rules: must be distinct names"),
])
def test_mission_configuration_errors_name_the_key(change, message):
    table = copy.deepcopy(TABLE)
    change(table)
    with pytest.raises(ValueError, match=message):
        scenario_from_table(table)


def test_default_mission_params_round_trip_through_the_schema():
    scenario = scenario_from_table(TABLE)
    assert scenario.mission == MissionParams(facility=(40.0, 120.0, 0.0), rules=("dwell", "capture"))
