"""Chapter extensions of a run's outputs: metrics and figures beyond the engine's generic ones.

``chase run`` (and ``chase compare``) add :func:`extra_metrics` to
``metrics.json`` and write :func:`extra_plots` beside the engine's figures;
``chase mc`` adds the metrics to every run and writes
:func:`campaign_reports` into the campaign folder when it has finished.
Each entry of :data:`METRICS` / :data:`PLOTS` / :data:`CAMPAIGN_REPORTS`
decides from the scenario (or the campaign's summary) what applies to it
(returning nothing otherwise); a chapter adds its own with one line.
"""
from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from .ch5_metrics import chapter5_metrics
from .ch5_plots import chapter5_plots
from .ch5_report import table_5_1_report
from .ch34_metrics import chapter_metrics
from .ch34_plots import chapter_plots
from .engine import ClosedLoopResult
from .mission_plots import mission_outputs
from .team_metrics import chapter6_metrics
from .team_plots import team_plots
from .team_report import breakaway_report

METRICS: tuple[Callable[[Any, ClosedLoopResult], dict[str, float | int | str]], ...] = (
    chapter_metrics, chapter5_metrics, chapter6_metrics)
PLOTS: tuple[Callable[[Any, ClosedLoopResult, Path], list[Path]], ...] = (
    chapter_plots, chapter5_plots, mission_outputs, team_plots)
CAMPAIGN_REPORTS: tuple[Callable[[Path, dict[str, Any]], list[Path]], ...] = (table_5_1_report, breakaway_report)


def extra_metrics(scenario: Any, result: ClosedLoopResult) -> dict[str, float | int | str]:
    """Every extension's metrics of ``result``, merged (later entries win on a clash)."""
    out: dict[str, float | int | str] = {}
    for metrics in METRICS:
        out.update(metrics(scenario, result))
    return out


def extra_plots(scenario: Any, result: ClosedLoopResult, folder: Path) -> list[Path]:
    """Write every extension's figures into ``folder``; returns their paths."""
    return [path for plots in PLOTS for path in plots(scenario, result, Path(folder))]


def campaign_reports(folder: Path, summary: dict[str, Any]) -> list[Path]:
    """Write every extension's report of the finished campaign in ``folder``; returns their paths."""
    return [path for report in CAMPAIGN_REPORTS for path in report(Path(folder), summary)]
