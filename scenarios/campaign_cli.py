"""``chase mc``: a Monte Carlo campaign of a scenario file, run by the closed-loop engine.

``chase mc NAME --runs N [--workers W] [--executor local|dask] [--scheduler ADDR] [--out DIR]
[--seed S] [--resume] [--quick]`` (SPEC 6). The scenario's ``[campaign]`` table
(:mod:`scenarios.campaign_spec`) declares the randomised initial conditions and the variants;
each run is the engine's own ``load -> --set overrides -> closed loop -> metrics`` with the run's
seed, so a stored run is reproduced exactly by ``chase run NAME --seed SEED --set ...`` with the
overrides stored beside it.
"""
from __future__ import annotations

import argparse
import os
import sys
import tomllib
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

from . import toml_writer
from .build import run_scenario
from .campaign import CampaignError, run_campaign
from .campaign_report import format_number
from .campaign_spec import CampaignSpec, Override
from .config import data_dir, resolve_path, scenario_from_table
from .executors import EXECUTORS, check_loopback
from .extensions import campaign_reports, extra_metrics
from .metrics import compute_metrics, unit


MAIN_METRICS = ("dist_area", "dist_mean", "dist_min", "frac_in_range", "control_effort", "path_length",
                "breakaway_intercepted", "breakaway_frac_cluster_in_view")
"""Histograms drawn when the ``[campaign]`` table names none (those the run produced)."""


def read_scenario_file(source: str | Path) -> tuple[dict[str, Any], dict[str, Any] | None]:
    """The scenario table without its ``[campaign]`` table, and that table (``None`` if absent)."""
    path = resolve_path(source)
    try:
        with path.open("rb") as fh:
            table = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path}: not valid TOML: {exc}") from None
    return table, table.pop("campaign", None)


def override_text(key: str, value: Any) -> str:
    """``key=value`` with ``value`` as a TOML literal, the form ``--set`` and the loader take."""
    head, sep, literal = toml_writer.dumps({"x": value}).partition(" = ")
    if head != "x" or not sep or "\n" in literal.strip():
        raise ValueError(f"{key}: {value!r} cannot be written as a one-line override")
    return f"{key}={literal.strip()}"


def _scenario(source: str, overrides: tuple[Override, ...], seed: int, quick: bool):
    table, _ = read_scenario_file(source)
    return scenario_from_table(table, [override_text(k, v) for k, v in overrides], seed=seed, quick=quick)


def run_engine(source: str, overrides: tuple[Override, ...], seed: int, quick: bool) -> dict[str, float | str]:
    """One campaign run: the scenario with ``overrides`` and ``seed``, closed loop, metrics (as ``chase run``'s)."""
    scenario = _scenario(source, overrides, seed, quick)
    result = run_scenario(scenario)
    return {**compute_metrics(result, scenario.metrics), **extra_metrics(scenario, result)}


def check_variants(source: str, spec: CampaignSpec, seed: int, quick: bool) -> None:
    """Validate every variant with the randomised keys at their centres, before any run starts.

    A key the scenario does not have, or a variant value it rejects, is a mistake in the file
    (exit 2); a value that only some draws push out of range is left to fail those runs.
    """
    centre = tuple((key, dist.centre()) for key, dist in spec.randomise)
    for name, overrides in spec.variants:
        try:
            _scenario(source, centre + overrides, seed, quick)
        except ValueError as exc:
            raise ValueError(f"campaign.variants.{name} (randomised keys at their centres): {exc}") from None


def add_mc_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``mc`` to the ``chase`` subcommands; the handler is ``args.func = cmd_mc``."""
    p = subparsers.add_parser(
        "mc", help="Monte Carlo campaign of a scenario",
        description="Run a scenario many times with seeded, randomised initial conditions for every variant of "
                    "its [campaign] table; write DIR/runs.sqlite (committed per run), runs.csv, summary.json, "
                    "timing.json and hist_<metric>.png.")
    p.add_argument("name", metavar="NAME", help="scenario name (see `chase list`) or a .toml file")
    p.add_argument("--runs", metavar="N", type=int, help="runs per variant (default: the file's [campaign] runs, else 100)")
    p.add_argument("--workers", metavar="W", type=int, default=os.cpu_count() or 1,
                   help="worker processes (default: the CPU count)")
    p.add_argument("--executor", choices=EXECUTORS, default="local",
                   help="local process pool (default) or Dask")
    p.add_argument("--scheduler", metavar="ADDR", help="address of a running Dask scheduler on 127.0.0.1")
    p.add_argument("--out", metavar="DIR", type=Path, help="campaign folder (default: out/mc-NAME)")
    p.add_argument("--seed", metavar="S", type=int, help="campaign seed (default: the file's [campaign] seed, else 0)")
    p.add_argument("--resume", action="store_true", help="continue the campaign stored in --out")
    p.add_argument("--quick", action="store_true", help="shortened closed loops, for tests and smoke runs")
    p.set_defaults(func=cmd_mc)
    return p


def _check_arguments(args: argparse.Namespace) -> None:
    for flag, value, least in (("--runs", args.runs, 1), ("--workers", args.workers, 1), ("--seed", args.seed, 0)):
        if value is not None and value < least:
            raise ValueError(f"{flag}: must be >= {least}, got {value}")
    if args.scheduler is not None:
        if args.executor != "dask":
            raise ValueError("--scheduler: needs --executor dask")
        check_loopback(args.scheduler)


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
    lines = str(exc).splitlines()
    print(f"chase: error: {lines[0] if lines else type(exc).__name__}", file=sys.stderr)
    return 2


def cmd_mc(args: argparse.Namespace) -> int:
    """Run ``chase mc``; 0 when the campaign completed, 2 for a user mistake, 1 if a worker died."""
    try:
        _check_arguments(args)
        path = resolve_path(args.name)
        # A bundled scenario travels by name, a file by absolute path (workers may run elsewhere).
        source = args.name if path.parent == data_dir() else str(path.resolve())
        _, campaign = read_scenario_file(source)
        spec = CampaignSpec.from_table(campaign)
        seed = spec.seed if args.seed is None else args.seed
        check_variants(source, spec, seed, args.quick)
    except (ValueError, OSError) as exc:
        return _fail(exc)
    out = args.out if args.out is not None else Path("out") / f"mc-{path.stem}"
    try:
        summary = run_campaign(source, spec, run_engine, out, runs=args.runs, seed=seed, executor=args.executor,
                               workers=args.workers, scheduler=args.scheduler, resume=args.resume,
                               quick=args.quick, preferred_histograms=MAIN_METRICS, unit=unit)
    except (CampaignError, OSError) as exc:
        return _fail(exc)
    except BrokenProcessPool as exc:
        print(f"chase: a worker process died ({exc}); the finished runs are in {out / 'runs.sqlite'}, "
              f"--resume continues", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"chase: interrupted; the finished runs are in {out / 'runs.sqlite'}, --resume continues",
              file=sys.stderr)
        return 130
    _print_summary(summary, out, MAIN_METRICS)
    for path in campaign_reports(out, summary):
        print(f"wrote {path}")
    return 0
