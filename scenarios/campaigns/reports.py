"""Reports of a finished campaign beyond its summary: Table 5.1 and the break-away acceptance.

``chase mc`` writes :func:`campaign_reports` into the campaign folder when it has finished; each
entry of :data:`CAMPAIGN_REPORTS` decides from the summary whether it applies (returning no
paths otherwise) and reads the runs from the columns the summary was made of, so the store is
read once for the summary and every report. A chapter adds its report with one line.
"""
from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from chase.scenarios.campaigns.breakaway import breakaway_report
from chase.scenarios.campaigns.columns import RunColumns
from chase.scenarios.campaigns.table_5_1 import table_5_1_report

CampaignReport = Callable[[Path, dict[str, Any], RunColumns], list[Path]]
"""``report(folder, summary, columns) -> paths written``."""
CAMPAIGN_REPORTS: tuple[CampaignReport, ...] = (table_5_1_report, breakaway_report)


def campaign_reports(folder: Path, summary: dict[str, Any], columns: RunColumns) -> list[Path]:
    """Write every extension's report of the finished campaign in ``folder``; returns their paths.

    ``columns`` are the runs ``summary`` was computed from
    (:meth:`~chase.scenarios.campaigns.columns.RunColumns.from_store`).
    """
    return [path for report in CAMPAIGN_REPORTS for path in report(Path(folder), summary, columns)]
