"""The docs pages: every scenario key documented, the models page's thesis numbers, the links, the names."""
from __future__ import annotations

import importlib
import math
import re

import pytest
import tomllib

from chase.scenarios.config.scenario import load_scenario, scenario_names, scenario_table
from chase.scenarios.config.schema_doc import MARKER, campaign_table, key_tables, markdown
from chase.scenarios.report.html import markdown_to_html
from tests.support import ROOT

DOCS = ROOT / "docs"
REGENERATE = "python -m chase.scenarios.config.schema_doc docs/scenario-format.md"


def _sections(text: str) -> dict[str, str]:
    """``### `heading``` -> the text of its section."""
    parts = re.split(r"^### `(.+)`$", text, flags=re.M)
    return dict(zip(parts[1::2], parts[2::2]))


def test_every_schema_key_is_documented():
    """Every field of every schema dataclass (and of [campaign]) has its row under its table's heading."""
    documented = _sections((DOCS / "scenario-format.md").read_text())
    missing = [f"{t.heading}: {key}" for t in [*key_tables(), campaign_table()] for key, *_ in t.rows
               if t.heading not in documented or f"| `{key}` |" not in documented[t.heading]]
    assert not missing, f"undocumented scenario keys (regenerate with `{REGENERATE}`): {missing}"


def test_no_documented_key_is_stale():
    documented = _sections((DOCS / "scenario-format.md").read_text())
    current = {t.heading: {key for key, *_ in t.rows} for t in [*key_tables(), campaign_table()]}
    stale = [heading for heading in documented if heading not in current]
    stale += [f"{heading}: {key}" for heading, body in documented.items() if heading in current
              for key in re.findall(r"^\| `([^`]+)` \|", body, flags=re.M) if key not in current[heading]]
    assert not stale, f"keys the loader no longer has (regenerate with `{REGENERATE}`): {stale}"


def test_generated_reference_renders_as_tables():
    html = markdown_to_html(markdown(key_tables()))
    assert html.count("<table>") == len(key_tables())
    assert "<td><code>r_min</code></td>" in html


def test_the_prose_is_kept_above_the_marker():
    text = (DOCS / "scenario-format.md").read_text()
    prose, _, generated = text.partition(MARKER)
    assert "## Rules" in prose and "## Every key" in generated


@pytest.mark.parametrize("number", ["957.2", "800.2", "10.5", "0.92", "0.086", "3.738e-4", "u_pmax = 10"])
def test_models_page_carries_the_thesis_numbers(number):
    assert number in (DOCS / "models.md").read_text()


@pytest.mark.parametrize("page", ["README.md", "docs/models.md", "docs/scenario-format.md"])
def test_deviations_are_referenced(page):
    assert "deviations.md" in (ROOT / page).read_text()


@pytest.mark.parametrize("page", ["docs/models.md", "docs/scenario-format.md", "docs/outputs.md"])
def test_relative_links_resolve(page):
    path = ROOT / page
    links = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", path.read_text())
    broken = [link for link in links if "://" not in link and not (path.parent / link).exists()]
    assert links and not broken


PAGES = ["README.md", "docs/models.md", "docs/deviations.md", "docs/scenario-format.md", "docs/distributed.md",
         "docs/outputs.md",
         "scenarios/README.md", "models/README.md", "benchmarks/README.md"]
ENTRY_POINT_GROUPS = {"chase.controllers", "chase.behaviours"}  # named in the docs, not modules


def _resolves(dotted: str) -> bool:
    """``chase.a.b.C``: the longest importable module prefix, then attributes."""
    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for name in parts[i:]:
            if not hasattr(obj, name):
                return False
            obj = getattr(obj, name)
        return True
    return False


@pytest.mark.parametrize("page", PAGES)
def test_named_modules_and_files_exist(page):
    """Every ``chase.*`` name a page mentions resolves, and every repository path in backquotes exists.

    A path is looked up from the repository root and from the page's folder (``scenarios/README.md``
    writes ``sim/engine.py``); paths under folders that are neither (output folders) are not checked.
    """
    path = ROOT / page
    text = path.read_text()
    names = set(re.findall(r"(?<![\w.])chase(?:\.\w+)+", text)) - ENTRY_POINT_GROUPS
    missing = [n for n in sorted(names) if not _resolves(n)]
    files = set(re.findall(r"`((?:[\w.-]+/)+[\w-]+\.(?:py|md|toml|ipynb))`", text))
    bases = [b for b in (ROOT, path.parent)]
    for f in sorted(files):
        top = f.split("/")[0]
        where = [b for b in bases if (b / top).is_dir()]
        if "NAME" not in f and where and not any((b / f).exists() for b in where):
            missing.append(f)
    assert not missing, f"{page} names what the tree does not have: {missing}"


# ------------------------------------------------------------------ models.md's per-scenario tables
def _slug(heading: str) -> str:
    """The anchor a Markdown renderer (GitHub's rule) gives a heading: lower case, punctuation dropped, '-' for ' '."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def _scenario_tables() -> dict[str, list[tuple[str, str, str, str]]]:
    """``### `NAME` (...)`` under "## The experiments" -> its rows ``(key, value, thesis, why)``, cells as written."""
    text = (DOCS / "models.md").read_text().partition("## The experiments")[2]
    parts = re.split(r"^### `([\w.-]+)`.*$", text, flags=re.M)
    tables = {}
    for name, body in zip(parts[1::2], parts[2::2]):
        rows = [[c.strip() for c in line.strip().strip("|").split("|")] for line in body.splitlines()
                if line.startswith("| `")]
        assert all(len(r) == 4 for r in rows), f"{name}: every row has key | value | thesis | why"
        tables[name] = [(r[0].strip("`"), r[1], r[2], r[3]) for r in rows]
    return tables


def _literal(cell: str):
    """A backquoted TOML literal as Python (``none``: unset), or the bare text of a non-literal cell."""
    if not (cell.startswith("`") and cell.endswith("`")):
        return cell
    text = cell[1:-1]
    return None if text == "none" else tomllib.loads(f"v = {text}")["v"]


def _resolve(table, path: str):
    """``uav[1].controller.dt`` in a resolved scenario table; ``uav.KEY`` must be the same for every UAV."""
    head, _, rest = path.partition(".")
    key, index = re.fullmatch(r"(\w+)(?:\[(\d+)\])?", head).groups()
    node = table.get(key)
    if isinstance(node, list) and node and isinstance(node[0], dict):
        values = [_resolve(item, rest) for item in (node if index is None else [node[int(index)]])]
        assert all(v == values[0] for v in values), f"{path}: differs between entries ({values}): index it"
        return values[0]
    return node if not rest or node is None else _resolve(node, rest)


def _same(a, b) -> bool:
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        return math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-12)
    return a == b


def test_models_page_has_a_parameter_table_for_every_scenario():
    assert set(_scenario_tables()) == {name for name, _ in scenario_names()}


@pytest.mark.parametrize("name", sorted(name for name, _ in scenario_names()))
def test_models_page_values_are_the_scenario_files(name):
    """Each row's value is what the loaded scenario has, and each difference from the thesis says why."""
    table = scenario_table(load_scenario(name))
    anchors = {_slug(h) for h in re.findall(r"^#+ (.+)$", (DOCS / "deviations.md").read_text(), flags=re.M)}
    # reference-style links keep the rows short: ``[start boxes][d6]`` with ``[d6]: deviations.md#...`` below
    refs = dict(re.findall(r"^\[(\w+)\]: deviations\.md#([\w-]+)$", (DOCS / "models.md").read_text(), flags=re.M))
    wrong, unexplained = [], []
    for key, value, thesis, why in _scenario_tables()[name]:
        if not _same(_literal(value), _resolve(table, key)):
            wrong.append(f"{key}: page {value}, file `{_resolve(table, key)}`")
        if thesis != "-" and not _same(_literal(thesis), _literal(value)):
            links = [refs.get(ref, "") for ref in re.findall(r"\]\[(\w+)\]", why)]
            if not links or not set(links) <= anchors:
                unexplained.append(f"{key}: {value} against the thesis' {thesis}")
    assert not wrong, f"docs/models.md states values the scenario does not have: {wrong}"
    assert not unexplained, f"differences from the thesis without a deviations.md link: {unexplained}"
