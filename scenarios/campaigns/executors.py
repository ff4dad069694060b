"""Where campaign runs execute: in this process, a local process pool, or Dask.

Every executor maps a picklable top-level function over tasks and yields ``(task, outcome)`` in
completion order, ``outcome`` being the function's return value or, for Dask, the exception
that lost the task (e.g. ``KilledWorker`` after a task's workers kept dying under it). Results
never depend on the executor: seeds travel inside the tasks. Dask is the optional ``[dist]``
extra (``pip install 'chase-uav[dist]'``): either a ``LocalCluster`` this process starts, bound
to 127.0.0.1 with no dashboard, or a running scheduler at any address a user gives
(``tcp://``, ``tls://``, ...; TLS certificates come from Dask's own configuration,
``distributed.comm.tls.*``), whose workers may be on other hosts. See ``docs/distributed.md``.
"""
from __future__ import annotations

import contextlib
import ipaddress
import json
import logging
import multiprocessing
import os
import re
import ssl
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any, TypeVar
from urllib.parse import urlsplit

from chase.solvers import interrupts

log = logging.getLogger(__name__)

Task = TypeVar("Task")
EXECUTORS = ("local", "dask")
SCHEMES = ("tcp", "tls", "ws", "wss", "ucx")
"""Dask's network transports (``inproc://`` is left out: it cannot leave this process)."""
_HOST_NAME = re.compile(r"[a-z0-9_]([a-z0-9_-]*[a-z0-9_])?(\.[a-z0-9_]([a-z0-9_-]*[a-z0-9_])?)*\.?")


def check_scheduler_address(address: str, field: str = "--scheduler") -> str:
    """Check the syntax of a Dask scheduler address and return it normalised.

    No connection is attempted: the host may be any IP literal or host name, on any network.

    Parameters
    ----------
    address : str
        ``SCHEME://HOST:PORT`` (``tcp://10.0.0.5:8786``, ``tls://scheduler.example.org:8786``,
        ``tcp://[::1]:8786``) or ``HOST:PORT``, which Dask reads as ``tcp://``.
    field : str
        The option or file the address came from, for the error message.

    Returns
    -------
    str
        ``SCHEME://HOST:PORT``.

    Raises
    ------
    ValueError
        One line naming ``field``, the accepted form and schemes, and what is wrong.
    """
    url = urlsplit(address if "://" in address else f"tcp://{address}")
    try:
        port = url.port
    except ValueError:  # not an integer, or out of 0-65535
        port = None
    host = url.hostname or ""
    if url.scheme not in SCHEMES:
        reason = f"unknown scheme {url.scheme!r}"
    elif not host or not (_HOST_NAME.fullmatch(host) or _is_ip(host)):
        reason = "no host" if not host else f"bad host {host!r}"
    elif port is None or port == 0:
        reason = "no port (an integer 1-65535)"
    elif url.path or url.query or url.fragment or url.username is not None:
        reason = "nothing may follow the port"
    else:
        return f"{url.scheme}://{url.netloc}"
    raise ValueError(f"{field}: must be SCHEME://HOST:PORT with SCHEME one of {', '.join(SCHEMES)}; "
                     f"{reason} in {address!r}")


def _is_ip(host: str) -> bool:
    try:
        ipaddress.ip_address(host)
    except ValueError:
        return False
    return True


def read_scheduler_file(path: Path) -> str:
    """The scheduler address in a Dask scheduler file, checked by :func:`check_scheduler_address`.

    The file is the JSON that ``dask scheduler --scheduler-file PATH``, dask-jobqueue or
    ``Client.write_scheduler_file`` writes: an object with an ``address`` string.

    Raises
    ------
    ValueError
        One line naming ``--scheduler-file`` when the file cannot be read, is not such JSON, or
        holds a malformed address.
    """
    field = f"--scheduler-file {path}"
    try:
        content = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ValueError(f"{field}: cannot read it: {exc.strerror or exc}") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{field}: not a Dask scheduler file (JSON with an \"address\"): {exc}") from None
    address = content.get("address") if isinstance(content, dict) else None
    if not isinstance(address, str):
        raise ValueError(f"{field}: not a Dask scheduler file (JSON with an \"address\" string)")
    return check_scheduler_address(address, field)


def check_executor(executor: str, scheduler: str | None = None) -> str | None:
    """Check an executor choice before anything is written; return the normalised scheduler address.

    ``dask`` needs the ``distributed`` package (the ``[dist]`` extra): checked by importing it,
    so a broken installation is caught here too, not after a campaign folder exists.

    Raises
    ------
    ValueError
        One line naming ``--executor`` or ``--scheduler`` and the allowed values.
    """
    if executor not in EXECUTORS:
        raise ValueError(f"--executor: must be one of {', '.join(EXECUTORS)}, got {executor!r}")
    if scheduler is not None and executor != "dask":
        raise ValueError(f"--scheduler: needs --executor dask, got --executor {executor}")
    if executor == "dask":
        try:
            import distributed  # noqa: F401
        except ImportError as exc:
            raise ValueError(f"--executor dask: needs the distributed package, install the [dist] extra "
                             f"(pip install 'chase-uav[dist]'): {exc}") from None
    if scheduler is None:
        return None
    address = check_scheduler_address(scheduler)
    if urlsplit(address).scheme in ("tls", "wss"):
        _check_tls_config(address)
    return address


def _check_tls_config(address: str) -> None:
    """A ``tls://`` scheduler needs Dask's client TLS settings; without them Dask fails inside its connect."""
    import dask
    from distributed.security import Security

    if dask.config.get("distributed.client.security-loader", None):
        return  # a loader of the user's supplies the credentials when the client connects
    try:
        context = Security().get_connection_args("client").get("ssl_context")
    except (OSError, ValueError, ssl.SSLError) as exc:  # a configured file that is missing or not PEM
        raise ValueError(f"--scheduler {address}: Dask's TLS configuration (distributed.comm.tls.*) does not "
                         f"load: {exc}") from None
    if context is None:
        raise ValueError(f"--scheduler {address}: needs Dask's TLS configuration: distributed.comm.tls.ca-file, "
                         f"distributed.comm.tls.client.cert and .key (see docs/distributed.md)")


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
        single-threaded processes on 127.0.0.1 without a dashboard, or ``Client(scheduler)``
        when given.
    workers : int
        Worker processes (ignored with an external scheduler: its workers are what they are).
    scheduler : str, optional
        Address of a running Dask scheduler, on any host (:func:`check_scheduler_address`);
        TLS and other security settings come from Dask's configuration (``distributed.comm.tls.*``).

    Notes
    -----
    Dask's own loggers (``distributed``) log at the level of chase's (``chase``) while a Dask
    campaign runs, so the command line's ``-v`` shows their INFO lines and nothing else does.
    A task whose workers died under it more often than the scheduler allows
    (``distributed.scheduler.allowed-failures``) comes back as its ``KilledWorker`` exception.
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
    with _dask_logs_follow_chase() as level:
        yield from _dask_run(fn, tasks, workers, scheduler, level)


@contextlib.contextmanager
def _dask_logs_follow_chase() -> Iterator[int]:
    """Set the ``distributed`` logger to chase's level for the duration, then restore it.

    Importing distributed sets its logger to INFO, and under the command line those records reach
    the root handler ``-v`` configures: a quiet campaign printed thirty lines of cluster chatter.
    """
    level = logging.getLogger("chase").getEffectiveLevel()
    dask_log = logging.getLogger("distributed")
    before = dask_log.level
    dask_log.setLevel(level)
    try:
        yield level
    finally:
        dask_log.setLevel(before)


def _dask_run(fn: Callable[[Task], Any], tasks: list[Task], workers: int, scheduler: str | None,
              level: int) -> Iterator[tuple[Task, Any]]:
    from distributed import Client, LocalCluster, as_completed

    if scheduler is None:
        # dashboard_address=None alone still binds the scheduler's HTTP server (health, metrics) to :8787 on
        # every run; a free loopback port and no dashboard keep two campaigns, or a user's own cluster, apart.
        # silence_logs reaches the worker processes, whose logging is their own.
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=None, silence_logs=level,
                               scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"})
        client = Client(cluster)
    else:
        cluster = None
        client = Client(check_scheduler_address(scheduler))
    try:
        futures = {client.submit(fn, task, pure=False): task for task in tasks}
        for future in as_completed(futures):
            task = futures.pop(future)
            try:
                outcome = future.result()
            except Exception as exc:  # a lost task (its workers died): the caller decides, the run did not fail
                log.info("dask lost a task: %s", exc)
                outcome = exc
            future.release()
            yield task, outcome
    finally:
        for future in futures:
            future.cancel()
        client.close()
        if cluster is not None:
            cluster.close()
