"""The ``chase`` console script and ``python -m chase``.

The command line's modules take a second or two to import (NumPy, CasADi, matplotlib); a Ctrl-C or SIGTERM
then ends the process as an interrupt, exit 130/143 with one line, instead of a KeyboardInterrupt traceback.
Nothing has been written yet. From :func:`chase.scenarios.cli.main.main` on, its own handlers take over; after
it, the signals are ignored (the command has finished).
"""
from __future__ import annotations

import os
import signal
import sys
from types import FrameType

SIGNALS = (signal.SIGINT, signal.SIGTERM)


def _stop(signum: int, frame: FrameType | None) -> None:
    sys.stderr.write(f"chase: interrupted ({signal.Signals(signum).name}); no output written\n")
    sys.stderr.flush()
    os._exit(128 + signum)


def main() -> int:
    """Import the command line with the signals meaning "stop", then run it; returns the exit status.

    The command installs its own handlers while it works and puts back what it found: here, "ignore".
    Once it has returned, its output is complete and printed; a signal during the interpreter's shutdown
    would otherwise kill the finished process (exit -2 or -15) and a caller would take a complete run
    for an interrupted one.
    """
    for s in SIGNALS:
        signal.signal(s, _stop)
    from chase.scenarios.cli.main import main as run

    for s in SIGNALS:
        signal.signal(s, signal.SIG_IGN)
    return run()
