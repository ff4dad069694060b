"""The ``chase`` command line (``chase --help``; the README's command table).

Subcommands are argparse sub-parsers, each a ``_cmd_<name>(args) -> int``;
``solve``, ``mc``, ``compare``, ``bench`` and ``report`` add themselves the
same way. Exit status: 0 success, 1 a simulation that cannot continue,
2 a user mistake (bad name, file, key or value: one line on stderr, no
traceback, nothing written), 130 interrupted.
"""
from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
from pathlib import Path
from typing import NoReturn

from chase import __version__
from chase.scenarios.analysis.extensions import run_metrics
from chase.scenarios.analysis.metrics import label_unit
from chase.scenarios.analysis.output import check_out, write_run
from chase.scenarios.cli.bench import add_bench_parser
from chase.scenarios.cli.compare import add_compare_parser
from chase.scenarios.cli.errors import fail as _fail
from chase.scenarios.cli.errors import shorten
from chase.scenarios.cli.mc import add_mc_parser
from chase.scenarios.cli.progress import add_progress_options, resolve
from chase.scenarios.cli.report import add_report_parser
from chase.scenarios.cli.solve import add_solve_parser
from chase.scenarios.config.build import build_loop
from chase.scenarios.config.claims import judge
from chase.scenarios.config.scenario import load_claims, load_scenario, scenario_names
from chase.scenarios.sim.engine import SimulationError
from chase.scenarios.sim.progress import time_bar
from chase.solvers import interrupts

SUMMARY = (
    "dist_mean", "dist_min", "dist_final", "dist_area", "time_in_range", "t_first_in_range", "time_in_fov",
    "min_sep_uav_target", "min_sep_uav_uav", "control_effort", "path_length", "solve_time_median",
    "solve_time_p90", "solve_time_max", "solver_solves", "solver_failures", "fallbacks",
    # chapter 7 missions (analysis.ch7.run_files): outcome, order, (7.20), the net
    "mission_complete", "neutralised_order", "neutralised_by", "t_mission", "s_utot", "s_qtot", "eps_f", "d_rel",
    "p_met", "net_launches", "net_hits", "net_miss_distance_min",
)


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error message (the usage is one ``--help`` away)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {shorten(message)} (see {self.prog} --help)\n")


def _user_error(exc: BaseException) -> str:
    """The one line to show for a loading error."""
    if isinstance(exc, OSError):
        return f"cannot read {exc.filename or ''}: {exc.strerror or exc}".replace("read : ", "read: ")
    if isinstance(exc, KeyError):
        return f"unknown key {exc.args[0]!r}" if exc.args else "unknown key"
    return str(exc).splitlines()[0] if str(exc) else type(exc).__name__


def summary_table(metrics: dict) -> str:
    """The headline metrics as an aligned text table."""
    rows = [(k, metrics[k]) for k in SUMMARY if k in metrics]
    lines = [f"{'metric':<20} {'value':>12}  unit", f"{'-' * 20} {'-' * 12}  ----"]
    for key, value in rows:
        text = f"{value:.4g}" if isinstance(value, float) else str(value)
        lines.append(f"{key:<20} {text:>12}  {label_unit(key)}")
    return "\n".join(lines)


def _cmd_list(args: argparse.Namespace) -> int:
    for name, description in scenario_names():
        print(f"{name:<24} {description}")
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    try:
        scenario = load_scenario(args.name, args.set, seed=args.seed, quick=args.quick)
        out = Path(args.out) if args.out is not None else Path("out") / scenario.name
        check_out(out, "run")
        loop = build_loop(scenario)  # a plant that cannot start (an aircraft that does not trim) is the user's
    except (ValueError, KeyError, OSError) as exc:
        return _fail(_user_error(exc))
    try:
        with time_bar(f"run {scenario.name}", args.progress) as bar:
            result = loop.run(bar)
    except SimulationError as exc:
        print(f"chase: simulation stopped: {exc}", file=sys.stderr)
        return 1
    metrics = run_metrics(scenario, result)
    try:
        write_run(out, scenario, result, metrics)
    except (ValueError, OSError) as exc:
        return _fail(_user_error(exc))
    print(f"{scenario.name}: {metrics['termination']} after {metrics['duration']:.4g} s ({metrics['steps']} steps)")
    print(summary_table(metrics))
    for claim in (c for c in load_claims(args.name) if not c.campaign):
        j = judge(claim, metrics)
        value = "-" if j.value is None else f"{j.value:.4g}"
        print(f"{claim.thesis}: {j.verdict} ({claim.metric} = {value}, reproduced if {j.rule})"
              + (f"; {j.detail}" if j.detail else ""))
    print(f"wrote {out}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The ``chase`` parser with its subcommands."""
    parser = _Parser(prog="chase", description="Fixed-wing UAVs tracking and intercepting evasive targets: "
                     "closed-loop runs of the thesis scenarios.")
    parser.add_argument("-V", "--version", action="version", version=f"chase {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0,
                        help="log more (-v: info, -vv: debug); warnings are always shown")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    p = sub.add_parser("list", help="list the bundled scenarios", description="Print one scenario name per line, "
                       "then its short description.")
    p.set_defaults(func=_cmd_list)

    p = sub.add_parser("run", help="run one scenario in closed loop",
                       description="Run a closed loop of pursuers against targets, print a summary table and "
                       "write DIR/metrics.json, DIR/units.json (each metric's SI unit), DIR/log.npz (with its frame "
                       "and units), DIR/scenario.toml (the resolved configuration) and DIR/*.png. The folder "
                       "appears only when complete.")
    p.add_argument("name", metavar="NAME", help="a scenario name from `chase list`, or a path to a .toml file")
    p.add_argument("--out", metavar="DIR", help="output folder (default: out/NAME); an existing one is replaced "
                   "only if it holds a previous run")
    p.add_argument("--seed", metavar="N", type=int, help="random seed, replacing the scenario's `seed`")
    p.add_argument("--quick", action="store_true", help="cap the duration at the scenario's quick_duration "
                   "(default 20 s), for tests and smoke runs")
    p.add_argument("--set", metavar="KEY=VALUE", action="append", default=[],
                   help="override one scenario key, e.g. --set uav.r_min=90 --set 'uav.pos=[0, 0, 200]'; "
                   "VALUE is a TOML literal (a bare word is a string, `none` clears an optional key); "
                   "uav[1].KEY addresses one entry, uav.KEY all of them; repeatable")
    p.set_defaults(func=_cmd_run)
    add_progress_options(p)

    # The commands a person waits on (run above, mc, compare, report) take --progress / --quiet, one definition.
    add_progress_options(add_mc_parser(sub))
    add_solve_parser(sub)
    add_progress_options(add_compare_parser(sub))
    add_bench_parser(sub)
    add_progress_options(add_report_parser(sub))
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``chase`` console script; returns the exit status."""
    args = build_parser().parse_args(argv)
    resolve(args)
    logging.basicConfig(level=(logging.WARNING, logging.INFO, logging.DEBUG)[min(args.verbose, 2)],
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        with interrupts.handled():
            return args.func(args)
    except KeyboardInterrupt as exc:
        return _interrupted(getattr(exc, "signum", signal.SIGINT))
    except BrokenPipeError:
        # The reader went away (`chase solve ... | head -c1`): exit as a process killed by SIGPIPE would, quietly;
        # stdout is pointed at /dev/null so that flushing it at exit raises nothing more.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 128 + signal.SIGPIPE
    except Exception as exc:
        stop = interrupts.origin(exc)  # a second Ctrl-C inside a library's callback comes back as its error
        if stop is None:
            raise
        return _interrupted(stop.signum)


def _interrupted(signum: int) -> int:
    """The one line and the exit status of a command stopped by signal ``signum``."""
    print(f"chase: interrupted ({signal.Signals(signum).name}); no output written", file=sys.stderr)
    return 128 + signum


if __name__ == "__main__":
    sys.exit(main())
