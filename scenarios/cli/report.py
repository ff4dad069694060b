"""``chase report``: every scenario and campaign, and the reproduction report (:mod:`chase.scenarios.report`).

This module parses, prints and exits.
"""
from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path
from typing import Any

from chase.scenarios.cli.errors import fail
from chase.scenarios.report.build import FULL_RUNS, QUICK_RUNS, write_report


def add_report_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``report`` to the ``chase`` subcommands; the handler is ``args.func = cmd_report``."""
    p = subparsers.add_parser(
        "report", help="run every scenario and campaign and write the reproduction report",
        description="Run every scenario (chase run) and every scenario's Monte Carlo campaign (chase mc; chase "
        "compare for the chapter 7 mission) and write DIR/index.html and DIR/report.md: one section per thesis "
        "experiment with our figures, metrics and solver statistics, Tables 5.1 and 7.1 beside the thesis' "
        "numbers, the deviations from the thesis, and the versions and machine. A failing scenario is reported "
        "as failed; the folder appears only when complete.")
    p.add_argument("--quick", action="store_true",
                   help=f"shortened closed loops (as chase run --quick) and {QUICK_RUNS} runs per campaign variant")
    p.add_argument("--out", metavar="DIR", default="out/report", help="report folder (default: out/report); an "
                   "existing one is replaced only if it holds a previous report")
    p.add_argument("--runs", metavar="N", type=int,
                   help=f"runs per campaign variant (default {FULL_RUNS}, {QUICK_RUNS} with --quick)")
    p.add_argument("--only", metavar="NAMES", help="comma-separated scenario names or .toml files instead of "
                   "every bundled scenario")
    p.add_argument("--jobs", metavar="J", type=int, help="closed loops at a time and worker processes per "
                   "campaign (default: the CPU count)")
    p.set_defaults(func=cmd_report)
    return p


def cmd_report(args: argparse.Namespace) -> int:
    """Run ``chase report``: 0 when every job succeeded, 1 when some failed (the report is written), 2 a mistake."""
    sources = [s.strip() for s in args.only.split(",") if s.strip()] if args.only else None
    try:
        report = write_report(Path(args.out), sources, quick=args.quick, runs=args.runs, jobs=args.jobs,
                              progress=args.progress)
    except (ValueError, OSError) as exc:
        return fail(str(exc))
    except KeyboardInterrupt as exc:
        signum = getattr(exc, "signum", signal.SIGINT)
        print(f"chase: interrupted ({signal.Signals(signum).name}); no report written", file=sys.stderr)
        return 128 + signum
    print(f"wrote {report.out / 'index.html'} and {report.out / 'report.md'} in {report.wall_time / 60:.1f} min")
    if report.failed:
        print(f"chase: {len(report.failed)} job(s) failed: {', '.join(report.failed)}", file=sys.stderr)
        return 1
    return 0
