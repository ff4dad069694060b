"""The work of ``chase report``: ``chase run``, ``chase mc`` and ``chase compare`` as child processes.

Each job is one ``chase`` command run as ``python -m chase.scenarios.cli.main ...`` in
its own process, so a scenario that fails, or even crashes its interpreter,
is one failed job with its error line and the report goes on. Closed loops
run ``jobs`` at a time; campaigns one at a time, each with ``jobs`` worker
processes of its own. One progress bar counts closed loops: one per run, and
for a campaign one per finished Monte Carlo run, read from its
``runs.sqlite`` while it runs. Numerical libraries are limited to one thread
per process (unless the caller's environment says otherwise) so that
parallel jobs do not oversubscribe the cores.
"""
from __future__ import annotations

import math
import os
import shutil
import sqlite3
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from contextlib import closing
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from tqdm import tqdm

_POLL = 0.5  # s between looks at a running job
_THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


@dataclass(frozen=True)
class Job:
    """One ``chase`` command of the report.

    Attributes
    ----------
    kind : {"run", "mc", "compare"}
    name : str
        The scenario's name (its file stem).
    argv : tuple of str
        The command's arguments after ``chase``.
    out : str
        Its output folder, relative to the report folder.
    units : int
        Closed loops it flies: 1 for a run, runs x variants for a campaign.
    """

    kind: Literal["run", "mc", "compare"]
    name: str
    argv: tuple[str, ...]
    out: str
    units: int

    @property
    def log(self) -> str:
        """Its stdout and stderr, relative to the report folder."""
        return f"logs/{self.kind}-{self.name}.log"


@dataclass(frozen=True)
class JobResult:
    """How a job ended: ``ok`` (exit status 0), the error line otherwise, its wall and CPU time (s).

    The CPU time is the process's user and system time with its worker processes' (NaN where the
    platform cannot tell): unlike the wall time it hardly depends on what else the machine runs.
    """

    job: Job
    ok: bool
    error: str | None
    wall_time: float
    cpu_time: float = math.nan


def error_line(text: str, returncode: int) -> str:
    """The line that says why a command failed: its last ``chase:`` line, else its last line."""
    lines = [s.strip() for s in text.splitlines() if s.strip()]
    said = [s for s in lines if s.startswith("chase")]
    line = said[-1] if said else lines[-1] if lines else ""
    return line or f"exit status {returncode}"


def _stored_runs(path: Path) -> int:
    """Runs committed so far to a campaign's ``runs.sqlite`` (0 before it exists)."""
    if not path.exists():
        return 0
    try:
        with closing(sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=0.2)) as db:
            return int(db.execute("SELECT COUNT(*) FROM runs").fetchone()[0])
    except sqlite3.Error:
        return 0


def _reap(proc: subprocess.Popen) -> float | None:
    """``None`` while ``proc`` runs; once it has ended, its CPU seconds, descendants it reaped included."""
    if not hasattr(os, "wait4"):
        return None if proc.poll() is None else math.nan
    try:
        pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
    except ChildProcessError:  # already reaped (by stop()): no usage to tell
        proc.poll()
        return math.nan
    if pid == 0:
        return None
    proc.returncode = os.waitstatus_to_exitcode(status)
    return usage.ru_utime + usage.ru_stime


def _settle(path: Path) -> None:
    """Checkpoint a finished campaign's store, so no ``-wal``/``-shm`` file outlives our read-only looks at it."""
    if path.exists():
        try:
            with closing(sqlite3.connect(path, timeout=5.0)) as db:
                db.execute("PRAGMA wal_checkpoint(TRUNCATE)")
        except sqlite3.Error:
            pass


def child_environment() -> dict[str, str]:
    """The environment of a job: headless plots, one thread per numerical library unless set."""
    env = dict(os.environ, MPLBACKEND="Agg")
    for key in _THREAD_VARIABLES:
        env.setdefault(key, "1")
    return env


class JobRunner:
    """Runs the report's jobs in ``root`` and keeps one progress bar over all of them.

    Parameters
    ----------
    root : Path
        The report folder being written; every job's output and log lands inside it.
    jobs : int
        Closed loops at a time, and worker processes of each campaign.
    progress : bool
        Show the progress bar (on stderr).
    """

    def __init__(self, root: Path, jobs: int, progress: bool) -> None:
        self.root = Path(root)
        self.jobs = jobs
        self.progress = progress
        self._children: set[subprocess.Popen] = set()
        self._lock = threading.Lock()
        self._bar: tqdm | None = None
        self._stopping = False

    def _advance(self, n: int) -> None:
        if n > 0 and self._bar is not None:
            self._bar.update(n)

    def run_one(self, job: Job) -> JobResult:
        """Run ``job`` to its end; never raises for a failing command."""
        log = self.root / job.log
        log.parent.mkdir(parents=True, exist_ok=True)
        store = self.root / job.out / "runs.sqlite"
        done = 0
        start = time.perf_counter()
        with log.open("w") as fh:
            proc = subprocess.Popen([sys.executable, "-m", "chase", *job.argv], cwd=self.root,
                                    stdout=fh, stderr=subprocess.STDOUT, env=child_environment())
            with self._lock:
                self._children.add(proc)
                if self._stopping:
                    proc.terminate()
            while (cpu := _reap(proc)) is None:
                time.sleep(_POLL)
                if job.kind != "run":
                    now = min(_stored_runs(store), job.units - 1)
                    self._advance(now - done)
                    done = max(done, now)
            with self._lock:  # left in the set when interrupted, for stop() to end
                self._children.discard(proc)
        self._advance(job.units - done)
        wall = time.perf_counter() - start
        if job.kind != "run":
            _settle(store)
        if proc.returncode == 0:
            return JobResult(job, True, None, wall, cpu)
        return JobResult(job, False, error_line(log.read_text(errors="replace"), proc.returncode), wall, cpu)

    def run_all(self, runs: Sequence[Job], campaigns: Sequence[Job]) -> list[JobResult]:
        """The closed loops ``jobs`` at a time, then the campaigns in turn; results in the given order.

        On any exception (Ctrl-C included) the running jobs are stopped before it propagates.
        """
        total = sum(j.units for j in (*runs, *campaigns))
        pool = ThreadPoolExecutor(max_workers=self.jobs)
        # shutil falls back to 80 x 24 where a pseudo-terminal reports 0 x 0 (tqdm would draw nothing)
        size = shutil.get_terminal_size()
        with tqdm(total=total, disable=not self.progress, unit="run", desc="chase report", file=sys.stderr,
                  ncols=size.columns, nrows=size.lines) as bar:
            self._bar = bar
            try:
                futures = [pool.submit(self.run_one, job) for job in runs]
                results = [f.result() for f in futures]
                results += [self.run_one(job) for job in campaigns]
            except BaseException:
                pool.shutdown(wait=False, cancel_futures=True)
                self.stop()
                raise
            finally:
                pool.shutdown(wait=True, cancel_futures=True)
                self._bar = None
        return results

    def stop(self) -> None:
        """Terminate the running jobs (ours only), then kill those that do not exit within 5 s."""
        with self._lock:
            self._stopping = True
            children = list(self._children)
        for proc in children:
            proc.terminate()
        deadline = time.monotonic() + 5.0
        for proc in children:
            try:
                proc.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
