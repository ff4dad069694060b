"""``chase mc``: a Monte Carlo campaign of a scenario file, run by the closed-loop engine.

``chase mc NAME --runs N [--workers W] [--executor local|dask] [--scheduler ADDR | --scheduler-file FILE]
[--out DIR] [--seed S] [--resume] [--quick]``. The campaign task (:mod:`chase.scenarios.campaigns.task`) is the
library's; this module parses, prints and exits.
"""
from __future__ import annotations

import argparse
import os
import signal
import sys
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

from chase.scenarios.campaigns.executors import EXECUTORS, check_executor, read_scheduler_file
from chase.scenarios.campaigns.monte_carlo import plan_campaign, run_plan
from chase.scenarios.campaigns.runner import CampaignError, RunsLost
from chase.scenarios.campaigns.summary import format_number
from chase.scenarios.campaigns.task import MAIN_METRICS
from chase.scenarios.cli.errors import fail


def add_mc_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``mc`` to the ``chase`` subcommands; the handler is ``args.func = cmd_mc``."""
    p = subparsers.add_parser(
        "mc", help="Monte Carlo campaign of a scenario",
        description="Run a scenario many times with seeded, randomised initial conditions for every variant of "
                    "its [campaign] table; write DIR/runs.sqlite (committed per run), runs.csv, summary.json, "
                    "timing.json and hist_<metric>.png.")
    p.add_argument("name", metavar="NAME", help="scenario name (see `chase list`) or a .toml file")
    p.add_argument("--runs", metavar="N", type=int,
                   help="runs per variant (default: the file's [campaign] runs, else 100)")
    p.add_argument("--workers", metavar="W", type=int, default=os.cpu_count() or 1,
                   help="worker processes (default: the CPU count)")
    add_executor_arguments(p)
    p.add_argument("--out", metavar="DIR", type=Path, help="campaign folder (default: out/mc-NAME)")
    p.add_argument("--seed", metavar="S", type=int, help="campaign seed (default: the file's [campaign] seed, else 0)")
    p.add_argument("--resume", action="store_true", help="continue the campaign stored in --out")
    p.add_argument("--quick", action="store_true", help="shortened closed loops, for tests and smoke runs")
    p.set_defaults(func=cmd_mc)
    return p


def add_executor_arguments(p: argparse.ArgumentParser) -> None:
    """``--executor``, and ``--scheduler`` or ``--scheduler-file`` (either implies ``--executor dask``)."""
    p.add_argument("--executor", choices=EXECUTORS,
                   help="local: this machine's process pool (the default); dask: Dask, which needs the [dist] "
                        "extra (pip install 'chase-uav[dist]'), a LocalCluster of --workers processes unless "
                        "--scheduler or --scheduler-file names a running scheduler")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="ADDR",
                       help="address of a running Dask scheduler on any host, e.g. tcp://10.0.0.5:8786 or "
                            "tls://scheduler.example.org:8786 (TLS from Dask's config, distributed.comm.tls.*); "
                            "implies --executor dask; see docs/distributed.md")
    where.add_argument("--scheduler-file", metavar="FILE", type=Path,
                       help="the JSON file a Dask scheduler wrote (dask scheduler --scheduler-file FILE, "
                            "dask-jobqueue): connect to its address; implies --executor dask")


def resolve_executor(args: argparse.Namespace) -> tuple[str, str | None]:
    """``(executor, scheduler address)`` from ``--executor``, ``--scheduler`` and ``--scheduler-file``.

    Raises ``ValueError`` (one line) for a bad address or file, ``--executor local`` with a
    scheduler, or Dask without ``distributed``: all before anything is written.
    """
    scheduler = args.scheduler
    if args.scheduler_file is not None:
        scheduler = read_scheduler_file(args.scheduler_file)
    executor = args.executor or ("dask" if scheduler is not None else "local")
    if scheduler is not None and executor != "dask":
        flag = "--scheduler-file" if args.scheduler_file is not None else "--scheduler"
        raise ValueError(f"{flag}: needs --executor dask (or no --executor), got --executor {executor}")
    return executor, check_executor(executor, scheduler)


def _check_arguments(args: argparse.Namespace) -> tuple[str, str | None]:
    for flag, value, least in (("--runs", args.runs, 1), ("--workers", args.workers, 1), ("--seed", args.seed, 0)):
        if value is not None and value < least:
            raise ValueError(f"{flag}: must be >= {least}, got {value}")
    return resolve_executor(args)


def _print_summary(summary: dict[str, Any], out: Path, metrics: tuple[str, ...]) -> None:
    for variant, entry in summary["variants"].items():
        stats = entry["metrics"]
        shown = [m for m in metrics if stats.get(m, {}).get("mean") is not None] or [
            m for m, s in stats.items() if s.get("mean") is not None][:3]
        parts = []
        for m in shown:
            s = stats[m]
            spread = f" \u00b1 {format_number(s['std'])}" if s["std"] is not None else ""
            parts.append(f"{m} {format_number(s['mean'])}{spread}")
        print(f"{variant}: {entry['ok']} ok, {entry['failed']} failed" + (f"; {', '.join(parts)}" if parts else ""))
    print(f"wrote {out}")


def _fail(exc: BaseException) -> int:
    return fail(str(exc) or type(exc).__name__)


def cmd_mc(args: argparse.Namespace) -> int:
    """Run ``chase mc``; 0 when the campaign completed, 2 for a user mistake, 1 if a worker died."""
    try:
        executor, scheduler = _check_arguments(args)
        plan = plan_campaign(args.name, seed=args.seed, quick=args.quick)
    except (ValueError, OSError) as exc:
        return _fail(exc)
    out = args.out if args.out is not None else plan.default_out
    try:
        summary, reports = run_plan(plan, out, runs=args.runs, workers=args.workers, executor=executor,
                                    scheduler=scheduler, resume=args.resume,
                                    progress=args.progress)
    except (CampaignError, OSError) as exc:
        return _fail(exc)
    except RunsLost as exc:
        print(f"chase: {exc}", file=sys.stderr)
        return 1
    except BrokenProcessPool as exc:
        print(f"chase: a worker process died ({exc}); the finished runs are in {out / 'runs.sqlite'}, "
              f"--resume continues", file=sys.stderr)
        return 1
    except KeyboardInterrupt as exc:
        signum = getattr(exc, "signum", signal.SIGINT)
        print(f"chase: interrupted ({signal.Signals(signum).name}); the finished runs are in "
              f"{out / 'runs.sqlite'}, --resume continues", file=sys.stderr)
        return 128 + signum
    _print_summary(summary, out, MAIN_METRICS)
    for path in reports:
        print(f"wrote {path}")
    return 0
