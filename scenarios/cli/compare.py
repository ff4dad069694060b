"""``chase compare NAME --controllers A,B``: two controllers on the same scenario, side by side.

Two tracker backends or controller types are compared run by run and step by step
(:mod:`chase.scenarios.campaigns.compare`); a mission scenario over its paired campaign, Table 7.1
(:mod:`chase.scenarios.campaigns.table_7_1`). This module parses, prints and exits.
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

from chase.scenarios.campaigns.compare import check_compare_out, compare, comparison_table, write_comparison
from chase.scenarios.campaigns.runner import CampaignError
from chase.scenarios.campaigns.table_7_1 import is_mission_scenario, run_comparison
from chase.scenarios.cli.errors import fail as _fail
from chase.scenarios.config.scenario import load_scenario
from chase.scenarios.sim.engine import SimulationError
from chase.scenarios.sim.progress import time_bar


def add_compare_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``compare`` to the ``chase`` subcommands; the handler is ``args.func = cmd_compare``."""
    p = subparsers.add_parser(
        "compare", help="run two controllers on one scenario, side by side",
        description="Run a scenario with controller A and with controller B and print their closed-loop metrics "
        "side by side. A name is a min-max tracker backend (opti, sampling: every UAV's controller.backend) or a "
        "controller type (every UAV's controller replaced by it, defaults). For two backends, every control update "
        "of one more run of A is also solved by B: DIR/steps.csv holds both worst-case costs, their gap and both "
        "solve times per step; DIR/compare.json the averaged metrics and the step summary; DIR/compare.png the gap "
        "and the solve times.")
    p.add_argument("name", metavar="NAME", help="a scenario name from `chase list`, or a path to a .toml file")
    p.add_argument("--controllers", metavar="A,B", required=True, help="two controllers, e.g. opti,sampling")
    p.add_argument("--runs", metavar="N", type=int, default=1, help="runs per controller (seeds seed .. seed+N-1)")
    p.add_argument("--out", metavar="DIR", help="output folder (default: out/NAME-compare)")
    p.add_argument("--seed", metavar="N", type=int, help="random seed, replacing the scenario's `seed`")
    p.add_argument("--quick", action="store_true", help="cap the duration at the scenario's quick_duration")
    p.add_argument("--set", metavar="KEY=VALUE", action="append", default=[],
                   help="override one scenario key for both controllers (as `chase run --set`); repeatable")
    p.add_argument("--workers", metavar="W", type=int,
                   help="a [mission] scenario: worker processes of its paired campaign (default: the CPU count)")
    p.set_defaults(func=cmd_compare)
    return p


def cmd_compare(args: argparse.Namespace) -> int:
    """Run ``chase compare``: 0 done, 1 a run that cannot continue, 2 a user mistake.

    A scenario with a ``[mission]`` (chapter 7) is compared over its paired Monte Carlo
    campaign instead: :func:`cmd_mission_compare` (Table 7.1).
    """
    if is_mission_scenario(args.name):
        return cmd_mission_compare(args)
    names = tuple(n.strip() for n in args.controllers.split(","))
    if len(names) != 2 or not all(names):
        return _fail(f"--controllers: expected two names A,B, got {args.controllers!r}")
    try:
        scenario = load_scenario(args.name, list(args.set), seed=args.seed, quick=args.quick)
        out = Path(args.out) if args.out is not None else Path("out") / f"{scenario.name}-compare"
        check_compare_out(out)
        with time_bar(f"compare {scenario.name}", args.progress) as bar:
            result = compare(args.name, names, runs=args.runs, seed=args.seed, quick=args.quick,
                             overrides=tuple(args.set), progress=bar)
    except OSError as exc:
        return _fail(f"cannot read {exc.filename or args.name}: {exc.strerror or exc}")
    except ValueError as exc:
        return _fail(str(exc).splitlines()[0])
    except SimulationError as exc:
        print(f"chase: simulation stopped: {exc}", file=sys.stderr)
        return 1
    write_comparison(out, result, scenario.name)
    print(f"{scenario.name}: {names[0]} vs {names[1]}, {args.runs} run(s) each")
    print(comparison_table(result))
    if result.summary:
        s = result.summary
        print(f"per step ({s['steps']} solves of the same states): worst-case gap ({names[1]} - {names[0]}) "
              f"mean {s['gap_mean']:.4g} m^2, relative mean {100 * s['rel_gap_mean']:.3g} %, "
              f"max {100 * s['rel_gap_max']:.3g} %; {names[1]} lower on {100 * s['frac_b_lower']:.0f} % of steps; "
              f"median solve time {1e3 * s['solve_time_a_median']:.3g} ms ({names[0]}) vs "
              f"{1e3 * s['solve_time_b_median']:.3g} ms ({names[1]})")
    print(f"wrote {out}")
    return 0


def cmd_mission_compare(args: argparse.Namespace) -> int:
    """``chase compare`` on a mission scenario: the paired campaign and Table 7.1 (0 done, 2 a user mistake).

    Reads ``name``, ``controllers`` (comma-separated), ``runs``, ``out``, ``seed``, ``quick``, ``set``,
    ``progress`` and,
    when the parser has them, ``workers``, ``executor``, ``scheduler`` and ``resume``.
    """
    names = [n.strip() for n in args.controllers.split(",")]
    out = Path(args.out) if args.out is not None else Path("out") / f"{Path(args.name).stem}-compare"
    try:
        if args.runs is not None and args.runs < 1:
            raise ValueError(f"--runs: must be >= 1, got {args.runs}")
        comparison = run_comparison(
            args.name, names, out, runs=args.runs, seed=args.seed, quick=args.quick, overrides=tuple(args.set),
            executor=getattr(args, "executor", "local"), scheduler=getattr(args, "scheduler", None),
            workers=getattr(args, "workers", None) or os.cpu_count() or 1, resume=getattr(args, "resume", False),
            progress=args.progress)
    except (ValueError, CampaignError) as exc:
        return _fail(str(exc))
    except OSError as exc:
        return _fail(f"cannot read {exc.filename or args.name}: {exc.strerror or exc}")
    print(comparison.text, end="")
    print(f"wrote {out}")
    return 0
