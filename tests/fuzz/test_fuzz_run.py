"""Property-based fuzz of ``chase run``: ``--set`` overrides and whole scenario tables, hostile more often than not.

Each case runs a bundled scenario (or a mutation of one written to a file) in-process for one control step
(``--set duration=<dt_ctrl>``), so a valid case costs about 0.1-1 s, and checks the contract of
:func:`tests.fuzz.harness.call`. The default forms run without the PNGs (``no_plots``); the slow forms, ten times
the cases, with them.
"""
from __future__ import annotations

import functools
from typing import Any

import pytest
import tomllib
from hypothesis import given
from hypothesis import strategies as st

from chase.scenarios.config.scenario import data_dir, load_scenario, scenario_names, scenario_table
from chase.scenarios.config.schema_doc import key_tables
from tests.fuzz.harness import (
    BIG,
    FACTORS,
    HOSTILE_TOML,
    call,
    deep,
    hostile_values,
    mutate,
    mutation,
    paths,
    profile,
    sandbox,
    scale,
    toml_document,
    toml_literal,
)

NAMES = [name for name, _ in scenario_names()]
SKIP = {"duration", "max_steps"}
"""Set by the case itself (one control step), and the work limit (raising it is the user's explicit choice)."""
ODD_KEYS = ["uav[99].pos", "uav[-1].pos", f"uav[{BIG}].pos", "target[1].vel", "a.b.c.d.e", "uav..pos", ".pos",
            "uav.pos.x", "uav.pos[0]", "arena.lo[5]", "campaign.runs", "campaign.variants.x", "uav.controller.type",
            "target.behaviour.type", "uav.model", "target.model", "uav", "target", "arena", "team", "mission",
            "wind", "uav.adaptive", "uav.adaptive.type", "uav.controller.altitude", "uav[0]", "events.stop_on[0]",
            "'quoted key'", "uav.'pos'", "x" * 300, "uav.controller.backend", "uav.driver.reference", "name"]


def _flatten(table: dict[str, Any], path: str = "") -> dict[str, Any]:
    """Every key path of a resolved scenario table -> its value; an agent list gives ``uav.K`` and ``uav[i].K``."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        here = f"{path}.{key}" if path else key
        if isinstance(value, dict):
            out[here] = value
            out.update(_flatten(value, here))
        elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            out[here] = value
            for i, entry in enumerate(value):
                out.update(_flatten(entry, f"{here}[{i}]"))
                if path == "":  # an agent array: `uav.KEY` sets the key in every entry
                    out.update(_flatten(entry, here))
        else:
            out[here] = value
    return out


@functools.cache
def scenario_keys(name: str) -> tuple[tuple[str, Any], ...]:
    return tuple((k, v) for k, v in _flatten(scenario_table(load_scenario(name))).items() if k not in SKIP)


@functools.cache
def schema_keys() -> tuple[str, ...]:
    """Every key the schema knows, whichever component it belongs to (mostly unknown to a given scenario)."""
    keys = set()
    for table in key_tables():
        head = "" if table.heading == "top level" else table.heading.split()[0].strip("[]")
        keys.update(f"{head}.{row[0]}" if head else row[0] for row in table.rows)
    return tuple(sorted(keys - SKIP))


def dt_ctrl(name: str) -> float:
    return load_scenario(name).dt_ctrl


@st.composite
def override(draw, name: str) -> str:
    """One ``KEY=VALUE``: a key of the scenario (with a neighbour of its value), of the schema, or an odd path."""
    where = draw(st.sampled_from(["scenario"] * 6 + ["schema"] * 2 + ["odd"]))
    current = None
    if where == "scenario":
        key, current = draw(st.sampled_from(scenario_keys(name)))
    elif where == "schema":
        key = draw(st.sampled_from(schema_keys()))
    else:
        key = draw(st.sampled_from(ODD_KEYS))
    choices = [st.sampled_from(HOSTILE_TOML), hostile_values().map(toml_literal)]
    if current is not None:  # a neighbour of the valid value, near (often still valid) or far
        near = st.sampled_from([1.0, 0.9, 1.1, *FACTORS]).map(lambda f: toml_literal(scale(current, f)))
        choices += [near, near, near]
        choices.append(st.sampled_from([1, 2, 200, 3000]).flatmap(
            lambda d: st.booleans().map(lambda t: toml_literal(deep(current, d, t)))))
    value = draw(st.one_of(*choices))
    return f"{key}={value}"


@st.composite
def run_argv(draw) -> list[str]:
    name = draw(st.sampled_from(NAMES))
    argv = ["run", name]
    for item in draw(st.lists(override(name), min_size=1, max_size=2)):
        argv += ["--set", item]
    if draw(st.integers(0, 9)) == 0:
        argv += ["--seed", draw(st.sampled_from(["-1", "0", "9223372036854775808", BIG, "1e3", "x"]))]
    if draw(st.booleans()):
        argv.append("--quick")
    return [*argv, "--set", f"duration={dt_ctrl(name)}"]


DEFAULT, SLOW = profile(150)


def _check_overrides(argv: list[str], tmp_path, capfd) -> None:
    with sandbox(tmp_path) as folder:
        out = folder / "out"
        call("run --set", [*argv, "--out", str(out)], folder, capfd, out=out)


@DEFAULT
@given(argv=run_argv())
def test_set_overrides_exit_0_or_2_with_one_line(argv, tmp_path, capfd, no_plots):
    _check_overrides(argv, tmp_path, capfd)


@pytest.mark.slow
@SLOW
@given(argv=run_argv())
def test_set_overrides_exit_0_or_2_with_one_line_long(argv, tmp_path, capfd):
    _check_overrides(argv, tmp_path, capfd)


# --- whole scenario tables --------------------------------------------------------------------------------------

@functools.cache
def bundled_table(name: str) -> dict[str, Any]:
    return tomllib.loads((data_dir() / f"{name}.toml").read_text())


@st.composite
def scenario_document(draw) -> tuple[str, bytes]:
    """A bundled scenario's file, its parsed table mutated 1-4 times, or its text cut or spliced."""
    name = draw(st.sampled_from(NAMES))
    table = tomllib.loads(toml_document(bundled_table(name)))  # a deep copy
    for kind, path, arg in draw(st.lists(mutation(paths(table)), min_size=1, max_size=4)):
        mutate(table, kind, path, arg)
    text = toml_document(table).encode()
    edit = draw(st.sampled_from(["none"] * 8 + ["cut", "splice"]))
    if edit != "none":
        at = draw(st.integers(0, len(text)))
        text = text[:at] if edit == "cut" else text[:at] + draw(st.binary(min_size=1, max_size=8)) + text[at:]
    return name, text


def _check_table(doc: tuple[str, bytes], tmp_path, capfd) -> None:
    name, text = doc
    with sandbox(tmp_path) as folder:
        (folder / "s.toml").write_bytes(text)
        out = folder / "out"
        call("run FILE.toml", ["run", "s.toml", "--out", str(out), "--set", f"duration={dt_ctrl(name)}"], folder,
             capfd, out=out, inputs=("s.toml",))


DEFAULT_T, SLOW_T = profile(100)


@DEFAULT_T
@given(doc=scenario_document())
def test_mutated_scenario_files_exit_0_or_2_with_one_line(doc, tmp_path, capfd, no_plots):
    _check_table(doc, tmp_path, capfd)


@pytest.mark.slow
@SLOW_T
@given(doc=scenario_document())
def test_mutated_scenario_files_exit_0_or_2_with_one_line_long(doc, tmp_path, capfd):
    _check_table(doc, tmp_path, capfd)
