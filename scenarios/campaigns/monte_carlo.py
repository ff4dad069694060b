"""A Monte Carlo campaign of a scenario file, from its ``[campaign]`` table to its reports (``chase mc``).

:func:`monte_carlo` reads the scenario's ``[campaign]`` table (:mod:`chase.scenarios.config.campaign`),
checks every variant before any run starts, runs the seeded closed loops
(:func:`chase.scenarios.campaigns.task.run_engine`) on the chosen executor into ``out/runs.sqlite``,
and writes the summary, the histograms and the chapter reports
(:mod:`chase.scenarios.campaigns.reports`).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from chase.scenarios.analysis.metrics import unit
from chase.scenarios.campaigns.columns import RunColumns
from chase.scenarios.campaigns.reports import campaign_reports
from chase.scenarios.campaigns.runner import run_campaign
from chase.scenarios.campaigns.task import MAIN_METRICS, check_variants, read_scenario_file, run_engine
from chase.scenarios.config.campaign import CampaignSpec
from chase.scenarios.config.scenario import data_dir, resolve_path


@dataclass(frozen=True)
class CampaignPlan:
    """A campaign checked and ready to run: where its scenario comes from, its table and its seed."""

    source: str  # a bundled scenario's name, or a file's absolute path (workers may run elsewhere)
    spec: CampaignSpec
    seed: int
    quick: bool
    default_out: Path  # out/mc-NAME


def plan_campaign(name: str | Path, *, seed: int | None = None, quick: bool = False) -> CampaignPlan:
    """Read and check the campaign of scenario ``name`` (every variant validated); ``ValueError`` if it is wrong."""
    path = resolve_path(name)
    source = str(name) if path.parent == data_dir() else str(path.resolve())
    _, campaign = read_scenario_file(source)
    spec = CampaignSpec.from_table(campaign)
    seed = spec.seed if seed is None else seed
    check_variants(source, spec, seed, quick)
    return CampaignPlan(source, spec, seed, quick, Path("out") / f"mc-{path.stem}")


def monte_carlo(name: str | Path, out: str | Path | None = None, *, runs: int | None = None, seed: int | None = None,
                workers: int = 1, executor: str = "local", scheduler: str | None = None, resume: bool = False,
                quick: bool = False, progress: bool = False) -> tuple[dict[str, Any], list[Path]]:
    """Run the Monte Carlo campaign of scenario ``name`` into ``out`` (default ``out/mc-NAME``).

    Parameters
    ----------
    name : str or Path
        A bundled scenario with a ``[campaign]`` table, or a ``.toml`` file.
    out : str or Path, optional
        The campaign folder: ``runs.sqlite`` (one row per finished run), ``runs.csv``,
        ``summary.json``, ``timing.json``, ``hist_<metric>.png`` and the chapter reports.
    runs : int, optional
        Runs per variant (default: the table's ``runs``).
    seed : int, optional
        Campaign seed (default: the table's); each run's seed derives from it.
    workers, executor, scheduler
        Where the runs execute (:mod:`chase.scenarios.campaigns.executors`).
    resume : bool
        Continue the campaign stored in ``out``.
    quick : bool
        Shortened closed loops.
    progress : bool
        A progress bar of the runs on stderr (off by default).

    Returns
    -------
    summary : dict
        Per variant, the ok/failed counts and each metric's statistics.
    reports : list of Path
        The chapter reports written (Table 5.1, the break-away acceptance), if any.
    """
    return run_plan(plan_campaign(name, seed=seed, quick=quick), out, runs=runs, workers=workers, executor=executor,
                    scheduler=scheduler, resume=resume, progress=progress)


def run_plan(plan: CampaignPlan, out: str | Path | None = None, *, runs: int | None = None, workers: int = 1,
             executor: str = "local", scheduler: str | None = None, resume: bool = False,
             progress: bool = False) -> tuple[dict[str, Any], list[Path]]:
    """:func:`monte_carlo` of a campaign already planned (:func:`plan_campaign`)."""
    folder = Path(out) if out is not None else plan.default_out
    written: list[Path] = []

    def reports(campaign: Path, summary: dict[str, Any], columns: RunColumns) -> None:
        written.extend(campaign_reports(campaign, summary, columns))

    summary = run_campaign(plan.source, plan.spec, run_engine, folder, runs=runs, seed=plan.seed, executor=executor,
                           workers=workers, scheduler=scheduler, resume=resume, quick=plan.quick,
                           progress=progress, preferred_histograms=MAIN_METRICS, unit=unit, reports=reports)
    return summary, written
