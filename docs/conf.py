"""Sphinx configuration: the API reference from the docstrings, the docs pages, the README and the notebooks.

Build with ``pip install -e ".[docs]" && sphinx-build -W --keep-going -b html docs docs/_build/html``.
The notebooks (``docs/notebooks`` is a link to ``notebooks/``) are executed at every build, in their quick form
(``CHASE_NOTEBOOK_QUICK=1``, the test suite's settings) unless the environment sets it otherwise.
"""
from __future__ import annotations

import os

import chase

os.environ.setdefault("CHASE_NOTEBOOK_QUICK", "1")  # inherited by the notebook kernels
os.environ.setdefault("MPLBACKEND", "Agg")

project = "chase"
author = "The chase developers"
copyright = "The chase developers"
release = version = chase.__version__

# autosummary writes its pages in the first suffix: reStructuredText, as its templates.
extensions = [
    "myst_nb",  # Markdown pages (myst-parser) and notebooks, executed at build time
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "numpydoc",
]
source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}
exclude_patterns = ["_build", "**/.ipynb_checkpoints", "**/out"]
templates_path = ["_templates"]
html_theme = "furo"
html_title = f"chase {release}"

# Markdown: the pages link to each other's headings as GitHub does (`deviations.md#quadrotor-thesis-52-53`).
myst_heading_anchors = 3

# The API reference: autosummary writes one page per name into api/generated/ (not committed).
autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"members": True, "member-order": "bysource"}
autodoc_typehints = "signature"
# The module pages of the second level name, rather than describe again, the objects of `import chase`.
# Keyed by the defining module's path (``chase.models.fixed_wing.FixedWing``), valued by the exported one.
autosummary_context = {"exported": {f"{getattr(chase, name).__module__}.{name}": f"chase.{name}"
                                    for name in chase.__all__ if name != "__version__"}}
numpydoc_show_class_members = False  # the class template lists the members (autodoc), numpydoc would repeat them
numpydoc_class_members_toctree = False

# Notebooks: executed at every build, each in a temporary folder (they write figures to `out/`).
nb_execution_mode = "force"
nb_execution_timeout = 600  # s per cell, as the notebook tests
nb_execution_in_temp = True
nb_execution_raise_on_error = True
nb_execution_show_tb = True
nb_merge_streams = True
