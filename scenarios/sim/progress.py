"""A progress bar over simulated time, for a person waiting on closed loops (``chase run``, ``chase compare``).

The engine shows nothing of its own: :meth:`chase.scenarios.sim.engine.ClosedLoop.run` calls an optional
``progress(t, duration)`` after every plant step, and a :class:`TimeBar` is such a callback that draws a
tqdm bar on stderr. The command line creates one when ``--progress`` asks for it (or stderr is a terminal and
``--quiet`` does not forbid it); library callers pass one, or nothing.
"""
from __future__ import annotations

import sys
from contextlib import AbstractContextManager, nullcontext
from types import TracebackType

from tqdm import tqdm


class TimeBar:
    """A tqdm bar on stderr counting simulated seconds; call it as the engine's ``progress(t, duration)``.

    Parameters
    ----------
    desc : str
        The bar's label (the command and the scenario).

    Use it as a context manager so that the bar is closed (its last line finished) however the run ends.
    """

    def __init__(self, desc: str) -> None:
        self.desc = desc
        self._bar: tqdm | None = None  # drawn at the first step, when the duration is known

    def __call__(self, t: float, duration: float) -> None:
        """Simulated time ``t`` of ``duration`` (s) reached."""
        if self._bar is None:
            # off a terminal (a log, --progress) a line a second is enough; on one tqdm's 0.1 s
            self._bar = tqdm(total=duration, desc=self.desc, unit="s", file=sys.stderr, dynamic_ncols=True,
                             mininterval=0.1 if sys.stderr.isatty() else 1.0,
                             bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} s simulated [{elapsed}<{remaining}]")
        # k dt_sim summed in floats overshoots the duration by rounding, which tqdm would warn about
        self._bar.update(min(t, duration) - self._bar.n)  # tqdm redraws at most every mininterval: cheap per step

    def __enter__(self) -> TimeBar:
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if self._bar is not None:
            self._bar.close()


def time_bar(desc: str, show: bool) -> AbstractContextManager[TimeBar | None]:
    """A :class:`TimeBar` labelled ``desc`` when ``show``, else no bar (``None``: the engine's default)."""
    return TimeBar(desc) if show else nullcontext()
