"""The API reference of the documentation site (``docs/``) lists every public name, without building it.

``docs/api/index.md`` names each entry of ``chase.__all__`` in an autosummary table (``__version__`` as
``autodata``), from which Sphinx writes its page; a new public name without an entry fails here rather than
missing silently from the site. The build itself (``sphinx-build -W``, notebooks executed) runs in ``.ci/run``.
"""
from __future__ import annotations

import re

import chase
from tests.support import ROOT

DOCS = ROOT / "docs"
API = DOCS / "api" / "index.md"


def _documented() -> list[str]:
    """The names of ``chase`` the API page documents: its autosummary entries and its ``autodata``."""
    text = API.read_text()
    tables = re.findall(r"^\.\. autosummary::\n((?:   .*\n|\n)+)", text, flags=re.M)
    names = [line.strip() for table in tables for line in table.splitlines()
             if line.strip() and not line.strip().startswith(":")]
    return names + re.findall(r"^\.\. autodata:: (\w+)$", text, flags=re.M)


def test_every_public_name_is_in_the_api_reference():
    documented = _documented()
    assert "chase" in re.findall(r"^\.\. currentmodule:: (\S+)$", API.read_text(), flags=re.M)
    missing = sorted(set(chase.__all__) - set(documented))
    assert not missing, f"public names of `import chase` missing from {API.relative_to(ROOT)}: {missing}"


def test_the_api_reference_names_only_public_names_once():
    documented = _documented()
    assert sorted(documented) == sorted(set(documented))
    assert set(documented) <= set(chase.__all__), set(documented) - set(chase.__all__)


def test_every_public_name_has_a_docstring():
    """autodoc renders the object's own docstring; ``__version__`` carries a ``#:`` comment instead."""
    undocumented = [n for n in chase.__all__ if n != "__version__" and not (getattr(chase, n).__doc__ or "").strip()]
    assert not undocumented
    assert "#: " in (ROOT / "chase" / "__init__.py").read_text().partition("__version__ =")[0].splitlines()[-1]


def test_the_site_includes_the_pages_and_the_notebooks():
    """The guides are a glob over ``docs/*.md`` (a new page joins by itself); ``docs/notebooks`` is ``notebooks/``."""
    index = (DOCS / "index.md").read_text()
    assert "{include} ../README.md" in index and "\n*\n" in index and "\nnotebooks/*\n" in index
    assert (DOCS / "notebooks").resolve() == (ROOT / "notebooks").resolve()
    packages = (DOCS / "api" / "packages.md").read_text()
    assert all(f"   chase.{p}\n" in packages for p in ("models", "ocp", "solvers", "scenarios"))
