"""``--progress`` and ``--quiet``: one definition for every command a person waits on (run, compare, mc, report).

A bar is drawn on stderr when stderr is a terminal, unless ``--quiet``; ``--progress`` draws it anyway (a log
file, a pipe, a notebook). The library draws none unless asked: the command line decides here and hands the
commands a plain ``args.progress`` bool (:func:`resolve`).
"""
from __future__ import annotations

import argparse
import sys


def add_progress_options(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the mutually exclusive ``--progress`` / ``--quiet`` to ``parser`` (``args.progress``: True, False or
    None for the default); returns ``parser``."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--progress", dest="progress", action="store_const", const=True, default=None,
                       help="show a progress bar on stderr even when it is not a terminal")
    group.add_argument("--quiet", dest="progress", action="store_const", const=False,
                       help="show no progress bar (default: one when stderr is a terminal)")
    return parser


def resolve(args: argparse.Namespace) -> None:
    """Turn ``args.progress`` (where the command has it) into a bool: the default is whether stderr is a terminal."""
    if getattr(args, "progress", False) is None:
        args.progress = sys.stderr.isatty()
