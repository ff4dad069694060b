"""``chase solve PROBLEM [--input FILE.json] [--plot PNG]``, ``--example``, ``--schema``: one OCP, JSON in, JSON out.

The problems and their inputs are :mod:`chase.scenarios.problems`; this module parses, prints and exits.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from chase.scenarios.analysis.ch3_4.contour import plot_cost_contours
from chase.scenarios.analysis.output import check_writable
from chase.scenarios.cli.errors import fail as _fail
from chase.scenarios.problems.fields import json_schema, text_table
from chase.scenarios.problems.inputs import parse_problem, read_json
from chase.scenarios.problems.solve import answer, prepare, problem_names, spec


def _epilog() -> str:
    tables = "\n\n".join(text_table(spec(name)) for name in problem_names())
    return (f"The input of each problem, one row per key (JSON key paths; 'off': the limit is off unless given):\n\n"
            f"{tables}\n\nThe answer is one JSON object: u, cost, success, status, iterations, solve_time and the "
            "problem's extras; docs/solve.md lists every output field with its unit.")


def add_solve_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``solve`` to the ``chase`` subcommands; the handler is ``args.func = cmd_solve``."""
    p = subparsers.add_parser(
        "solve", help="solve one optimal-control problem (JSON in, JSON out)",
        formatter_class=argparse.RawDescriptionHelpFormatter, epilog=_epilog(),
        description="Solve one problem given as JSON and print the answer as JSON on stdout.\n"
        "'chase solve P --example | chase solve P' solves P's example input; --schema prints the JSON Schema\n"
        "of P's input. A bad input exits with status 2 and one line naming the key and its allowed range.")
    p.add_argument("problem", metavar="PROBLEM", choices=problem_names(), help=", ".join(problem_names()))
    source = p.add_mutually_exclusive_group()
    source.add_argument("--input", metavar="FILE.json", help="the problem as JSON ('-', or left out with a pipe: "
                        "standard input)")
    source.add_argument("--example", action="store_true", help="print a valid input of PROBLEM (docs/solve.md) and "
                        "exit")
    source.add_argument("--schema", action="store_true", help="print the JSON Schema of PROBLEM's input and exit")
    p.add_argument("--plot", metavar="PNG", help="minmax and evader: save both players' cost contours over the "
                   "control plane with the limits and both optima (thesis Fig. 3.6)")
    p.set_defaults(func=cmd_solve)
    return p


def cmd_solve(args: argparse.Namespace) -> int:
    """Run ``chase solve``; 0 on an answer (successful or not), 2 on a bad input."""
    if args.example or args.schema:
        if args.plot is not None:
            return _fail("--plot: solves an input; not with --example or --schema")
        table = spec(args.problem)
        print(table.example_text() if args.example else json.dumps(json_schema(table), indent=2))
        return 0
    source = args.input
    if source is None:
        if sys.stdin is None or sys.stdin.isatty():
            return _fail("--input: required (FILE.json, or '-' or a pipe for standard input)")
        source = "-"  # `chase solve P --example | chase solve P`
    try:
        if args.plot is not None:
            if args.problem not in ("minmax", "evader"):
                raise ValueError("--plot: the contour plot is for minmax and evader")
            plot = Path(args.plot)
            if not plot.parent.is_dir():
                raise ValueError(f"--plot {args.plot}: the folder does not exist")
            if plot.is_dir():
                raise ValueError(f"--plot {args.plot}: is a folder; name the PNG file to write")
            try:
                check_writable(plot.parent)
            except OSError as exc:
                raise ValueError(f"--plot {args.plot}: cannot write into {plot.parent} ({exc.strerror or exc})") \
                    from None
        doc = read_json(source)
        header, solve = prepare(args.problem, doc)
        inp = parse_problem(args.problem, doc) if args.plot is not None else None
    except OSError as exc:
        return _fail(f"cannot read {exc.filename or source}: {exc.strerror or exc}")
    except ValueError as exc:
        return _fail(str(exc).splitlines()[0])
    sol = solve()
    # parse_problem gives a minmax or evader input both players' problems, which the plot draws.
    if inp is not None and inp.tracker is not None and inp.evader is not None:
        s = inp.state
        try:
            plot_cost_contours(s.uav_pos, s.uav_vel, s.target_pos, s.target_vel, inp.tracker, inp.evader,
                               solver=inp.solver, path=args.plot)
        except OSError as exc:  # the folder changed since the check
            return _fail(f"--plot {args.plot}: cannot write: {exc.strerror or exc}")
    print(json.dumps(answer(header, sol), allow_nan=False))
    return 0
