"""The README works as written: its two commands, its command table and its Python examples.

The Python examples are executed, one after another, in a fresh folder. The two set-up commands cannot
install anything here, so their parts are checked: the packages and extras they install, and that the
``chase`` and ``pytest`` invocations parse.
"""
from __future__ import annotations

import re
import shlex

import pytest
import tomllib

from chase.scenarios.cli.main import build_parser
from chase.scenarios.config import registry
from tests.support import ROOT

README = (ROOT / "README.md").read_text()
PYTHON = re.findall(r"```python\n(.*?)```", README, flags=re.S)
BASH = re.findall(r"```bash\n(.*?)```", README, flags=re.S)


def _parses(argv: list[str]) -> bool:
    try:
        build_parser().parse_args(argv)
    except SystemExit:
        return False
    return True


def test_the_first_two_commands_are_the_main_job_and_the_tests():
    first, second = BASH[0].strip().splitlines()
    venv = "python3 -m venv v && . v/bin/activate && "
    assert first == venv + "pip install -e . && chase report --quick --out report"
    assert second == venv + 'pip install -e ".[test]" && pytest'
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert project["scripts"]["chase"] == "chase.cli:main"
    extras = {re.split(r"[<>=]", d)[0] for d in project["optional-dependencies"]["test"]}
    assert {"pytest", "nbclient", "ipykernel", "dask[distributed]"} <= extras  # every import of the suite
    assert _parses(shlex.split(first.rsplit("&& ", 1)[1])[1:])


def test_every_command_of_the_table_parses():
    table = README.split("## The command line at a glance")[1].split("\n## ")[0]
    commands = re.findall(r"^\| `(chase [^`]+)` \|", table, flags=re.M)
    assert len(commands) >= 8
    assert [c for c in commands if not _parses(shlex.split(c)[1:])] == []


def _example(index: int):
    # The campaign example flies six short missions (a minute on a loaded 2-core machine); notebook 03 runs
    # the same comparison in the default suite.
    marks = [pytest.mark.slow] if "chase.compare(" in PYTHON[index] else []
    return pytest.param(index, marks=marks, id=f"example{index + 1}")


@pytest.mark.parametrize("index", [_example(i) for i in range(len(PYTHON))])
def test_python_example_runs(index, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    for table in (registry.CONTROLLERS, registry.BEHAVIOURS):  # an example's chase.register is undone after it
        monkeypatch.setattr(table, "_entries", dict(table._entries))
    code = compile(PYTHON[index], f"README.md example {index + 1}", "exec", dont_inherit=True)
    exec(code, {"__name__": "__readme__"})
    assert capsys.readouterr().out.strip()  # every example prints its result


def test_the_python_section_needs_only_chase_numpy_and_casadi():
    imported = set()
    for code in PYTHON:
        for line in code.splitlines():
            found = re.match(r"(?:from|import) ([\w.]+)", line)
            if found:
                imported.add(found.group(1).split(".")[0])
    assert imported <= {"chase", "numpy", "casadi", "dataclasses"}, imported
    first = [line for line in PYTHON[0].splitlines() if re.match(r"(from|import) ", line)]
    assert len(first) <= 2 and first[0] == "import chase"


def test_the_examples_print_what_they_claim(tmp_path, monkeypatch, capsys):
    """The OCP example's sampling reference is within 1 % and the tighter limit costs more."""
    monkeypatch.chdir(tmp_path)
    exec(compile(PYTHON[0], "README.md example 1", "exec", dont_inherit=True), {"__name__": "__readme__"})
    first, second = capsys.readouterr().out.strip().splitlines()
    assert 1.0 - 1e-9 <= float(first.split()[-1]) < 1.01
    assert second.endswith("True")
