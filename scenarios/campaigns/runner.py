"""Monte Carlo campaigns (``chase mc``): many seeded closed loops, stored as they finish.

A campaign runs ``runs`` seeded closed loops of one scenario for every variant of its
``[campaign]`` table (:mod:`chase.scenarios.config.campaign`), on an executor of
:mod:`chase.scenarios.campaigns.executors`, and commits each finished run to ``DIR/runs.sqlite``
(:mod:`chase.scenarios.campaigns.store`) before writing ``runs.csv``, ``summary.json``, ``timing.json`` and the
histograms (:mod:`chase.scenarios.campaigns.summary`). This is the thesis' evaluation protocol (5.7, 7.6.2: 100
runs with randomised initial conditions, original vs adaptive, NMPC vs gradient optimal
control) with the runs paired: run ``i`` of every variant shares its seed and initial conditions.
"""
from __future__ import annotations

import json
import logging
import math
import sys
import time
from collections.abc import Callable, Mapping, Set
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from chase.scenarios.campaigns.columns import RunColumns
from chase.scenarios.campaigns.executors import check_executor, run_tasks
from chase.scenarios.campaigns.store import CampaignError, RunRecord, RunStore, dumps
from chase.scenarios.campaigns.summary import write_report
from chase.scenarios.config.campaign import CampaignSpec, Override, run_seed, run_seed_sequences, sample_overrides

log = logging.getLogger(__name__)

Metrics = Mapping[str, int | float | str]
Runner = Callable[[str, tuple[Override, ...], int, bool], Metrics]
"""``runner(scenario, overrides, seed, quick) -> metrics``: one closed loop; raises on a bad run."""


@dataclass(frozen=True)
class RunTask:
    """Everything a worker needs for one run; picklable, so it travels to any executor."""

    runner: Runner
    scenario: str
    variant: str
    index: int
    seed: int
    overrides: tuple[Override, ...]
    quick: bool


def _metric_value(name: str, value: Any) -> int | float | str | None:
    """A metric as stored: integers (and 0/1 flags) stay integers, so ``runs.csv`` writes ``200``, not ``200.0``;
    a non-finite number is ``None`` (an empty cell)."""
    if isinstance(value, str):
        return value
    if isinstance(value, (bool, np.bool_, int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        x = float(value)
        return x if math.isfinite(x) else None
    raise TypeError(f"metric {name!r}: must be a number or a string, got {type(value).__name__}")


def execute_task(task: RunTask) -> RunRecord:
    """Run one closed loop; any exception becomes a failed record carrying its text.

    Top-level so the spawn-context pool and Dask workers can import it.
    """
    start = time.perf_counter()
    try:
        raw = task.runner(task.scenario, task.overrides, task.seed, task.quick)
        metrics = {str(k): _metric_value(str(k), v) for k, v in raw.items()}
        status, error = "ok", None
    except Exception as exc:  # a failed run is data, the campaign goes on
        metrics, status, error = {}, "failed", f"{type(exc).__name__}: {exc}"
    return RunRecord(task.variant, task.index, task.seed, status, error, task.overrides, metrics,
                     time.perf_counter() - start)


class RunsLost(RuntimeError):
    """Runs the executor lost (Dask ``KilledWorker``): not stored, so ``--resume`` runs them.

    A lost run says nothing about the closed loop (its workers died: out of memory, a killed
    node), so it is not stored as failed, which would make it part of the statistics and hide
    it from ``--resume``. The campaign finishes the other runs first.
    """

    def __init__(self, lost: list[tuple[str, int, str]], store: Path) -> None:
        self.lost, self.store = lost, store
        variant, index, error = lost[0]
        super().__init__(f"{len(lost)} run(s) lost by the executor, e.g. {variant}/{index} ({error}); the finished "
                         f"runs are in {store}, --resume runs the lost ones")


def plan_tasks(runner: Runner, scenario: str, spec: CampaignSpec, *, runs: int, seed: int, quick: bool,
               skip: Set[tuple[str, int]] = frozenset()) -> list[RunTask]:
    """Tasks index-major (run 0 of every variant, then run 1, ...) so a partial campaign holds pairs.

    Run ``i`` gets the seed and initial conditions of ``SeedSequence(seed).spawn(runs)[i]`` for
    every variant; the variant's overrides follow the sampled ones, so a variant may pin a key.
    """
    tasks = []
    for index, sequence in enumerate(run_seed_sequences(seed, runs)):
        sampled = sample_overrides(spec, sequence)
        for variant, overrides in spec.variants:
            if (variant, index) not in skip:
                tasks.append(RunTask(runner, scenario, variant, index, run_seed(sequence),
                                     sampled + overrides, quick))
    return tasks


def _identity(runner: Runner, scenario: str, spec: CampaignSpec, seed: int, quick: bool) -> dict[str, Any]:
    identity = {"scenario": scenario, "runner": f"{runner.__module__}.{runner.__qualname__}", "seed": seed,
                "quick": quick, **spec.describe()}
    return json.loads(dumps(identity))  # as stored (NaN as null), so a resume compares like with like


def _open_store(out: Path, identity: dict[str, Any], resume: bool) -> RunStore:
    path = out / "runs.sqlite"
    if out.exists() and not out.is_dir():
        raise CampaignError(f"--out {out}: exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not path.exists():
        raise CampaignError(f"--out {out}: exists and does not hold a chase campaign; choose another folder")
    store = RunStore(path)
    stored = store.identity()
    if stored is None:
        store.set_identity(identity)
    elif not resume:
        store.close()
        raise CampaignError(f"{path}: already holds a campaign; pass --resume to continue it or choose another --out")
    elif stored != identity:
        store.close()
        key = next(k for k in sorted(identity.keys() | stored.keys()) if identity.get(k) != stored.get(k))
        raise CampaignError(f"--resume: {path} holds a different campaign ({key}: stored {stored.get(key)!r},"
                            f" requested {identity.get(key)!r})")
    return store


def _remove_empty_store(out: Path, fresh_out: bool) -> None:
    """Delete the run-less store this call created (and its folder, if this call created that too)."""
    for suffix in ("", "-wal", "-shm", "-journal"):
        (out / f"runs.sqlite{suffix}").unlink(missing_ok=True)
    if fresh_out and out.is_dir() and not any(out.iterdir()):
        out.rmdir()


def run_campaign(
    scenario: str,
    spec: CampaignSpec,
    runner: Runner,
    out: Path,
    *,
    runs: int | None = None,
    seed: int | None = None,
    executor: str = "local",
    workers: int = 1,
    scheduler: str | None = None,
    resume: bool = False,
    quick: bool = False,
    progress: bool = False,
    preferred_histograms: tuple[str, ...] = (),
    unit: Callable[[str], str | None] = lambda metric: None,
    reports: Callable[[Path, dict[str, Any], RunColumns], object] | None = None,
) -> dict[str, Any]:
    """Run (or resume) a campaign and write its files; return the summary.

    Parameters
    ----------
    scenario : str
        Scenario name or file, handed to ``runner`` unchanged.
    spec : CampaignSpec
        Randomised initial conditions, variants and defaults.
    runner : callable
        Top-level ``runner(scenario, overrides, seed, quick) -> metrics``.
    out : pathlib.Path
        Campaign folder: ``runs.sqlite``, ``runs.csv``, ``summary.json``, ``timing.json``, ``hist_*.png``.
    runs, seed : int, optional
        Override ``spec.runs`` and ``spec.seed``. A resumed campaign may ask for more runs.
    executor, workers, scheduler
        See :func:`chase.scenarios.campaigns.executors.run_tasks`.
    resume : bool
        Continue the campaign stored in ``out``: (variant, index) pairs already stored are skipped.
    quick : bool
        Shortened closed loops (``--quick``).
    progress : bool
        Show a progress bar of the runs on stderr (off by default: ``chase mc`` and ``chase compare`` turn it on
        for a terminal or ``--progress``).
    preferred_histograms : tuple of str
        Metrics to plot when the spec names none.
    unit : callable
        ``unit(metric)``, its SI unit (``"1"``: dimensionless, ``None``: not known), for the ``units`` map of
        ``summary.json`` and the histogram axes.
    reports : callable, optional
        ``reports(out, summary, columns)``, called once the summary is written, with the runs it was
        computed from (the chapter reports, :func:`chase.scenarios.campaigns.reports.campaign_reports`):
        the store is read once for both.

    Raises
    ------
    ValueError
        A bad executor or scheduler address, or Dask asked for without ``distributed``: before
        anything is written. :class:`CampaignError` for the folder and its store.
    RunsLost
        The executor lost runs (their workers died); every other run is stored, ``resume``
        completes the campaign.
    """
    runs = spec.runs if runs is None else runs
    seed = spec.seed if seed is None else seed
    scheduler = check_executor(executor, scheduler)  # before the store exists: a bad choice writes nothing
    identity = _identity(runner, scenario, spec, seed, quick)
    # A campaign that stops before its first run (a scheduler that does not answer, Ctrl-C) leaves no store
    # behind: an empty one would make the same command ask for --resume.
    fresh_out, fresh_store = not out.exists(), not (out / "runs.sqlite").exists()
    stored = 0
    try:
        with _open_store(out, identity, resume) as store:
            tasks = plan_tasks(runner, scenario, spec, runs=runs, seed=seed, quick=quick, skip=store.done())
            total = runs * len(spec.variants)
            log.info("campaign %s: %d of %d runs to do in %s", scenario, len(tasks), total, out)
            lost: list[tuple[str, int, str]] = []
            with tqdm(total=total, initial=total - len(tasks), disable=not progress, unit="run",
                      desc=f"mc {scenario}", file=sys.stderr) as bar:
                for task, outcome in run_tasks(execute_task, tasks, executor=executor, workers=workers,
                                               scheduler=scheduler):
                    if not isinstance(outcome, RunRecord):
                        # KilledWorker's text is a paragraph with a link; its first sentence says what happened
                        text = (str(outcome).splitlines() or [""])[0].split(". ")[0]
                        lost.append((task.variant, task.index, f"{type(outcome).__name__}: {text}"))
                        continue
                    store.add(outcome)
                    stored += 1
                    if outcome.status == "failed":
                        log.info("run %s/%d failed: %s", outcome.variant, outcome.index, outcome.error)
                    bar.update()
            if lost:
                raise RunsLost(lost, store.path)
            columns = RunColumns.from_store(store, spec.variant_names(), runs)
    except BaseException:
        if fresh_store and stored == 0:
            _remove_empty_store(out, fresh_out)
        raise
    failed = sum(v.size - int(np.count_nonzero(v.ok)) for v in columns.variants.values())
    if failed:
        log.warning("%d of %d runs failed; their errors are in %s", failed, total, out / "runs.csv")
    summary = write_report(out, columns, identity=identity, runs=runs, histograms=spec.histograms,
                           preferred=preferred_histograms, unit=unit)
    if reports is not None:
        reports(out, summary, columns)
    return summary
