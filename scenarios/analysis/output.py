"""The output folder of ``chase run``, written so that it appears only when complete.

Everything goes into a hidden temporary sibling (``.NAME.<random>.tmp``),
which is renamed to ``NAME`` at the end; an interrupted run removes it, and
even a killed one leaves only the hidden folder, never ``NAME`` half written.
A folder is replaced only if it is empty or holds a previous run.
"""
from __future__ import annotations

import json
import math
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from chase.scenarios.analysis.extensions import extra_plots
from chase.scenarios.analysis.plots import save_plots
from chase.scenarios.config.scenario import Scenario, scenario_table
from chase.scenarios.config.toml_writer import dumps
from chase.scenarios.sim.engine import ClosedLoopResult

RUN_FILES = ("metrics.json", "log.npz", "scenario.toml")


def check_out(out: Path, files: tuple[str, ...] = RUN_FILES, what: str = "a chase run") -> None:
    """Refuse an output folder that exists and is neither empty nor holds ``files`` (``ValueError``).

    ``what`` names the kind of folder ``files`` make, for the message.
    """
    if out.exists():
        if not out.is_dir():
            raise ValueError(f"--out {out}: exists and is not a folder")
        names = {p.name for p in out.iterdir()}
        if names and not set(files) <= names:
            raise ValueError(f"--out {out}: exists and does not hold {what}; choose another folder")


@contextmanager
def staged_folder(out: Path) -> Iterator[Path]:
    """A hidden temporary sibling of ``out`` to write into, renamed to ``out`` when the block ends.

    An existing ``out`` is replaced only after the new folder is complete; on any exception (an
    interrupt included) the temporary folder is removed and ``out`` is left as it was.
    """
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent))
    try:
        yield tmp
        if out.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".old", dir=out.parent))
            out.rename(old / out.name)
            tmp.rename(out)
            shutil.rmtree(old, ignore_errors=True)
        else:
            tmp.rename(out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def json_ready(metrics: dict[str, Any]) -> dict[str, Any]:
    """Metrics with non-finite numbers as the strings ``"nan"``, ``"inf"``, ``"-inf"`` (strict JSON)."""
    return {k: (str(v) if isinstance(v, float) and not math.isfinite(v) else v) for k, v in metrics.items()}


def write_run(out: Path, scenario: Scenario, result: ClosedLoopResult, metrics: dict[str, Any]) -> list[Path]:
    """Write metrics, log, resolved scenario and plots into ``out``; returns the files written."""
    out = Path(out)
    check_out(out)
    with staged_folder(out) as tmp:
        (tmp / "metrics.json").write_text(json.dumps(json_ready(metrics), indent=2, allow_nan=False) + "\n")
        # allow_pickle given by name (its default), so mypy does not match the arrays against it
        np.savez_compressed(tmp / "log.npz", allow_pickle=True, **result.arrays())
        header = f"Resolved configuration of a chase run of {scenario.name!r}; `chase run` accepts this file."
        (tmp / "scenario.toml").write_text(dumps(scenario_table(scenario), header=header))
        save_plots(result, tmp, scenario.name, scenario.metrics)
        extra_plots(scenario, result, tmp)
    return sorted(out.iterdir())
