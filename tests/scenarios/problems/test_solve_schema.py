"""``chase solve P --example`` and ``--schema`` (issue #18), and ``docs/solve.md`` against what ``chase solve`` does.

The schema is checked by an independent validator (``jsonschema``, draft 2020-12) against every example and every
bad input the ``chase solve`` tests hold; the documented output fields against the keys the solves print.
"""
from __future__ import annotations

import io
import json
import re
import subprocess
import sys
from pathlib import Path

import jsonschema
import pytest

from chase.scenarios.cli.main import main
from chase.scenarios.problems.coop import coop_input
from chase.scenarios.problems.fields import markdown_table, text_table
from chase.scenarios.problems.inputs import parse_problem
from chase.scenarios.problems.nmpc import nmpc_problem
from chase.scenarios.problems.solve import answer, prepare, problem_names, spec
from chase.scenarios.problems.solve_doc import rewrite
from tests.scenarios.problems import test_solve_cli, test_solve_coop, test_solve_nmpc

DOCS = Path(__file__).parents[3] / "docs" / "solve.md"
PROBLEMS = problem_names()
CHASE = str(Path(sys.executable).with_name("chase"))


def _schema(problem: str, capsys) -> dict:
    assert main(["solve", problem, "--schema"]) == 0
    schema = json.loads(capsys.readouterr().out)
    jsonschema.Draft202012Validator.check_schema(schema)
    return schema


def _example(problem: str, capsys) -> dict:
    assert main(["solve", problem, "--example"]) == 0
    return json.loads(capsys.readouterr().out)


def _valid(schema: dict, doc) -> bool:
    return jsonschema.Draft202012Validator(schema).is_valid(doc)


@pytest.mark.parametrize("problem", PROBLEMS)
def test_the_example_piped_into_chase_solve_is_solved(problem):
    """The acceptance line, literally: ``chase solve P --example | chase solve P`` exits 0 with a successful answer."""
    proc = subprocess.run(f"'{CHASE}' solve {problem} --example | '{CHASE}' solve {problem}", shell=True,
                          capture_output=True, text=True, timeout=300, stdin=subprocess.DEVNULL)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    ans = json.loads(proc.stdout)
    assert ans["problem"] == problem and ans["success"] is True and ans["status"]
    # --input - reads the same pipe
    dash = subprocess.run([CHASE, "solve", problem, "--input", "-"], input=spec(problem).example_text(),
                          capture_output=True, text=True, timeout=300)
    assert dash.returncode == 0 and json.loads(dash.stdout)["u"] == pytest.approx(ans["u"], abs=1e-6)


def test_a_terminal_on_standard_input_is_refused(capsys, monkeypatch):
    class Terminal:
        def isatty(self) -> bool:
            return True

    monkeypatch.setattr("sys.stdin", Terminal())
    assert main(["solve", "nmpc"]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err == "chase: error: --input: required (FILE.json, or '-' or a pipe " \
                                                  "for standard input)\n"


def test_the_help_lists_every_problems_fields_as_a_table(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["solve", "--help"])
    assert stop.value.code == 0
    shown = capsys.readouterr().out
    for problem in PROBLEMS:
        table = text_table(spec(problem))
        assert table in shown and len(table.splitlines()) == len(spec(problem).fields) + 3  # title, header, null
        assert re.search(rf"^  {re.escape(spec(problem).fields[0].path)} +\[", table, re.M)


def test_an_empty_pipe_is_one_line_saying_so(capsys, monkeypatch):
    monkeypatch.setattr("sys.stdin", io.TextIOWrapper(io.BytesIO(b"")))
    assert main(["solve", "coop"]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err == "chase: error: standard input: empty; give a problem as JSON " \
                                                  "(chase solve PROBLEM --example prints one)\n"


def test_example_and_plot_together_are_refused(capsys):
    assert main(["solve", "minmax", "--example", "--plot", "x.png"]) == 2
    assert capsys.readouterr().err.startswith("chase: error: --plot:")


@pytest.mark.parametrize("problem", PROBLEMS)
def test_the_schema_accepts_the_example_and_the_tests_valid_inputs(problem, capsys):
    schema = _schema(problem, capsys)
    assert _valid(schema, _example(problem, capsys))
    valid = {"minmax": [test_solve_cli.MINMAX, {**test_solve_cli.MINMAX, "solver": "sampling"}],
             "evader": [test_solve_cli.EVADER], "altitude": [test_solve_cli.ALTITUDE],
             "nmpc": [test_solve_nmpc.DOC],
             "coop": [test_solve_coop.DOC, {**test_solve_coop.DOC, "teammates": [], "params": {}}]}
    for doc in valid[problem]:
        prepare(problem, json.loads(json.dumps(doc)))  # chase solve takes it ...
        assert _valid(schema, doc)  # ... and so does the schema


def _strict(text: str) -> object:
    """The document ``chase solve`` would read from ``text`` written as its tests write it (latin-1), or raise."""
    def refuse(name: str) -> float:
        raise ValueError(f"{name} is not JSON")

    return json.loads(text.encode("latin-1").decode("utf-8"), parse_constant=refuse)


# Every bad input of the chase solve tests: (problem, id, document or text).
BAD = [("minmax", b[0], b[1]) for b in test_solve_cli.BAD]
BAD += [("nmpc", f"nmpc-{i}", {**test_solve_nmpc.DOC, **change}) for i, (change, _) in enumerate(test_solve_nmpc.BAD)]
BAD += [("nmpc", "nmpc-cli-dt", {**test_solve_nmpc.DOC, "params": {"dt": -0.1}})]  # test_chase_solve_nmpc_bad_input
BAD += [("coop", f"coop-{i}", {**test_solve_coop.DOC, **change}) for i, (change, _) in enumerate(test_solve_coop.BAD)]
NOT_JSON = {"malformed", "NaN literal", "deep nesting", "not UTF-8"}
"""Texts that are no JSON document (or nest deeper than the parser recurses): no schema sees them."""
CROSS_FIELD = {"v_min > v_max", "nmpc-6", "coop-0", "coop-3"}
"""Bad only by a rule between two values (``docs/solve.md``, "What the schema cannot check"): v_min <= v_max,
u_min <= u_max entry by entry, w1 + w2 + w3 = 1, index below the team size."""


CROSS_FIELD_ERRORS = re.compile("|".join([
    r"v_min: must be <= v_max", r"u_min\[\d\]: must be <= u_max", r"w1 \+ w2 \+ w3 must equal 1",
    r"index: must be an integer in \[0, \d+\]", r"d_warn_target: must be > d_min_target",
    # the two other gaps docs/solve.md names: a huge JSON integer in an unbounded key, an integer key given as 2.0
    r"must be a finite number, got an integer of \d+ digits", r"must be an integer [<>]= -?\d+, got -?\d+\.0$"]))
"""The errors ``chase solve`` may give a document the schema accepts: the rules ``docs/solve.md`` lists."""


def document(text: str | bytes) -> object | None:
    """The JSON document ``chase solve`` reads from ``text``, or ``None`` where it is none (not UTF-8, not JSON,
    ``NaN``, too deep)."""
    try:
        return _strict(text.decode("latin-1") if isinstance(text, bytes) else text)
    except (ValueError, RecursionError):
        return None


def test_the_bad_input_lists_are_classified_as_documented():
    ids = {case_id for _, case_id, _ in BAD}
    assert NOT_JSON <= ids and CROSS_FIELD <= ids and len(ids) == len(BAD) == 18 + 14 + 7
    assert dict(test_solve_nmpc.BAD[6][0])["params"].keys() == {"u_min", "u_max"}
    assert test_solve_coop.BAD[0][0] == {"params": {"w1": 0.7}}
    assert test_solve_coop.BAD[3][0] == {"params": {"index": 3}}


@pytest.mark.parametrize("problem, case_id, doc", BAD, ids=[b[1] for b in BAD])
def test_the_schema_rejects_every_bad_input_but_the_cross_field_ones(problem, case_id, doc, capsys):
    schema = _schema(problem, capsys)
    if case_id in NOT_JSON:
        with pytest.raises((ValueError, RecursionError)):
            _strict(doc)
        return
    parsed = _strict(doc) if isinstance(doc, str) else json.loads(json.dumps(doc))
    with pytest.raises(ValueError):
        prepare(problem, parsed)  # chase solve refuses every one of them
    if case_id in CROSS_FIELD:
        assert _valid(schema, parsed), "the schema learnt a cross-field rule: move the case out of CROSS_FIELD"
        with pytest.raises(ValueError, match=CROSS_FIELD_ERRORS):
            prepare(problem, parsed)
    else:
        assert not _valid(schema, parsed)


@pytest.mark.parametrize("problem, key", [("nmpc", "params"), ("coop", "params"), ("coop", "teammates"),
                                          ("nmpc", "backend")])
def test_null_for_an_optional_object_or_a_key_without_null_is_refused_by_both(problem, key, capsys):
    doc = {**spec(problem).copy_example(), key: None}
    assert not _valid(_schema(problem, capsys), doc)
    with pytest.raises(ValueError, match=rf"^{key}: must"):
        prepare(problem, doc)


def _outside(f) -> list[float]:
    """Values just outside a number's or integer's range."""
    out = []
    if f.lo is not None:
        out.append(f.lo if f.open_lo else f.lo - (1 if f.kind == "integer" else 1e-9 * max(1.0, abs(f.lo))))
    if f.hi is not None:
        out.append(f.hi if f.open_hi else f.hi + (1 if f.kind == "integer" else 1e-9 * max(1.0, abs(f.hi))))
    return out


@pytest.mark.parametrize("problem", PROBLEMS)
def test_the_schema_and_chase_solve_refuse_the_same_range_edges(problem, capsys):
    """Every bounded key, set just outside its range in the example: both refuse, naming the key and the range."""
    schema, table = _schema(problem, capsys), spec(problem)
    checked = 0
    for f in table.fields:
        if f.kind not in ("number", "integer") or not f.parent:
            continue
        for value in _outside(f):
            doc = table.copy_example()
            doc.setdefault(f.parent, {})[f.key] = value
            assert not _valid(schema, doc), (f.path, value)
            with pytest.raises(ValueError, match=rf"^{re.escape(f.path)}: must be"):
                prepare(problem, doc)
            checked += 1
    assert checked >= 8


def _parsed(problem: str, doc: dict):
    """What the input becomes: the parameter dataclasses (comparable with ==)."""
    if problem == "nmpc":
        return nmpc_problem(doc)[3]
    if problem == "coop":
        inp, params = coop_input(doc)
        return inp.params, params
    inp = parse_problem(problem, doc)
    return inp.tracker, inp.evader, inp.altitude, inp.band


@pytest.mark.parametrize("problem", PROBLEMS)
def test_the_documented_defaults_are_the_ones_applied(problem):
    """The example with its optional keys left out equals the example with the table's defaults written in."""
    table = spec(problem)
    bare, filled = table.copy_example(), table.copy_example()
    for f in table.fields:
        if f.parent != "params" or f.required:
            continue
        bare.get("params", {}).pop(f.key, None)
        if f.default_in_words or f.default is None:
            filled.get("params", {}).pop(f.key, None)
        else:
            filled.setdefault("params", {})[f.key] = f.default
    if problem == "altitude":  # exactly one of z_d and h_d stays
        bare["params"]["h_d"] = filled["params"]["h_d"] = table.example["params"]["h_d"]
    assert len(filled.get("params", {})) > len(bare.get("params", {})) + 2  # defaults were written in
    assert _parsed(problem, bare) == _parsed(problem, filled)


# --- docs/solve.md ---------------------------------------------------------------------------------------------


def _section(problem: str) -> str:
    text = DOCS.read_text(encoding="utf-8")
    start = text.index(f"## `chase solve {problem}`")
    end = text.find("\n## ", start + 1)
    return text[start:end if end > 0 else None]


@pytest.mark.parametrize("problem", PROBLEMS)
def test_the_docs_show_the_example_and_the_field_table(problem, capsys):
    section = _section(problem)
    shown = re.search(r"```json\n(.*?)\n```", section, re.S)
    assert shown is not None and json.loads(shown.group(1)) == _example(problem, capsys)
    assert markdown_table(spec(problem)) in section


VARIANTS = {"minmax": ("opti", "sampling", "3D", "moving_frame"), "evader": ("opti", "sampling"),
            "altitude": ("opti", "sampling"), "nmpc": ("ipopt", "osqp", "gradient"), "coop": ("opti", "sampling")}


def _variant(problem: str, name: str) -> dict:
    """The example as the output table's "printed by" column names it."""
    doc = spec(problem).copy_example()
    if name in ("3D", "moving_frame"):
        doc["uav"] = {"pos": [0.0, 0.0, 500.0], "vel": [30.0, 0.0, 0.0]}
        doc["target"] = {"pos": [150.0, 120.0, 50.0], "vel": [-8.0, 10.0, 0.0]}
        if name == "moving_frame":
            doc["params"]["mode"] = "moving_frame"
    elif problem == "nmpc":
        doc["backend"] = name
    else:
        doc["solver"] = name
    return doc


def _output_rows(problem: str) -> dict[str, tuple[str, set[str]]]:
    """``field -> (unit, printed by)`` of the docs' output table."""
    section = _section(problem).split("### Output", 1)[1]
    rows = {}
    for line in section.splitlines():
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip().strip("|"))]
        if len(cells) == 4 and cells[0].startswith("`"):
            by = set(VARIANTS[problem]) if cells[2] == "all" else {v.strip() for v in cells[2].split(",")}
            rows[cells[0].strip("`")] = (cells[1], by)
    return rows


@pytest.mark.parametrize("problem", PROBLEMS)
def test_the_documented_output_fields_are_the_printed_ones_with_units(problem):
    rows = _output_rows(problem)
    assert rows and all(unit for unit, _ in rows.values())  # every field has a unit ('-': none)
    for name in VARIANTS[problem]:
        ans = answer(*(lambda h, s: (h, s()))(*prepare(problem, _variant(problem, name))))
        assert ans["success"] is True, (problem, name)
        documented = {k for k, (_, by) in rows.items() if name in by}
        assert set(ans) == documented, (problem, name)


def test_the_docs_are_what_the_generator_writes():
    text = DOCS.read_text(encoding="utf-8")
    assert rewrite(text) == text, "run: python -m chase.scenarios.problems.solve_doc docs/solve.md"


def test_every_problem_has_a_docs_section_and_the_readme_points_to_it():
    text = DOCS.read_text(encoding="utf-8")
    assert [m for m in re.findall(r"^## `chase solve (\w+)`", text, re.M)] == list(PROBLEMS)
    assert "docs/solve.md" in (DOCS.parents[1] / "README.md").read_text(encoding="utf-8")
