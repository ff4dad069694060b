"""Chapter 5 in closed loop: the rigid-body quadrotor target, wind, the safety and adaptive layers, the metrics.

Physics is checked on the logs: the quadrotor's flown path against its
minimum-snap reference, the wind's drift against the exact zero-order hold of
the UAV's own double integrator, the layers' counters against the driver's
solves, the thesis' indices against :mod:`chase.scenarios.analysis.ch5.indices` on the
logged tracks. Fast tests fly the full 60 s paths behind a cheap pursuer or
the ``--quick`` forms; every ch5 scenario in full, as the files give it, is slow.
"""
from __future__ import annotations

import copy
import json

import numpy as np
import pytest
import tomllib

from chase.models.params import GustParams
from chase.scenarios.analysis.ch5.indices import thesis_energy, thesis_score
from chase.scenarios.analysis.extensions import extra_metrics, run_metrics
from chase.scenarios.cli.main import main
from chase.scenarios.config.build import run_scenario
from chase.scenarios.config.scenario import load_scenario, resolve_path, scenario_from_table, scenario_table
from chase.scenarios.sim.params import QuadrotorTargetParams
from chase.scenarios.sim.quadrotor_plant import QuadrotorAgent, QuadrotorTarget
from chase.scenarios.sim.wind import WindField

CH5 = ("ch5-helix", "ch5-diamond", "ch5-climb", "ch5-zmanoeuvre", "ch5-evasive", "ch5-adaptive")
G = 9.81


def _table(name: str) -> dict:
    with resolve_path(name).open("rb") as fh:
        return tomllib.load(fh)


def _metrics(scenario, result) -> dict:
    return run_metrics(scenario, result)


# ------------------------------------------------------------------ the quadrotor plant
def _agent(**kw) -> QuadrotorAgent:
    return QuadrotorAgent("q", QuadrotorTarget(QuadrotorTargetParams(**kw)), [1.0, 2.0, 3.0], [0.0, 0.0, 0.0])


def test_quadrotor_plant_hovers_and_realises_a_held_acceleration():
    hover = _agent()
    for _ in range(20):
        assert np.allclose(hover.step(np.zeros(3), 0.1), 0.0, atol=1e-9)
    assert np.allclose(hover.position, [1.0, 2.0, 3.0], atol=1e-9) and np.allclose(hover.velocity, 0.0, atol=1e-9)
    agent = _agent()
    ax, ay, az = command = np.array([1.5, -1.0, 0.3])
    achieved = np.array([agent.step(command, 0.1) for _ in range(40)])
    # After the attitude loop's transient (omega_n 20 rad/s) the vehicle holds pitch ax/g and roll -ay/g
    # (5.16, yaw 0) with the tilt-compensated thrust m (g + az) / (cos roll cos pitch); its acceleration is
    # then that thrust along R e_z (5.3, 5.5), a few per cent above the linearised command.
    pitch, roll = ax / G, -ay / G
    flown = (G + az) * np.array([np.tan(pitch) / np.cos(roll), -np.tan(roll), 0.0]) + np.array([0.0, 0.0, az])
    assert np.allclose(achieved[10:], flown, atol=1e-3)
    assert np.allclose(flown, command, rtol=0.05)
    assert np.allclose(agent.velocity, achieved.sum(axis=0) * 0.1, atol=1e-9)


def test_quadrotor_plant_substeps_at_the_inner_rate():
    """One engine step of 0.1 s is ten cascade + RK4 steps of 0.01 s: the same as stepping them one by one."""
    coarse, fine = _agent(), _agent()
    command = np.array([2.0, 1.0, -0.1])
    coarse.step(command, 0.1)
    for _ in range(10):
        fine.step(command, 0.01)
    assert np.allclose(coarse.state, fine.state, atol=1e-12)
    odd = _agent(inner_dt=0.004)
    odd.step(command, 0.01)  # ceil(0.01 / 0.004) = 3 steps of 1/300 s
    thirds = _agent(inner_dt=0.004)
    for _ in range(3):
        thirds.step(command, 0.01 / 3)
    assert np.allclose(odd.state, thirds.state, atol=1e-12)


def test_quadrotor_plant_boxes_the_command_per_axis():
    boxed = _agent(a_min=(-2.0, -2.0, -0.2), a_max=(5.0, 2.0, 0.4))
    reference = _agent()
    for _ in range(30):
        boxed.step(np.array([8.0, -8.0, 3.0]), 0.1)
        reference.step(np.array([5.0, -2.0, 0.4]), 0.1)
    assert np.allclose(boxed.state, reference.state, atol=1e-12)


@pytest.mark.parametrize("kw, match", [
    ({"inner_dt": 0.02}, "inner_dt"),
    ({"a_min": (-1.0, -1.0, -1.0)}, "a_min"),
    ({"a_min": (1.0, -1.0, -1.0), "a_max": (2.0, 1.0, 1.0)}, r"a\[x\]"),
    ({"f_max": 0.3}, "f_max"),
    ({"tilt_max": 2.0}, "tilt_max"),
])
def test_quadrotor_target_params_reject_bad_values(kw, match):
    with pytest.raises(ValueError, match=match):
        QuadrotorTargetParams(**kw)


# ------------------------------------------------------------------ paths flown inside the engine
@pytest.mark.parametrize("name", ["ch5-helix", "ch5-diamond"])
def test_quadrotor_flies_the_predefined_path_inside_the_engine(name):
    """The files' quadrotor and path for the full 60 s; the pursuer is PN, cheap, and the path ignores it."""
    table = _table(name)
    table["uav"]["controller"] = {"type": "pn"}
    table["uav"].pop("safety")
    scenario = scenario_from_table(table)
    assert scenario.target[0].model == "quadrotor"
    result = run_scenario(scenario)
    m = extra_metrics(scenario, result)
    assert m["target0.path_rms_error"] < 0.2
    assert m["target0.path_max_error"] < 0.5
    assert np.max(np.linalg.norm(result.target_vel[:, 0], axis=1)) < 7.0  # the target's v_gmax (5.8)


# ------------------------------------------------------------------ wind
def _windy_pn(**gust) -> tuple:
    table = _table("ch5-evasive")
    table["uav"]["controller"] = {"type": "pn"}
    table["uav"].pop("safety")
    table["target"]["model"] = "agile"
    for key in ("a_min", "a_max"):
        table["target"].pop(key)
    table["wind"] = gust
    table["duration"] = 20.0
    scenario = scenario_from_table(table)
    return scenario, run_scenario(scenario)


def test_wind_drifts_the_uav_by_w_dt_on_top_of_its_own_motion():
    scenario, result = _windy_pn(velocity=[4.0, -2.0, 0.5], t_start=5.0, duration=5.0, ramp_time=1.0)
    dt = scenario.dt_sim
    p, v, u, w = result.uav_pos[:, 0], result.uav_vel[:, 0], result.uav_acc[:, 0], result.extensions["wind"].velocity
    own = v[:-1] * dt + 0.5 * u[:-1] * dt**2  # exact ZOH of the held acceleration
    assert np.allclose(p[1:] - p[:-1] - own, w[:-1] * dt, atol=1e-9)
    assert np.allclose(v[1:] - v[:-1], u[:-1] * dt, atol=1e-9)  # the air-relative velocity never sees it
    drift = w[:-1].sum(axis=0) * dt
    assert np.allclose(drift, np.array([4.0, -2.0, 0.5]) * (5.0 - 1.0), atol=1e-9)  # the ramps count half
    assert np.all(w[:-1][(result.t[:-1] < 5.0) | (result.t[:-1] >= 10.0)] == 0.0)
    assert np.all(np.isnan(w[-1]))


def test_wind_turbulence_is_seeded_and_stationary():
    params = GustParams(velocity=(0.0, 0.0, 0.0), noise_std=0.8, correlation_time=2.0)
    a = WindField(params, 0.1, 20000, np.random.default_rng(3)).samples
    b = WindField(params, 0.1, 20000, np.random.default_rng(3)).samples
    assert np.array_equal(a, b)
    assert np.allclose(a.std(axis=0), 0.8, rtol=0.1)
    lag = int(2.0 / 0.1)
    corr = np.mean([np.corrcoef(a[:-lag, i], a[lag:, i])[0, 1] for i in range(3)])
    assert abs(corr - np.exp(-1.0)) < 0.1


# ------------------------------------------------------------------ scenario files
def test_ch5_files_load_round_trip_and_say_what_they_are():
    for name in CH5:
        scenario = load_scenario(name)
        assert scenario.name == name and scenario.duration == 60.0 and scenario.dt_sim == 0.1
        uav = scenario.uav[0]
        assert (uav.params.v_min, uav.params.v_max, uav.params.r_min) == (5.0, 10.0, 10.0)
        assert (uav.params.ux, uav.params.uy, uav.params.uz) == ((-5.0, 5.0), (-2.0, 5.0), (-0.2, 0.5))
        assert uav.safety is not None and scenario.target[0].model == "quadrotor"
        assert scenario.target[0].params.a_min == (-2.0, -2.0, -0.2)
        assert scenario.metrics.track_range == (0.0, 50.0)
        again = scenario_from_table(scenario_table(scenario))
        assert again == scenario


def test_layers_and_wind_survive_the_resolved_table():
    table = _table("ch5-adaptive")
    table["uav"]["adaptive"] = {"type": "pd", "v_stall": 5.0, "v_max_limit": 10.0}
    table["wind"] = {"velocity": [5.0, 0.0, 0.0], "t_start": 10.0}
    scenario = scenario_from_table(table)
    assert scenario.uav[0].adaptive.type == "pd" and scenario.uav[0].adaptive.params.v_stall == 5.0
    assert scenario.wind == GustParams(velocity=(5.0, 0.0, 0.0), t_start=10.0)
    assert scenario_from_table(scenario_table(scenario)) == scenario


@pytest.mark.parametrize("edit, match", [
    (lambda t: t["uav"].update(adaptive={"type": "fuzzy"}), r"uav\.adaptive\.type: unknown adaptive 'fuzzy'"),
    (lambda t: t["uav"].update(adaptive={"type": "pd", "k_p": -1.0}), r"uav\.adaptive\.k_p"),
    (lambda t: (t["uav"].update(controller={"type": "pn"}), t["uav"].update(adaptive={"type": "pd"})),
     r"uav\.adaptive: needs a controller that takes bounds \(minmax\), got 'pn'"),
    (lambda t: t["uav"].update(safety={"d_safe": 0.0}), r"uav\.safety\.d_safe"),
    (lambda t: t.update(wind={"duration": 4.0, "ramp_time": 3.0}), r"wind\.ramp_time"),
    (lambda t: t["target"].update(inner_dt=0.05), r"target\.inner_dt"),
    (lambda t: t["campaign"].update(runs=0), r"campaign\.runs"),
    (lambda t: t["campaign"]["randomise"].update({"uav.pos": {"low": [1.0]}}), r"campaign\.randomise\.uav\.pos"),
])
def test_ch5_file_mistakes_name_the_key(edit, match):
    table = copy.deepcopy(_table("ch5-evasive"))
    edit(table)
    with pytest.raises(ValueError, match=match):
        scenario_from_table(table)


def test_chase_run_rejects_a_broken_campaign_table(tmp_path, capsys):
    text = resolve_path("ch5-evasive").read_text().replace("runs = 100", "runs = -3")
    path = tmp_path / "broken.toml"
    path.write_text(text)
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out)]) == 2
    assert "campaign.runs: must be an integer >= 1, got -3" in capsys.readouterr().err
    assert not out.exists()


# ------------------------------------------------------------------ a quick ch5-evasive run end to end
@pytest.fixture(scope="module")
def evasive_quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("ch5") / "evasive"
    assert main(["run", "ch5-evasive", "--quick", "--out", str(out), "--set", "uav.safety.d_safe=18.0",
                 "--set", "wind.velocity=[3.0, 0.0, 0.0]", "--set", "wind.t_start=5.0",
                 "--set", "duration=20.0"]) == 0  # the first 20 s: the quick form runs 55 s for the claims
    return out, json.loads((out / "metrics.json").read_text()), np.load(out / "log.npz")


def test_quick_evasive_run_writes_the_chapter_5_outputs(evasive_quick):
    out, m, log = evasive_quick
    assert (out / "ch5_tracking.png").stat().st_size > 0
    assert log["wind"].shape == log["uav_pos"][:, 0].shape and np.isfinite(log["wind"][:-1]).all()
    d = np.linalg.norm(log["uav_pos"][:, 0] - log["target_pos"][:, 0], axis=1)
    assert m["time_out_of_range"] == pytest.approx(np.count_nonzero(d[:-1] > 50.0) * 0.1)
    assert m["time_out_of_range"] + m["time_in_range"] == pytest.approx(m["duration"])


def test_quick_evasive_metrics_are_the_thesis_indices_of_the_log(evasive_quick):
    _, m, log = evasive_quick
    x_a, v_a, x_q = log["uav_pos"][:, 0], log["uav_vel"][:, 0], log["target_pos"][:, 0]
    energy = thesis_energy(x_a, v_a, x_q, v_max=10.0, u_max=5.0)
    assert m["thesis_energy"] == pytest.approx(energy.total) and m["thesis_energy_mean"] == pytest.approx(energy.mean)
    assert m["thesis_score"] == pytest.approx(thesis_score(x_a, v_a, x_q, v_max=10.0))
    assert 0.0 <= m["thesis_score"] <= 1.0
    speed = np.linalg.norm(v_a, axis=1)
    assert m["wind_score"] == pytest.approx(np.mean(np.linalg.norm(x_q - x_a, axis=1) / speed))
    gust = (log["t"] >= 5.0) & (log["t"] <= 20.0)
    assert m["wind_score_gust"] == pytest.approx(np.mean((np.linalg.norm(x_q - x_a, axis=1) / speed)[gust]))


def test_quick_evasive_safety_layer_acts_and_is_counted(evasive_quick):
    """With d_safe at 18 m (inside the 20 m desired height) the layer must act; every solve is counted once."""
    _, m, log = evasive_quick
    assert m["safety_activations"] > 0 and m["adaptive_updates"] == 0
    assert m["safety_activations"] <= m["solver_solves"]
    assert m["min_sep_uav_target"] >= 18.0 - 0.5


def test_adaptive_and_safety_counters_partition_the_solves():
    """Every control update is either a safety override or an adapted tracker solve (the target never leaves)."""
    scenario = load_scenario("ch5-adaptive", quick=True,
                             overrides=["uav.adaptive.type=pd", "uav.adaptive.v_stall=5.0",
                                        "uav.adaptive.v_max_limit=10.0", "uav.safety.d_safe=19.0",
                                        "duration=8.0"])
    result = run_scenario(scenario)
    m = _metrics(scenario, result)
    assert m["adaptive_updates"] > 0 and m["safety_activations"] > 0
    assert m["adaptive_updates"] + m["safety_activations"] == m["solver_solves"] == 80


# ------------------------------------------------------------------ every ch5 scenario as given (slow)
@pytest.mark.slow
@pytest.mark.parametrize("name", CH5)
def test_every_ch5_run_keeps_the_target_within_the_tracking_distance(name):
    scenario = load_scenario(name)
    result = run_scenario(scenario)
    m = _metrics(scenario, result)
    # ch5-zmanoeuvre's Z lasts 68.6 s, and its last leg takes the target out of range from 53.0 s of the 60 s run
    # (5.4 s out of range, 54.5 m at most): its claim of 5.8.2 scenario 2 says "not reproduced" with that reason.
    z = name == "ch5-zmanoeuvre"
    assert m["time_out_of_range"] <= (6.0 if z else 0.0) and m["dist_max"] <= (60.0 if z else 50.0)
    assert m["min_sep_uav_target"] >= scenario.uav[0].safety.d_safe - 0.5
    if name in ("ch5-helix", "ch5-diamond"):
        assert m["target0.path_rms_error"] < 0.2
