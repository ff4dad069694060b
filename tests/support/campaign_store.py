"""Reading a campaign's ``runs.sqlite`` the way the executor-independence tests compare campaigns."""
from __future__ import annotations

import json
import sqlite3
import subprocess
import time
from pathlib import Path

from chase.scenarios.campaigns.summary import is_timing


def rows(db: Path) -> list[tuple]:
    """Every stored run, ordered by (variant, run index); the wall time is the last column."""
    with sqlite3.connect(db) as con:
        return con.execute("SELECT variant, run_index, seed, status, error, overrides, metrics, wall_time"
                           " FROM runs ORDER BY variant, run_index").fetchall()


def without_timings(stored: list[tuple]) -> list[tuple]:
    """The rows without what depends on the machine and the executor: the wall time and the timing metrics.

    The timing metrics (``solve_time_*``, ...) are those the campaign summary itself keeps apart
    (:func:`chase.scenarios.campaigns.summary.is_timing`); every other metric must be equal exactly.
    """
    out = []
    for *columns, metrics, _wall_time in stored:
        kept = {k: v for k, v in json.loads(metrics).items() if not is_timing(k)}
        out.append((*columns, kept))
    return out


def wait_for_rows(db: Path, least: int, proc: subprocess.Popen, timeout: float) -> int:
    """Poll the store of the running campaign ``proc`` until it holds ``least`` rows, ``proc`` ends or
    ``timeout`` seconds pass; the count of rows then."""
    deadline = time.monotonic() + timeout
    count = 0
    while count < least and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.02)
        if db.exists():
            try:
                count = len(rows(db))
            except sqlite3.OperationalError:  # the schema not created yet
                count = 0
    return count
