"""Chapter extensions of a run's outputs: metrics and figures beyond the engine's generic ones.

``chase run`` (and ``chase compare``) add :func:`extra_metrics` to
``metrics.json`` (:func:`run_metrics` is both) and write :func:`extra_plots` beside the engine's figures;
``chase mc`` adds the metrics to every run (a campaign's own reports are
:mod:`chase.scenarios.campaigns.reports`). Each entry of :data:`METRICS` / :data:`PLOTS`
decides from the scenario what applies to it
(returning nothing otherwise); a chapter adds its own with one line.
"""
from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from chase.scenarios.analysis.ch3_4.metrics import chapter_metrics
from chase.scenarios.analysis.ch3_4.plots import chapter_plots
from chase.scenarios.analysis.ch5.metrics import chapter5_metrics
from chase.scenarios.analysis.ch5.plots import chapter5_plots
from chase.scenarios.analysis.ch6.metrics import chapter6_metrics
from chase.scenarios.analysis.ch6.plots import team_plots
from chase.scenarios.analysis.ch7.plots import mission_outputs
from chase.scenarios.analysis.ch7.run_files import chapter7_metrics
from chase.scenarios.analysis.fdm.metrics import airframe_metrics
from chase.scenarios.analysis.fdm.plots import airframe_plots
from chase.scenarios.analysis.metrics import compute_metrics
from chase.scenarios.sim.engine import ClosedLoopResult

METRICS: tuple[Callable[[Any, ClosedLoopResult], Mapping[str, float | int | str]], ...] = (
    chapter7_metrics, chapter_metrics, chapter5_metrics, chapter6_metrics, airframe_metrics)
PLOTS: tuple[Callable[[Any, ClosedLoopResult, Path], list[Path]], ...] = (
    chapter_plots, chapter5_plots, mission_outputs, team_plots, airframe_plots)


def extra_metrics(scenario: Any, result: ClosedLoopResult) -> dict[str, float | int | str]:
    """Every extension's metrics of ``result``, merged (later entries win on a clash)."""
    out: dict[str, float | int | str] = {}
    for metrics in METRICS:
        out.update(metrics(scenario, result))
    return out


def run_metrics(scenario: Any, result: ClosedLoopResult) -> dict[str, float | int | str]:
    """Everything ``metrics.json`` holds: the generic metrics, then every extension's (which win on a clash)."""
    independent = scenario.events.collision_radius is None  # UAVs of separate engagements (ch4-fpa-options)
    return {**compute_metrics(result, scenario.metrics, uav_separation=not independent),
            **extra_metrics(scenario, result)}


def extra_plots(scenario: Any, result: ClosedLoopResult, folder: Path) -> list[Path]:
    """Write every extension's figures into ``folder``; returns their paths."""
    return [path for plots in PLOTS for path in plots(scenario, result, Path(folder))]
