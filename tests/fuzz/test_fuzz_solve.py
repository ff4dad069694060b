"""Property-based fuzz of ``chase solve``: mutations of a valid input of each problem, hostile more often than not.

The inputs start from the problems' own test inputs (minmax in 2D and 3D, evader, altitude, nmpc, coop), get 1-3
edits (a key dropped, a value replaced by a hostile one, numbers scaled, a value nested deeply, an unknown key, a
state made an array) and, now and then, their text cut or spliced with random bytes. A case is checked by
:func:`tests.fuzz.harness.call`; ``--plot`` (one case in ten) is its only output. Each case that is a JSON document
is also run through ``chase solve P --schema`` (``jsonschema``): an input chase solves, the schema accepts, and one
the schema accepts but chase refuses must fail by a rule ``docs/solve.md`` says a schema cannot state.
"""
from __future__ import annotations

import json

import jsonschema
import pytest
from hypothesis import given
from hypothesis import strategies as st

from chase.scenarios.problems.fields import json_schema
from chase.scenarios.problems.inputs import MAX_INPUT_BYTES
from chase.scenarios.problems.solve import spec
from tests.fuzz.harness import call, hostile_values, json_text, mutate, mutation, paths, profile, sandbox
from tests.scenarios.problems.test_solve_cli import ALTITUDE, EVADER, MINMAX
from tests.scenarios.problems.test_solve_coop import DOC as COOP
from tests.scenarios.problems.test_solve_nmpc import DOC as NMPC
from tests.scenarios.problems.test_solve_schema import CROSS_FIELD_ERRORS, document

MINMAX_3D = {"uav": {"pos": [0.0, 0.0, 500.0], "vel": [15.0, 2.0, 0.0]},
             "target": {"pos": [150.0, 80.0, 50.0], "vel": [8.0, -4.0, 0.0]},
             "params": {"v_min": 10.0, "v_max": 20.0, "ux": [-5.0, 6.0], "uy": [-5.0, 5.0], "uz": [-0.5, 0.5],
                        "v_gmax": 12.5}}
INPUTS = [("minmax", MINMAX), ("minmax", MINMAX_3D), ("minmax", {**MINMAX, "solver": "sampling"}),
          ("evader", EVADER), ("altitude", ALTITUDE), ("nmpc", NMPC), ("coop", COOP)]
JSON_VALUES = st.one_of(hostile_values(), st.none(), st.sampled_from([2**63, -(2**63), 10**400, 1e308, -1e308]))


@st.composite
def solve_case(draw) -> tuple[str, bytes, bool]:
    problem, base = draw(st.sampled_from(INPUTS))
    doc = json.loads(json.dumps(base))  # a deep copy
    for kind, path, arg in draw(st.lists(mutation(paths(doc), JSON_VALUES), min_size=0, max_size=3)):
        mutate(doc, kind, path, arg)
    text = json_text(doc).encode()
    edit = draw(st.sampled_from(["none"] * 8 + ["cut", "splice"]))
    if edit != "none":
        at = draw(st.integers(0, len(text)))
        text = text[:at] if edit == "cut" else text[:at] + draw(st.binary(min_size=1, max_size=8)) + text[at:]
    problem = draw(st.sampled_from([problem] * 12 + ["minmax", "evader", "altitude", "nmpc", "coop"]))
    return problem, text, draw(st.integers(0, 9)) == 0


def _check(case: tuple[str, bytes, bool], tmp_path, capfd) -> None:
    problem, text, plot = case
    with sandbox(tmp_path) as folder:
        (folder / "input.json").write_bytes(text)
        argv = ["solve", problem, "--input", "input.json"]
        out = folder / "fig.png" if plot else None
        if plot:
            argv += ["--plot", "fig.png"]
        code, stdout, err = call("solve", argv, folder, capfd, out=out, inputs=("input.json",))
        if code == 0:  # the answer is one strict JSON document
            answer = json.loads(stdout.strip().splitlines()[-1], parse_constant=lambda c: pytest.fail(c))
            assert {"u", "success", "solver"} <= set(answer) or {"u", "success"} <= set(answer), answer
    # --schema says what chase solve says, but for the gaps docs/solve.md lists
    doc = document(text)
    if doc is not None and len(text) <= MAX_INPUT_BYTES:
        valid = jsonschema.Draft202012Validator(json_schema(spec(problem))).is_valid(doc)
        assert valid or code == 2, f"chase solved an input its schema rejects: {text[:300]!r}"
        if valid and code == 2 and not plot:
            assert CROSS_FIELD_ERRORS.search(err), f"the schema accepts what chase refused: {err.strip()}"


DEFAULT, SLOW = profile(90)


@DEFAULT
@given(case=solve_case())
def test_solve_inputs_exit_0_or_2_with_one_line(case, tmp_path, capfd):
    _check(case, tmp_path, capfd)


@pytest.mark.slow
@SLOW
@given(case=solve_case())
def test_solve_inputs_exit_0_or_2_with_one_line_long(case, tmp_path, capfd):
    _check(case, tmp_path, capfd)
