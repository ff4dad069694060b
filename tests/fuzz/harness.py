"""What the fuzz properties share: hostile literals, one in-process ``chase`` call checked against the contract,
and the count of generated cases each property tried.

The contract (README, ``chase --help``): a valid input exits 0; a bad input or environment failure exits 2 with
ONE line on stderr, ``chase: error: <key path>: ...``, and no traceback; nothing is written outside ``--out``
(and ``--out`` itself only on success); no user file is touched.
"""
from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import re
import shutil
import signal
import tempfile
import traceback
from collections import Counter
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

from chase.scenarios.cli.main import main
from chase.scenarios.config.toml_writer import literal

COUNTS: dict[str, Counter] = {}
"""property -> Counter of outcomes ("exit 0", "exit 2"), printed at the end of the session (conftest)."""

# derandomize: CI sees the same cases on every run; no example database, nothing written into the worktree.
_COMMON = dict(deadline=None, derandomize=True, database=None, print_blob=False,
               suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much,
                                      HealthCheck.function_scoped_fixture])


def profile(default: int) -> tuple[settings, settings]:
    """The settings of a property's default form and of its ``slow`` form (ten times the examples)."""
    return settings(max_examples=default, **_COMMON), settings(max_examples=10 * default, **_COMMON)


ERROR_LINE = re.compile(r"^chase(?: [a-z]+)?: error: \S")
"""``chase: error: <key path>: ...``; argparse's usage errors name the subcommand (``chase run: error: ...``)."""
SENTINEL = "thesis.tex"
PRECIOUS = b"precious: written by the user, never by chase\n"
EXAMPLE_SECONDS = 60
"""A case still running after this long is a failure: a value a check could have refused at load."""

# --- hostile literals -----------------------------------------------------------------------------------------

BIG = "1" + "0" * 400
HOSTILE_TOML = [
    "0", "-0", "1", "-1", "2", "3", "-0.0", "0.0", "1e308", "-1e308", "1.7976931348623157e308", "1e-300", "5e-324",
    "1e-9", "1e9", "nan", "-nan", "+inf", "inf", "-inf", "9223372036854775807", "9223372036854775808",
    "-9223372036854775808", "-9223372036854775809", "18446744073709551616", BIG, "-" + BIG, "0x7fffffffffffffff",
    "true", "false", "'x'", "''", "'none'", "none", "''' '''", '"\\u0000"', "'$\\frac{$'", "'../../x'", "'/tmp/x'",
    "'" + "x" * 5000 + "'", "1979-05-27", "07:32:00", "[]", "[[]]", "[[], []]", "[0]", "[1, 2]", "[0, 0, 0]",
    "[1, 2, 3, 4]", "[nan, 0, 0]", "[inf, 0, 0]", "[1e308, 1e308, 1e308]", "[-1e308, 0, 1e308]", f"[{BIG}, 0, 0]",
    "['a', 'b']", "[1, 'a']", "[true, false]", "[0, 0, 99999]", "[1e9, 1e9, 1e9]", "{}", "{a = 1}", "{type = 'x'}",
    "{type = 'none'}", "[{}]", "[{a = 1}, {b = 2}]", "[" * 60 + "]" * 60, "[" * 5000 + "]" * 5000,
    "{a = " * 40 + "1" + "}" * 40, "{a = " * 3000 + "1" + "}" * 3000,
]
"""TOML literals for ``--set key=VALUE``: extreme, non-finite, overflowing, wrongly typed, empty, deep."""


def toml_literal(value: Any) -> str:
    """``value`` (parsed TOML data, or a :class:`Deep` nesting) written as one inline TOML literal."""
    if isinstance(value, Deep):
        return value.literal()
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_literal(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{literal(str(k))} = {toml_literal(v)}" for k, v in value.items()) + "}"
    return literal(value)


def toml_document(table: dict[str, Any]) -> str:
    """A whole document of top-level ``key = <inline literal>`` lines (any nesting, any mix of types)."""
    return "".join(f"{toml_literal(str(k))} = {toml_literal(v)}\n" for k, v in table.items())


def scale(value: Any, factor: float) -> Any:
    """A near-valid neighbour of a valid value: every number scaled by ``factor`` (ints stay ints)."""
    if isinstance(value, bool):
        return value
    if isinstance(value, int):
        return int(value * factor) if math.isfinite(value * factor) else value
    if isinstance(value, float):
        return value * factor
    if isinstance(value, list):
        return [scale(v, factor) for v in value]
    return value


FACTORS = [0.0, -1.0, 0.5, 2.0, 10.0, 1e-3, 1e3, 1e6]


def hostile_values() -> st.SearchStrategy[Any]:
    """Parsed-TOML values of every type, hostile more often than not."""
    leaf = st.one_of(st.integers(), st.integers(min_value=-(2**70), max_value=2**70),
                     st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0, -1, 1e308, 10**400]),
                     st.booleans(), st.text(max_size=20), st.sampled_from(["none", "", "../x", "$\\frac{$"]))
    return st.recursive(leaf, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                      st.dictionaries(st.text(max_size=8), inner, max_size=3)),
                        max_leaves=8)


class Deep:
    """``value`` inside ``depth`` one-entry arrays (or ``{a = ...}`` tables), written without recursion."""

    def __init__(self, value: Any, depth: int, as_table: bool) -> None:
        self.value, self.depth, self.as_table = value, depth, as_table

    def literal(self) -> str:
        inner = toml_literal(self.value)
        if self.as_table:
            return "{a = " * self.depth + inner + "}" * self.depth
        return "[" * self.depth + inner + "]" * self.depth


def deep(value: Any, depth: int, as_table: bool) -> Deep:
    return Deep(value, depth, as_table)


# --- mutations of a parsed document (a scenario table or a JSON input) -------------------------------------

def paths(node: Any, prefix: tuple = ()) -> list[tuple]:
    """Every key path of a parsed document (keys and array indices), depth first."""
    out = [prefix] if prefix else []
    if isinstance(node, dict):
        for k, v in node.items():
            out += paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += paths(v, (*prefix, i))
    return out


def _parent(table: Any, path: tuple) -> tuple[Any, Any] | None:
    node = table
    for part in path[:-1]:
        try:
            node = node[part]
        except (KeyError, IndexError, TypeError):
            return None
    if isinstance(node, dict) and path[-1] in node or isinstance(node, list) and isinstance(path[-1], int) \
            and path[-1] < len(node):
        return node, path[-1]
    return None


@st.composite
def mutation(draw, paths: list[tuple], values: st.SearchStrategy[Any] | None = None):
    """One edit of a document: drop a key, replace a value (by ``values``), scale its numbers, nest it deeply,
    add an unknown key, or make its ``uav`` / ``target`` an array of 0-3 copies."""
    path = draw(st.sampled_from(paths))
    kind = draw(st.sampled_from(["drop", "replace", "replace", "scale", "nest", "unknown", "agents"]))
    if kind == "replace":
        return kind, path, draw(values if values is not None else hostile_values())
    if kind == "scale":
        return kind, path, draw(st.sampled_from(FACTORS))
    if kind == "nest":
        return kind, path, (draw(st.sampled_from([1, 3, 200, 3000])), draw(st.booleans()))
    if kind == "unknown":
        return kind, path, draw(st.text(min_size=1, max_size=10))
    return kind, path, draw(st.integers(0, 3))


def mutate(table: dict[str, Any], kind: str, path: tuple, arg: Any) -> None:
    """Apply one :func:`mutation` in place (a path that an earlier edit removed is skipped)."""
    if kind == "agents":  # 0-3 copies of the first agent, same names and all
        key = "uav" if arg % 2 else "target"
        first = table.get(key)
        first = first[0] if isinstance(first, list) and first else first
        table[key] = [first] * arg if arg else []
        return
    found = _parent(table, path)
    if found is None:
        return
    node, last = found
    if kind == "drop":
        del node[last]
    elif kind == "replace":
        node[last] = arg
    elif kind == "scale":
        node[last] = scale(node[last], arg)
    elif kind == "nest":
        node[last] = deep(node[last], *arg)
    elif kind == "unknown" and isinstance(node[last], dict):
        node[last][arg] = 1


def json_text(value: Any) -> str:
    """JSON of ``value`` with :class:`Deep` nesting written without recursion (NaN and Infinity as Python writes
    them: not JSON, which the reader must refuse)."""
    if isinstance(value, Deep):
        inner = json_text(value.value)
        return ('{"a": ' * value.depth + inner + "}" * value.depth) if value.as_table else \
            ("[" * value.depth + inner + "]" * value.depth)
    if isinstance(value, dict):
        return "{" + ", ".join(f"{json.dumps(str(k))}: {json_text(v)}" for k, v in value.items()) + "}"
    if isinstance(value, list):
        return "[" + ", ".join(json_text(v) for v in value) + "]"
    return json.dumps(value)


# --- one call against the contract ------------------------------------------------------------------------------

class Overran(BaseException):
    """Raised by the watchdog alarm into a case that ran past :data:`EXAMPLE_SECONDS`."""


@contextlib.contextmanager
def _watchdog(seconds: int) -> Iterator[None]:
    def ring(signum, frame):
        raise Overran(f"still running after {seconds} s")

    previous = signal.signal(signal.SIGALRM, ring)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def _tree(folder: Path) -> dict[str, str]:
    out = {}
    for path in sorted(folder.rglob("*")):
        rel = path.relative_to(folder).as_posix()
        out[rel] = hashlib.sha256(path.read_bytes()).hexdigest() if path.is_file() else "dir"
    return out


@contextlib.contextmanager
def sandbox(parent: Path) -> Iterator[Path]:
    """A fresh folder holding a user's file and folder; the working directory during the call."""
    folder = Path(tempfile.mkdtemp(dir=parent))
    (folder / SENTINEL).write_bytes(PRECIOUS)
    (folder / "papers").mkdir()
    (folder / "papers" / "draft.pdf").write_bytes(PRECIOUS)
    cwd = os.getcwd()
    os.chdir(folder)
    try:
        yield folder
    finally:
        os.chdir(cwd)
        shutil.rmtree(folder, ignore_errors=True)


def short(argv: list[str]) -> str:
    """``argv`` for a message: each argument cut to 200 characters."""
    return repr([a if len(a) <= 200 else f"{a[:120]}...<{len(a)} chars>...{a[-40:]}" for a in argv])


def call(prop: str | None, argv: list[str], folder: Path, capfd: pytest.CaptureFixture, *, out: Path | None = None,
         inputs: tuple[str, ...] = ()) -> tuple[int, str, str]:
    """Run ``chase argv`` in-process in ``folder`` and assert the contract; returns (code, stdout, stderr).

    ``prop`` names the property whose count of cases this call adds to (``None``: an example, not counted).

    ``out`` is the ``--out`` folder (written only on exit 0), ``inputs`` the files the test itself put there.
    """
    capfd.readouterr()
    before = _tree(folder)
    try:
        with _watchdog(EXAMPLE_SECONDS):
            code = main(argv)
    except SystemExit as exc:  # argparse's own usage errors
        code = exc.code if isinstance(exc.code, int) else 2
    except BaseException:  # a traceback: the contract broken (an Overran too)
        captured = capfd.readouterr()
        pytest.fail(f"chase {short(argv)} raised:\n{traceback.format_exc()}\nstderr: {captured.err[-2000:]}")
    captured = capfd.readouterr()
    err = captured.err
    if prop is not None:
        COUNTS.setdefault(prop, Counter())[f"exit {code}"] += 1
    assert "Traceback" not in err, f"{short(argv)}: {err[-3000:]}"
    assert code in (0, 2), f"exit {code} for {short(argv)}: {err[-2000:]}"
    if code == 2:
        lines = err.strip("\n").splitlines()
        assert len(lines) == 1 and ERROR_LINE.match(lines[0]), f"not one error line for {short(argv)}: {err[-2000:]}"
    after = _tree(folder)
    assert after[SENTINEL] == before[SENTINEL] and after["papers/draft.pdf"] == before["papers/draft.pdf"]
    inside = (out.relative_to(folder).as_posix(),) if out is not None else ()
    new = [p for p in after if p not in before
           and not any(p == o or p.startswith(o + "/") for o in inside) and p not in inputs]
    assert new == [], f"written outside --out by {short(argv)}: {new}"
    assert [p for p in before if p not in after] == [], "a file chase did not write was removed"
    if out is not None and code != 0:
        assert not out.exists(), f"--out written by a failed call {short(argv)}"
    return code, captured.out, err
