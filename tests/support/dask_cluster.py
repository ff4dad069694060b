"""A real Dask cluster on 127.0.0.1 for the tests: a ``dask scheduler`` and ``dask worker`` processes.

Each process is its own session, so a test can kill one worker (its nanny and the worker it
runs) with one ``killpg``, as a node failure would, and the fixture ends them all afterwards.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from tests.support import ROOT


def env(extra: Mapping[str, str] = ()) -> dict[str, str]:
    """This environment, with the repository importable (the campaign stand-in lives in tests/)."""
    return dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), *sys.path]), **dict(extra))


def start(args: list[str], environ: dict[str, str]) -> subprocess.Popen:
    """Start ``python ARGS`` in a new session, output discarded."""
    return subprocess.Popen([sys.executable, *args], env=environ, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def stop(proc: subprocess.Popen, first: signal.Signals = signal.SIGTERM) -> None:
    """Signal the process group (a worker's nanny and its child too), then make sure."""
    for sig, wait in ((first, 10), (signal.SIGKILL, 5)):
        if proc.poll() is not None:
            break
        try:
            os.killpg(proc.pid, sig)
            proc.wait(timeout=wait)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            pass


@dataclass
class Cluster:
    """A running scheduler (``address``, ``scheduler_file``) and its worker processes."""

    address: str
    scheduler_file: Path
    scheduler: subprocess.Popen
    workers: list[subprocess.Popen] = field(default_factory=list)


@contextmanager
def dask_cluster(folder: Path, workers: int, scheduler_env: Mapping[str, str] = (),
                 tls: tuple[Path, Path] | None = None) -> Iterator[Cluster]:
    """A scheduler on a free port of 127.0.0.1 and ``workers`` single-threaded workers, all ended on exit.

    ``scheduler_env`` adds variables to the scheduler's environment (``DASK_DISTRIBUTED__...`` settings);
    ``tls`` is ``(certificate, key)`` of a self-signed certificate, its own CA: the cluster speaks ``tls://``.
    """
    scheduler_file = folder / "scheduler.json"
    secure = [] if tls is None else ["--protocol", "tls", "--tls-ca-file", str(tls[0]), "--tls-cert", str(tls[0]),
                                     "--tls-key", str(tls[1])]
    proc = start(["-m", "dask", "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                  "--scheduler-file", str(scheduler_file), *secure], env(scheduler_env))
    cluster = Cluster("", scheduler_file, proc)
    try:
        deadline = time.monotonic() + 60
        while not scheduler_file.exists() and time.monotonic() < deadline:
            assert proc.poll() is None, "the dask scheduler exited"
            time.sleep(0.1)
        cluster.address = json.loads(scheduler_file.read_text())["address"]
        assert cluster.address.startswith(("tcp" if tls is None else "tls") + "://127.0.0.1:")
        for _ in range(workers):
            cluster.workers.append(start(["-m", "dask", "worker", cluster.address, "--host", "127.0.0.1",
                                          "--nworkers", "1", "--nthreads", "1", "--no-dashboard",
                                          "--death-timeout", "60", *secure[2:]], env()))
        yield cluster
    finally:
        for p in reversed([proc, *cluster.workers]):
            stop(p)
        assert all(p.poll() is not None for p in [proc, *cluster.workers])
