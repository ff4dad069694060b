"""Scenario files: schema, validation messages with key paths, overrides, and the TOML round trip."""
from __future__ import annotations

import math

import numpy as np
import pytest
import tomllib

from chase.models import FixedWingParams, GroundTargetParams
from chase.scenarios.config.overrides import parse_override
from chase.scenarios.config.scenario import load_scenario, scenario_from_table, scenario_names, scenario_table
from chase.scenarios.config.toml_writer import dumps

DEMO = "demo-pursuit"


def two_by_two() -> dict:
    """Two UAVs and two targets, as arrays of tables."""
    uav = {"pos": [0.0, 0.0, 100.0], "vel": [15.0, 0.0, 0.0], "controller": {"type": "pn"}}
    tgt = {"pos": [500.0, 0.0, 0.0], "vel": [5.0, 0.0, 0.0], "behaviour": {"type": "constant_velocity"}}
    return {"name": "duo", "description": "two on two", "duration": 5.0, "dt_ctrl": 0.5, "dt_sim": 0.1,
            "uav": [uav, {**uav, "pos": [0.0, 100.0, 100.0]}],
            "target": [tgt, {**tgt, "model": "agile", "pos": [500.0, 100.0, 30.0], "vel": [0.0, 2.0, 0.0]}]}


def test_demo_loads_into_typed_frozen_dataclasses():
    s = load_scenario(DEMO)
    assert s.name == DEMO and s.duration == 90.0 and s.dt_sim == 0.02
    (uav,) = s.uav
    assert isinstance(uav.params, FixedWingParams) and uav.params.uz == (-3.0, 3.0)
    assert uav.controller.type == "pn" and uav.controller.params.gain == 4.0
    assert isinstance(s.target[0].params, GroundTargetParams)
    with pytest.raises(AttributeError):
        s.duration = 1.0


def test_list_names_every_bundled_file():
    names = dict(scenario_names())
    assert DEMO in names and "PN pursuer" in names[DEMO]


@pytest.mark.parametrize("table", ["demo", "duo"])
def test_resolved_table_round_trips_through_toml(table):
    s = load_scenario(DEMO) if table == "demo" else scenario_from_table(two_by_two())
    text = dumps(scenario_table(s), header="resolved")
    again = scenario_from_table(tomllib.loads(text))
    assert again == s


def test_arrays_of_tables_give_several_agents_and_indexed_paths():
    s = scenario_from_table(two_by_two())
    assert [a.name for a in s.uav] == ["uav0", "uav1"] and [t.name for t in s.target] == ["target0", "target1"]
    assert s.target[1].model == "agile"
    with pytest.raises(ValueError, match=r"^uav\[1\]\.r_min: must be > 0, got -3"):
        scenario_from_table(two_by_two(), ["uav[1].r_min=-3"])


def test_set_without_index_changes_every_entry():
    s = scenario_from_table(two_by_two(), ["uav.r_min=90", "target[1].v_max=5"])
    assert [a.params.r_min for a in s.uav] == [90.0, 90.0]
    assert s.target[1].params.v_max == 5.0


@pytest.mark.parametrize("override, message", [
    ("uav.r_min=-3", r"^uav\.r_min: must be > 0, got -3"),
    ("uav.v_min=30", r"^uav\.v_min: must be <= v_max \(20\), got 30"),
    ("uav.r_min='abc'", r"^uav\.r_min: must be a number, got str 'abc'"),
    ("uav.r_min=true", r"^uav\.r_min: must be a number, got bool True"),
    ("uav.dim=3.0", r"^uav\.dim: must be an integer"),
    ("uav.pos=[1, 2]", r"^uav\.pos: must be an array of 3 entries, got 2"),
    ("uav.pos=[nan, 0, 0]", r"^uav\.pos\[0\]|uav\.pos: .*finite|outside the arena"),
    ("uav.wings=2", r"^uav\.wings: unknown key \(allowed: .*r_min"),
    ("sensing.noise=2", r"^sensing\.noise: unknown key"),
    ("uav.controller.gain=-1", r"^uav\.controller\.gain: must be in \(0, 10\]"),
    ("uav.controller.type=warp", r"^uav\.controller\.type: unknown controller 'warp' \(known: .*pn"),
    ("uav.model=glider", r"^uav\.model: unknown model 'glider'"),
    ("target.behaviour.speed=3", r"^target\.behaviour\.speed: unknown key"),
    ("dt_sim=0", r"^dt_sim: must be > 0, got 0"),
    ("dt_sim=-0.1", r"^dt_sim: must be > 0"),
    ("dt_sim=0.03", r"^dt_ctrl: must be an integer multiple of dt_sim"),
    ("dt_sim=0.2", r"^dt_ctrl: must be an integer multiple of dt_sim"),
    ("duration=0.05", r"^duration: must be >= dt_ctrl"),
    ("seed=-1", r"^seed: must be >= 0"),
    ("seed=1.5", r"^seed: must be an integer"),
    ("uav.pos=[9000, 0, 100]", r"^uav\.pos: \[9000\.0, 0\.0, 100\.0\] lies outside the arena"),
    ("target.vel=[1, 0, 2]", r"^target\.vel: a ground target on flat ground needs vz = 0"),
    ("target.name='uav'", r"^name: agent names must be unique, 'uav' is repeated"),
    ("arena.hi=[-5000, 0, 0]", r"^arena\.hi: must exceed lo on every axis"),
    ("events.stop_on=['boredom']", r"^events\.stop_on: unknown condition 'boredom'"),
    ("uav.driver.reference=sampling", r"^uav\.driver\.reference: unknown controller 'sampling'"),
    ("uav.driver.cpu_time_cap=0", r"^uav\.driver\.cpu_time_cap: must be > 0"),
    ("metrics.track_range=[100, 0]", r"^metrics\.track_range: must satisfy lo <= hi"),
    ("uav.ux=[1, 2]", r"^uav\.ux: must contain 0"),
    ("uav[3].r_min=5", r"^uav\[3\]: index out of range \(uav is a single table\)"),
    ("name[0]=5", r"^name: is not an array"),
    ("uav.pos.x=1", r"^uav\.pos: is a value, not a table"),
    ("uav.pos[5]=1", r"^uav\.pos\[5\]: index out of range \(3 entries\)"),
    ("target[0].nothing[0]=1", r"^target\.nothing: not in the scenario"),
    ("uav.controller=3", r"^uav\.controller: must be a table"),
])
def test_bad_values_name_their_key_path(override, message):
    with pytest.raises(ValueError, match=message) as info:
        load_scenario(DEMO, [override])
    assert "\n" not in str(info.value)


def test_missing_required_keys_are_named():
    table = two_by_two()
    del table["uav"][0]["controller"]
    with pytest.raises(ValueError, match=r"^uav\[0\]\.controller: required key missing"):
        scenario_from_table(table)
    table = two_by_two()
    del table["dt_ctrl"]
    with pytest.raises(ValueError, match=r"^dt_ctrl: required key missing"):
        scenario_from_table(table)


def test_optional_limits_are_cleared_with_none_and_set_with_numbers():
    s = load_scenario(DEMO, ["uav.r_min=none", "uav.sigma_max=0.06"])
    assert s.uav[0].params.r_min is None and s.uav[0].params.sigma_max == 0.06
    again = scenario_from_table(tomllib.loads(dumps(scenario_table(s))))
    assert again.uav[0].params.r_min is None


def test_set_creates_missing_tables_and_indexes_arrays():
    s = load_scenario(DEMO, ["sensing.position_noise=2.5", "uav.pos[2]=150", "uav[0].v_max=25"])
    assert s.sensing.position_noise == 2.5
    assert s.uav[0].pos == (0.0, 0.0, 150.0) and s.uav[0].params.v_max == 25.0


def test_nested_dataclasses_terrain():
    s = load_scenario(DEMO, ["target.terrain={base = 5.0, hills = [{centre = [0, 0], height = 30, width = 200}]}"])
    terrain = s.target[0].params.terrain
    assert terrain.base == 5.0 and terrain.hills[0].height == 30.0
    with pytest.raises(ValueError, match=r"^target\.terrain\.hills\[0\]\.width: must be > 0, got -1"):
        load_scenario(DEMO, ["target.terrain={hills = [{centre = [0, 0], height = 30, width = -1}]}"])


def test_seed_and_quick():
    s = load_scenario(DEMO, seed=7, quick=True)
    assert s.seed == 7 and s.duration == s.quick_duration == 20.0
    assert load_scenario(DEMO, ["quick_duration=200"], quick=True).duration == 90.0


@pytest.mark.parametrize("text, value", [
    ("a=3", 3), ("a=-3.5", -3.5), ("a=[1, 2.5]", [1, 2.5]), ("a='x y'", "x y"), ('a="q"', "q"),
    ("a=pn", "pn"), ("a=none", "none"), ("a=true", True), ("a=inf", math.inf), ("a={b = 1}", {"b": 1}),
    ("a.b[2].c=1", 1),
])
def test_set_values_are_toml_literals(text, value):
    _, _, parsed = parse_override(text)
    assert parsed == value


@pytest.mark.parametrize("text, message", [
    ("a=__import__('os').system('true')", "not a TOML value"),
    ("a=[1, 2", "not a TOML value"),
    ("a=1\nb=2", "on one line"),
    ("a", "expected dotted.key=value"),
    ("=3", "expected dotted.key=value"),
    ("a..b=3", "not a key path"),
    ("a[x]=3", "not a key path"),
])
def test_set_rejects_anything_but_literals(text, message):
    with pytest.raises(ValueError, match=message):
        parse_override(text)


def test_unknown_scenario_name_and_missing_file():
    with pytest.raises(ValueError, match="unknown scenario 'nope'"):
        load_scenario("nope")
    with pytest.raises(OSError):
        load_scenario("/nonexistent/x.toml")


def test_invalid_toml_is_a_value_error(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("name = \n")
    with pytest.raises(ValueError, match="not valid TOML"):
        load_scenario(bad)


def test_toml_writer_round_trips_awkward_values():
    table = {"s": 'quote " back \\ tab \t newline \n ünï', "f": [1e-5, 1e300, -0.0, math.inf], "i": -7,
             "b": False, "e": [], "t": {"x": 1, "deep": {"y": [1, 2]}}, "rows": [{"a": 1}, {"a": 2, "n": {"z": 0}}],
             "odd key": 1}
    again = tomllib.loads(dumps(table))
    assert again == table
    assert math.isnan(tomllib.loads(dumps({"n": math.nan}))["n"])
    with pytest.raises(TypeError):
        dumps({"x": np.float64(1.0).tobytes()})


@pytest.mark.parametrize("text", ["a\x7fb", "q\"\\\n\t", "\U0001f600\U000e0001", "\u2028x", ""])
def test_a_written_string_reads_back_as_it_was(text):
    """toml_writer escapes what TOML's basic strings forbid (DEL, control and non-printable characters)."""
    assert tomllib.loads(dumps({"s": text, f"k{text}": 1})) == {"s": text, f"k{text}": 1}
