"""Where campaign runs execute: in this process, a local process pool, or Dask.

Every executor maps a picklable top-level function over tasks and yields ``(task, outcome)`` in
completion order, ``outcome`` being the function's return value or, for Dask, the exception
that lost the task (e.g. ``KilledWorker`` after a worker crashed on it). Results never depend on
the executor: seeds travel inside the tasks. Dask runs on the loopback interface only.
"""
from __future__ import annotations

import ipaddress
import logging
import multiprocessing
import os
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Any, TypeVar
from urllib.parse import urlsplit

from chase.solvers import interrupts

log = logging.getLogger(__name__)

Task = TypeVar("Task")
EXECUTORS = ("local", "dask")


def check_loopback(address: str) -> str:
    """The scheduler address if its host is a loopback one (``tcp://127.0.0.1:8786``), else ValueError."""
    url = urlsplit(address if "://" in address else f"tcp://{address}")
    host = url.hostname or ""
    try:
        port = url.port
        loopback = host == "localhost" or ipaddress.ip_address(host).is_loopback
    except ValueError:
        loopback, port = False, None
    if not loopback or port is None:
        raise ValueError(f"--scheduler: must be a loopback address such as tcp://127.0.0.1:8786, got {address!r}")
    return f"{url.scheme}://{url.netloc}"


def run_tasks(
    fn: Callable[[Task], Any],
    tasks: Iterable[Task],
    *,
    executor: str = "local",
    workers: int = 1,
    scheduler: str | None = None,
) -> Iterator[tuple[Task, Any]]:
    """Yield ``(task, fn(task))`` as tasks finish.

    Parameters
    ----------
    fn : callable
        Top-level (importable) function, so spawned processes and Dask workers can load it.
    tasks : iterable
        Picklable task descriptions.
    executor : {"local", "dask"}
        ``local``: in this process when ``workers == 1``, else a spawn-context
        ``ProcessPoolExecutor``; ``dask``: a ``distributed.LocalCluster`` of ``workers``
        single-threaded processes on 127.0.0.1, or ``Client(scheduler)`` when given.
    workers : int
        Worker processes (ignored with an external scheduler).
    scheduler : str, optional
        Address of a running Dask scheduler on the loopback interface.
    """
    tasks = list(tasks)
    if not tasks:
        return
    workers = min(workers, len(tasks))
    if executor == "dask":
        yield from _dask(fn, tasks, workers, scheduler)
    elif executor == "local":
        yield from (_serial(fn, tasks) if workers == 1 else _pool(fn, tasks, workers))
    else:
        raise ValueError(f"--executor: must be one of {', '.join(EXECUTORS)}, got {executor!r}")


def _serial(fn: Callable[[Task], Any], tasks: list[Task]) -> Iterator[tuple[Task, Any]]:
    for task in tasks:
        yield task, fn(task)


def _pool(fn: Callable[[Task], Any], tasks: list[Task], workers: int) -> Iterator[tuple[Task, Any]]:
    # spawn, not fork: CasADi, IPOPT and BLAS hold threads and locks that fork would copy mid-use.
    # The workers ignore the terminal's Ctrl-C: the parent decides, and on a stop request it ends
    # them at once, so no run that was interrupted reaches the store.
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                               initializer=interrupts.ignore_in_worker, initargs=(os.getpid(),))
    try:
        pending = {pool.submit(fn, task): task for task in tasks}
        while pending:
            finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            for future in finished:
                # A dead worker breaks the whole pool (BrokenProcessPool): let it propagate, the
                # finished runs are stored and --resume continues.
                yield pending.pop(future), future.result()
    except BaseException:
        _stop_workers(pool)
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _stop_workers(pool: ProcessPoolExecutor) -> None:
    """End the pool's workers now (their runs are abandoned, not stored)."""
    pool.shutdown(wait=False, cancel_futures=True)
    workers = multiprocessing.active_children()
    for process in workers:
        process.terminate()
    for process in workers:
        process.join(timeout=5)


def _dask(fn: Callable[[Task], Any], tasks: list[Task], workers: int,
          scheduler: str | None) -> Iterator[tuple[Task, Any]]:
    from distributed import Client, LocalCluster, as_completed

    if scheduler is None:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=None, silence_logs=logging.ERROR)
        client = Client(cluster)
    else:
        cluster = None
        client = Client(check_loopback(scheduler))
    try:
        futures = {client.submit(fn, task, pure=False): task for task in tasks}
        for future in as_completed(futures):
            task = futures.pop(future)
            try:
                outcome = future.result()
            except Exception as exc:  # a lost task (worker death): the caller stores it as failed
                log.warning("dask lost a task: %s", exc)
                outcome = exc
            future.release()
            yield task, outcome
    finally:
        for future in futures:
            future.cancel()
        client.close()
        if cluster is not None:
            cluster.close()
