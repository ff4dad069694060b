"""``chase solve PROBLEM --input FILE.json [--plot PNG]``: one OCP, JSON in, JSON out.

The problems and their inputs are :mod:`chase.scenarios.problems`; this module parses, prints and exits.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from chase.scenarios.analysis.ch3_4.contour import plot_cost_contours
from chase.scenarios.analysis.output import check_writable
from chase.scenarios.cli.errors import fail as _fail
from chase.scenarios.problems.inputs import parse_problem, read_json
from chase.scenarios.problems.solve import answer, prepare, problem_names


def add_solve_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``solve`` to the ``chase`` subcommands; the handler is ``args.func = cmd_solve``."""
    p = subparsers.add_parser(
        "solve", help="solve one optimal-control problem (JSON in, JSON out)",
        description="Solve one problem given as JSON and print the answer as JSON on stdout: u, cost, success, "
        "status, iterations, solve_time, solver and the problem's extras (theta for minmax and evader). "
        "minmax: {\"uav\": {\"pos\": [x, y], \"vel\": [vx, vy]}, \"target\": {...}, \"params\": {\"v_min\", "
        "\"v_max\", \"ux\": [lo, hi], \"uy\": [lo, hi], \"v_gmax\", optional \"dt\" (2 s), \"r_min\", "
        "\"bank_max\", \"turn_rate_max\", \"target_model\": \"kim\"|\"flee\"}, \"solver\": \"opti\"|\"sampling\"}; "
        "three entries per vector make it 3D (\"uz\", \"mode\": \"native3d\"|\"moving_frame\"). evader: the same "
        "shape with the target's v_gmax, ax, ay (turn_rate_max) and the UAV's v_max. altitude: 3D states, "
        "params h and z_d or h_d. A limit given as null or left out is off.")
    p.add_argument("problem", metavar="PROBLEM", choices=problem_names(), help=", ".join(problem_names()))
    p.add_argument("--input", metavar="FILE.json", required=True, help="the problem as JSON ('-': standard input)")
    p.add_argument("--plot", metavar="PNG", help="minmax and evader: save both players' cost contours over the "
                   "control plane with the limits and both optima (thesis Fig. 3.6)")
    p.set_defaults(func=cmd_solve)
    return p


def cmd_solve(args: argparse.Namespace) -> int:
    """Run ``chase solve``; 0 on an answer (successful or not), 2 on a bad input."""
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
        doc = read_json(args.input)
        header, solve = prepare(args.problem, doc)
        inp = parse_problem(args.problem, doc) if args.plot is not None else None
    except OSError as exc:
        return _fail(f"cannot read {exc.filename or args.input}: {exc.strerror or exc}")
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
