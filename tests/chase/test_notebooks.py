"""The notebooks run top to bottom, with their small settings, in the interpreter running the tests.

Each notebook asserts something about its own results (the Opti-vs-sampling gap, a closed-loop distance
bound and the warm start, a Table 7.1 with both controllers); a failing assertion fails its test.
``CHASE_NOTEBOOK_QUICK=1`` selects the small settings (the three together in about two minutes here).
"""
from __future__ import annotations

import sys
from pathlib import Path

import nbformat
import pytest
from jupyter_client.manager import KernelManager
from nbclient import NotebookClient

from tests.support import ROOT

NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
KERNEL = "python3"
CELL_TIMEOUT = 600  # s; a hung solver fails the test instead of hanging the suite


def test_there_are_the_three_notebooks():
    assert [p.stem for p in NOTEBOOKS] == ["01_single_ocp", "02_receding_horizon", "03_nmpc_vs_gradient"]


def test_the_kernel_is_this_interpreter():
    """``python3`` resolves to ``sys.executable`` (ipykernel's own spec), so notebooks import this chase."""
    command = KernelManager(kernel_name=KERNEL).format_kernel_cmd()
    assert Path(command[0]).resolve() == Path(sys.executable).resolve()


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_is_committed_without_outputs(path):
    book = nbformat.read(path, as_version=4)
    nbformat.validate(book)
    code = [c for c in book.cells if c.cell_type == "code"]
    assert code and all(not c.outputs and c.execution_count is None for c in code)
    assert book.metadata.kernelspec.name == KERNEL


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs_top_to_bottom(path, tmp_path, monkeypatch):
    monkeypatch.setenv("CHASE_NOTEBOOK_QUICK", "1")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    book = nbformat.read(path, as_version=4)
    client = NotebookClient(book, kernel_name=KERNEL, timeout=CELL_TIMEOUT,
                            resources={"metadata": {"path": str(tmp_path)}})
    client.execute()
    code = [c for c in book.cells if c.cell_type == "code"]
    assert all(c.execution_count is not None for c in code)
    outputs = [o for c in code for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    assert any("image/png" in o.get("data", {}) for o in outputs)  # its figures were drawn
