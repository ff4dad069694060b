"""Stop requests (Ctrl-C, SIGTERM) that survive a CasADi solve.

While it solves, CasADi runs Python's signal handlers and turns the ``KeyboardInterrupt`` they
raise into a failed solve (it prints ``KeyboardInterruptException``); a closed loop would count a
solver failure, fall back and carry on, and a campaign would commit that run as if nothing had
happened. The handlers that :func:`handled` installs also *record* the request, and :func:`check`
raises it again at the next safe point: right after a controller's solve (before the driver
counts anything) and at every step of the closed loop. So one Ctrl-C stops a run within one
solve, the interrupted solve is not counted, and nothing the run computed is kept.

Inside :func:`deferred` (every sample of the closed loop, and the driver's solves within it) the
first request is only recorded: the sample ends as it would have, a few milliseconds later, and
CasADi has nothing to swallow or to print; a second request raises at once, for a solve that would
not end. Raised inside a library's Python callback (CasADi's ``DM.__array__``), it may come back as
that library's ``SystemError`` with the request as its cause: :func:`origin` finds it.
"""
from __future__ import annotations

import os
import signal
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

SIGNALS = (signal.SIGINT, signal.SIGTERM)

_requested: list[int] = []  # the signal of the pending request, if any
_deferring: list[bool] = []  # one entry per open deferred() block


class Interrupted(KeyboardInterrupt):
    """A stop request by signal ``signum``; the command line exits with ``128 + signum`` (130, 143)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def request(signum: int, frame: FrameType | None = None) -> None:
    """The signal handler: record the request, then interrupt whatever Python code is running
    (in a :func:`deferred` block, only from the second request on)."""
    if not _requested:
        _requested.append(signum)
        if _deferring:
            return
    raise Interrupted(signum)


def requested() -> int | None:
    """The signal of a pending stop request, or ``None``."""
    return _requested[0] if _requested else None


def check() -> None:
    """Raise :class:`Interrupted` if a stop was requested (after a solve that may have swallowed it)."""
    if _requested:
        raise Interrupted(_requested[0])


def origin(exc: BaseException) -> Interrupted | None:
    """The :class:`Interrupted` that ``exc`` is, or was raised from (its ``__cause__`` / ``__context__`` chain)."""
    seen: set[int] = set()
    current: BaseException | None = exc
    while current is not None and id(current) not in seen:
        if isinstance(current, Interrupted):
            return current
        seen.add(id(current))
        current = current.__cause__ or current.__context__
    return None


@contextmanager
def deferred() -> Iterator[None]:
    """Within the block a first stop request is recorded, not raised; :func:`check` after it raises it.

    For a compiled solve: CasADi would turn the ``KeyboardInterrupt`` into a failed solve and print
    a ``KeyboardInterruptException`` warning on the user's terminal.
    """
    _deferring.append(True)
    try:
        yield
    finally:
        _deferring.pop()


@contextmanager
def handled() -> Iterator[None]:
    """Within the block, SIGINT and SIGTERM are stop requests (:func:`request`); outside, as before.

    Outside the main thread, where Python does not deliver signals, the block runs unchanged.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.getsignal(s) for s in SIGNALS}
    _requested.clear()
    for s in SIGNALS:
        signal.signal(s, request)
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        _requested.clear()


PARENT_POLL = 0.5
"""s between a worker's checks that its parent is alive."""


def ignore_in_worker(parent: int) -> None:
    """A campaign worker's initializer: the terminal's Ctrl-C is for the parent, which stops the workers;
    and a worker whose parent (process ``parent``, given by the parent: it may die while the worker starts)
    died of SIGKILL, which no parent can handle, ends itself within :data:`PARENT_POLL` instead of living on
    as an orphan."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(PARENT_POLL)
        os._exit(1)

    threading.Thread(target=watch, name="chase-parent-watch", daemon=True).start()
