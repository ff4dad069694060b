"""The output folders chase writes, so that they appear only when complete and replace only chase's own files.

Everything goes into a hidden temporary sibling (``.NAME.<random>.tmp``), which is renamed to
``NAME`` at the end; an interrupted run (Ctrl-C, SIGTERM, an error) removes it, and even a killed
one leaves only the hidden folder, never ``NAME`` half written. Each folder chase writes holds a
manifest (:data:`MANIFEST`) listing every file and folder it wrote. An existing ``NAME`` is
replaced only if it is empty or if its manifest lists everything in it: chase deletes only what
chase wrote (the next write into ``NAME`` removes the hidden folder a killed process left: it holds
the dead process's id), and a folder holding anything else (a note beside a previous run, a thesis) is refused
before any work starts, with one line naming it.
"""
from __future__ import annotations

import glob
import json
import math
import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from chase import __version__
from chase.scenarios.analysis.extensions import extra_plots
from chase.scenarios.analysis.metrics import unit
from chase.scenarios.analysis.plots import save_plots
from chase.scenarios.config.scenario import Scenario, scenario_table
from chase.scenarios.config.toml_writer import dumps
from chase.scenarios.sim.engine import ClosedLoopResult

MANIFEST = ".chase-manifest.json"
"""The file, in every folder chase writes, that lists what chase wrote there (and what kind of folder it is)."""
MANIFEST_LIMIT = 1 << 22  # bytes: a manifest larger than this was not written by chase


def _entries(folder: Path) -> set[str]:
    """Every file and folder under ``folder``, as POSIX paths relative to it (symbolic links not followed)."""
    out: set[str] = set()
    for root, dirs, files in os.walk(folder):
        rel = Path(root).relative_to(folder)
        out.update((rel / name).as_posix() for name in (*dirs, *files))
    return out


def _manifest(folder: Path) -> dict[str, Any] | None:
    """The folder's manifest, or ``None`` when it has none that chase could have written."""
    path = folder / MANIFEST
    try:
        if not path.is_file() or path.is_symlink() or path.stat().st_size > MANIFEST_LIMIT:
            return None
        doc = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(doc, dict) or not isinstance(doc.get("files"), list) or not isinstance(doc.get("kind"), str):
        return None
    return doc


def _writable_ancestor(path: Path) -> Path:
    """The nearest existing folder at or above ``path``."""
    path = path.absolute()
    while not path.exists():
        path = path.parent
    return path


def check_writable(folder: Path) -> None:
    """Create and remove a file in ``folder``; ``OSError`` if that fails.

    A real attempt, not ``os.access``: for root that says yes everywhere, also on a read-only
    file system or in ``/proc``.
    """
    fd, name = tempfile.mkstemp(prefix=".chase-probe.", dir=folder)
    os.close(fd)
    os.unlink(name)


def check_out(out: Path, kind: str = "run") -> None:
    """Refuse an output folder that chase may not write (``ValueError``, one line naming it).

    ``out`` may be absent, an empty folder, or a folder chase wrote as the same ``kind`` of
    output (``run``, ``report``, ``comparison``) whose manifest lists everything in it; its parent
    must be writable.
    """
    out = Path(out)
    if out.exists() or out.is_symlink():
        if not out.is_dir():
            raise ValueError(f"--out {out}: exists and is not a folder")
        present = _entries(out)
        if present:
            doc = _manifest(out)
            if doc is None:
                raise ValueError(f"--out {out}: is not empty and was not written by chase (no {MANIFEST}); "
                                 "choose another folder")
            foreign = sorted(present - {str(f) for f in doc["files"]} - {MANIFEST})
            if foreign:
                raise ValueError(f"--out {out}: holds {foreign[0]!r}, which chase did not write; move it or "
                                 "choose another folder")
            if doc["kind"] != kind:
                raise ValueError(f"--out {out}: holds a chase {doc['kind']}, not a {kind}; choose another folder")
    parent = _writable_ancestor(out.parent)
    if not parent.is_dir():
        raise ValueError(f"--out {out}: cannot write into {parent}")
    try:
        check_writable(parent)
    except OSError as exc:
        raise ValueError(f"--out {out}: cannot write into {parent} ({exc.strerror or exc})") from None


OWNER = ".chase-owner"
"""The file, in a temporary output folder, holding the id of the process that writes it."""


def _owner_alive(folder: Path) -> bool:
    try:
        pid = int((folder / OWNER).read_text(encoding="ascii").strip())
    except (OSError, ValueError):
        return True  # not an owner file chase wrote whole: keep the folder
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # alive, another user's
        return True
    return True


def remove_dead_temporaries(out: Path) -> list[Path]:
    """Remove the hidden temporaries of ``out`` that a killed chase left (SIGKILL cannot be handled).

    Only folders named as chase names them (``.NAME.<random>.tmp``) holding chase's :data:`OWNER` file
    whose process is gone; returns them.
    """
    removed = []
    for tmp in out.parent.glob(f".{glob.escape(out.name)}.*.tmp"):
        if tmp.is_dir() and not tmp.is_symlink() and (tmp / OWNER).is_file() and not _owner_alive(tmp):
            shutil.rmtree(tmp, ignore_errors=True)
            removed.append(tmp)
    return removed


@contextmanager
def staged_folder(out: Path, kind: str = "run") -> Iterator[Path]:
    """A hidden temporary sibling of ``out`` to write into, renamed to ``out`` when the block ends.

    At the end the folder's manifest is written and ``out`` is checked again (:func:`check_out`):
    an existing ``out`` is replaced only then, and only if it still holds nothing but what chase
    wrote. On any exception (an interrupt included) the temporary folder is removed and ``out`` is
    left as it was.
    """
    out = Path(out)
    check_out(out, kind)
    out.parent.mkdir(parents=True, exist_ok=True)
    remove_dead_temporaries(out)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent))
    try:
        (tmp / OWNER).write_text(f"{os.getpid()}\n")
        yield tmp
        (tmp / OWNER).unlink()
        doc = {"written_by": f"chase {__version__}", "kind": kind, "files": sorted(_entries(tmp))}
        (tmp / MANIFEST).write_text(json.dumps(doc, indent=1) + "\n")
        check_out(out, kind)
        if out.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".old", dir=out.parent))
            try:
                out.rename(old / out.name)
                tmp.rename(out)
            finally:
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
    """Write metrics, their units, log, resolved scenario and plots into ``out``; returns the files written.

    ``metrics.json`` maps each metric to its value, ``units.json`` each to its SI unit (``"1"``: dimensionless);
    ``log.npz`` holds :meth:`ClosedLoopResult.arrays`, its frame and units included.
    """
    with staged_folder(Path(out), "run") as tmp:
        (tmp / "metrics.json").write_text(json.dumps(json_ready(metrics), indent=2, allow_nan=False) + "\n")
        # beside metrics.json, so that it stays a flat name -> value map; null: a metric chase does not define
        units = {name: unit(name) for name in metrics}
        (tmp / "units.json").write_text(json.dumps(units, indent=2) + "\n")
        # allow_pickle given by name (its default), so mypy does not match the arrays against it
        np.savez_compressed(tmp / "log.npz", allow_pickle=True, **result.arrays())
        header = f"Resolved configuration of a chase run of {scenario.name!r}; `chase run` accepts this file."
        (tmp / "scenario.toml").write_text(dumps(scenario_table(scenario), header=header))
        save_plots(result, tmp, scenario.name, scenario.metrics)
        extra_plots(scenario, result, tmp)
    return sorted(out.iterdir())
