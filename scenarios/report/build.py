"""``chase report``: every bundled scenario and campaign, written up beside the thesis.

``chase report [--quick] [--out DIR] [--runs N] [--only NAMES] [--jobs J]``
runs ``chase run`` on every scenario of ``chase list`` and, for every scenario
with a ``[campaign]`` table, its Monte Carlo campaign with ``--runs`` runs per
variant: ``chase mc``, or ``chase compare`` when the scenario is a chapter 7
mission whose variants are controllers of :data:`chase.scenarios.campaigns.table_7_1.CONTROLLERS`
(``ch7-compare``: NMPC against gradient optimal control, Table 7.1) (default 100, the thesis' count; 4 with
``--quick``, which also shortens every closed loop as ``chase run --quick``
does). The jobs are child processes (:mod:`chase.scenarios.report.jobs`), so a
failing scenario is reported as failed, with its error line, in its section
and the report completes. A twin (``twin_of`` in its file, e.g. a JSBSim aircraft flying a
thesis experiment) brings its original into the report when ``--only`` leaves it out.

``DIR`` (default ``out/report``) holds ``index.html`` and ``report.md`` (the
same document: one section per thesis experiment with our figures, our
metrics and solver statistics, the campaigns' tables beside the thesis'
numbers, the deviations from the thesis, the versions and the machine),
``report.json`` (every job's status and wall time), and the jobs' own
folders: ``runs/NAME`` (as ``chase run`` writes it), ``campaigns/NAME`` (as
``chase mc`` / ``chase compare`` write it) and ``logs/``. It is written into
a hidden sibling folder and renamed at the end.
"""
from __future__ import annotations

import datetime
import json
import math
import os
import re
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from chase.scenarios.analysis.output import check_out, staged_folder
from chase.scenarios.campaigns.table_7_1 import CONTROLLERS
from chase.scenarios.campaigns.task import read_scenario_file
from chase.scenarios.config.campaign import CampaignSpec
from chase.scenarios.config.claims import split_claims, split_twin
from chase.scenarios.config.scenario import resolve_path, scenario_names
from chase.scenarios.report.document import Entry, render_markdown
from chase.scenarios.report.html import html_page
from chase.scenarios.report.jobs import Job, JobResult, JobRunner

QUICK_RUNS = 4
FULL_RUNS = 100
_THESIS = re.compile(r"^\s*Thesis\s+(\d+(?:\.\d+)*(?:-\d+(?:\.\d+)*)?)")


def compared_controllers(spec: CampaignSpec) -> tuple[str, ...]:
    """The variants' names when each variant selects exactly the controller of that name, else ``()``."""
    chosen = all(v in CONTROLLERS and tuple(map(tuple, o)) == tuple(map(tuple, CONTROLLERS[v]))
                 for v, o in spec.variants)
    return tuple(v for v, _ in spec.variants) if chosen else ()


def is_file(source: str) -> bool:
    """Whether ``source`` names a scenario file rather than a bundled scenario (as ``resolve_path`` decides)."""
    return source.endswith(".toml") or "/" in source or "\\" in source


def describe(source: str) -> Entry:
    """What the report needs to know of a scenario before running it.

    Never raises: a file that cannot be read gives an entry without description or campaign, and its
    ``chase run`` job then fails with the reason.
    """
    name = Path(source).stem if is_file(source) else source
    try:
        table, campaign = read_scenario_file(source)
        spec = CampaignSpec.from_table(campaign) if campaign is not None else None
        claims = split_claims(table)
        twin = split_twin(table)
    except (ValueError, OSError):
        return Entry(source, name, "", "")
    description = str(table.get("description", "")).strip()
    match = _THESIS.match(description)
    duration = float(table.get("duration", 0.0))
    quick = min(duration, float(table.get("quick_duration", 20.0)))
    controllers = compared_controllers(spec) if spec is not None and "mission" in table else ()
    return Entry(source, name, description, match.group(1) if match else "", campaign=spec is not None,
                 controllers=controllers, variants=len(spec.variants) if spec is not None else 0,
                 histograms=spec.histograms if spec is not None else (), duration=duration, quick_duration=quick,
                 claims=claims, twin_of=twin)


def with_originals(entries: list[Entry]) -> list[Entry]:
    """``entries`` and, after them, the original of every twin among them that they leave out: a twin is judged
    beside its original."""
    names = {e.name for e in entries}
    return entries + [describe(t) for t in dict.fromkeys(e.twin_of for e in entries) if t and t not in names]


def plan(entries: list[Entry], *, quick: bool, runs: int, jobs: int) -> tuple[list[Job], list[Job]]:
    """The ``chase run`` jobs and the campaign jobs of ``entries``."""
    flag = ("--quick",) if quick else ()
    run_jobs = [Job("run", e.name, ("run", e.source, "--out", f"runs/{e.name}", *flag), f"runs/{e.name}", 1)
                for e in entries]
    campaigns = []
    for e in entries:
        if not e.campaign:
            continue
        out = f"campaigns/{e.name}"
        common = ("--runs", str(runs), "--workers", str(jobs), "--out", out, *flag)
        if e.controllers:
            argv = ("compare", e.source, "--controllers", ",".join(e.controllers), *common)
            campaigns.append(Job("compare", e.name, argv, out, runs * len(e.controllers)))
        else:
            campaigns.append(Job("mc", e.name, ("mc", e.source, *common), out, runs * max(e.variants, 1)))
    return run_jobs, campaigns


def check_report_out(out: Path) -> None:
    """Refuse an output folder that chase may not write: not empty and not a previous report (``ValueError``)."""
    check_out(out, "report")


def _job_json(result: JobResult) -> dict[str, Any]:
    r = result
    return {"kind": r.job.kind, "name": r.job.name, "ok": r.ok, "error": r.error, "out": r.job.out,
            "wall_time": r.wall_time, "cpu_time": r.cpu_time if math.isfinite(r.cpu_time) else None}


@dataclass(frozen=True)
class Report:
    """What :func:`write_report` produced: the folder and every job's outcome."""

    out: Path
    results: list
    wall_time: float

    @property
    def failed(self) -> list[str]:
        """``kind name`` of each failed job."""
        return [f"{r.job.kind} {r.job.name}" for r in self.results if not r.ok]


def write_report(out: Path, sources: list[str] | None = None, *, quick: bool = False, runs: int | None = None,
                 jobs: int | None = None, progress: bool = False) -> Report:
    """Run every job and write the report folder ``out`` (see the module docstring).

    Parameters
    ----------
    out : Path
        The report folder; replaced only if it is empty or holds a previous report.
    sources : list of str, optional
        Scenario names or ``.toml`` files; default every bundled scenario (``chase list``).
    quick : bool
        Shortened closed loops and :data:`QUICK_RUNS` runs per campaign variant.
    runs : int, optional
        Runs per campaign variant (default :data:`FULL_RUNS`, or :data:`QUICK_RUNS` with ``quick``).
    jobs : int, optional
        Closed loops at a time and workers per campaign (default: the CPU count).
    progress : bool
        Show the progress bar on stderr (off by default; ``chase report`` turns it on for a terminal or
        ``--progress``).

    Raises
    ------
    ValueError
        A bad ``out``, ``runs`` or ``jobs`` (one line); nothing is written.
    """
    out = Path(out)
    runs = (QUICK_RUNS if quick else FULL_RUNS) if runs is None else runs
    jobs = (os.cpu_count() or 1) if jobs is None else jobs
    for flag, value in (("--runs", runs), ("--jobs", jobs)):
        if value < 1:
            raise ValueError(f"{flag}: must be >= 1, got {value}")
    if sources is not None and not sources:
        raise ValueError("--only: names no scenario")
    chosen = sources if sources is not None else [n for n, _ in scenario_names()]
    # A name that is no scenario fails here, before the report folder is written; a file that names a broken
    # scenario is an experiment that failed, and the report shows it.
    for source in chosen:
        try:
            path = resolve_path(source)
        except ValueError as exc:
            raise ValueError(f"--only: {exc}") from None
        if not path.is_file():
            raise ValueError(f"--only: {source}: no such file")
    check_report_out(out)
    # Files by absolute path: the jobs run inside the report folder.
    entries = with_originals([describe(str(Path(s).resolve()) if is_file(s) else s) for s in chosen])
    run_jobs, campaign_jobs = plan(entries, quick=quick, runs=runs, jobs=jobs)
    started = datetime.datetime.now().astimezone()
    clock = time.perf_counter()
    with staged_folder(out, "report") as tmp:
        runner = JobRunner(tmp, jobs, progress)
        results = runner.run_all(run_jobs, campaign_jobs)
        wall = time.perf_counter() - clock
        command = " ".join(["chase report", *(["--quick"] if quick else []), f"--runs {runs}",
                                       f"--jobs {jobs}", *([f"--only {','.join(sources)}"] if sources else [])])
        settings = {"command": command, "quick": quick, "runs": runs, "jobs": jobs,
                    "started": started.isoformat(timespec="seconds"), "wall_time": wall}
        markdown = render_markdown(tmp, entries, results, settings)
        (tmp / "report.md").write_text(markdown)
        (tmp / "index.html").write_text(html_page("chase reproduction report", markdown))
        (tmp / "report.json").write_text(json.dumps({**settings, "jobs_run": [_job_json(r) for r in results]},
                                                    indent=2, allow_nan=False) + "\n")
    return Report(out, results, wall)
