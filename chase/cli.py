"""The ``chase`` console script and ``python -m chase``.

The command line's modules take a second or two to import (NumPy, CasADi, matplotlib); a Ctrl-C or SIGTERM
then ends the process as an interrupt, exit 130/143 with one line, instead of a KeyboardInterrupt traceback.
Nothing has been written yet. From :func:`chase.scenarios.cli.main.main` on, its own handlers take over.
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
    """Import the command line with the signals meaning "stop", then run it; returns the exit status."""
    previous = {s: signal.signal(s, _stop) for s in SIGNALS}
    try:
        from chase.scenarios.cli.main import main as run
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    return run()
