"""The break-away acceptance of a finished ``ch6-breakaway`` campaign (thesis 6.5, Algorithm 4).

``chase mc`` calls :func:`breakaway_report` after every campaign; it acts when
the runs carry the ``breakaway_*`` metrics of :mod:`chase.scenarios.analysis.ch6.metrics`
and writes, per variant, into the campaign folder:

- ``breakaway.json`` and ``breakaway.md``: the interception fraction (runs in
  which the assigned UAV came within ``intercept_radius`` of the break-away
  target before that target came within ``arrive_radius`` of the facility,
  over every successful run: a run without a detected break-away counts as
  no interception), the runs with a detection, the closest approach
  (``breakaway_min_dist``, m: median and largest) and the fraction of that
  time during which the other UAVs kept every remaining member of the cluster
  in view (``breakaway_frac_cluster_in_view``: mean and smallest over runs).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

from chase.scenarios.campaigns.columns import RunColumns
from chase.scenarios.campaigns.summary import write_json

_INTERCEPTED = "breakaway_intercepted"


def _figures(metrics: dict[str, Any], ok: int) -> dict[str, Any]:
    intercepted = metrics[_INTERCEPTED]
    n = int(intercepted["n"])
    hits = round(intercepted["mean"] * n) if n else 0
    view = metrics.get("breakaway_frac_cluster_in_view", {})
    gap = metrics.get("breakaway_min_dist", {})
    detected = metrics.get("breakaway_detected", {})
    return {
        "runs_ok": ok, "runs": n, "detected": round(detected["mean"] * detected["n"]) if detected.get("n") else 0,
        "intercepted": hits, "intercepted_fraction": hits / n if n else None,
        "min_dist_median_m": gap.get("median"), "min_dist_max_m": gap.get("max"),
        "cluster_in_view_mean": view.get("mean"), "cluster_in_view_min": view.get("min"),
    }


def _pair(a: Any, b: Any, spec: str) -> str:
    return "-" if a is None or b is None else f"{a:{spec}} / {b:{spec}}"


def _markdown(table: dict[str, dict[str, Any]]) -> str:
    lines = ["Break-away (thesis 6.5): interception = the assigned UAV within the intercept radius of the "
             "break-away target before it reaches the facility; cluster in view = fraction of that time the "
             "other UAVs see every remaining member.", "",
             "| variant | intercepted | detected | min distance median / max [m] | cluster in view mean / min |",
             "| --- | --- | --- | --- | --- |"]
    for variant, f in table.items():
        frac = "-" if f["intercepted_fraction"] is None else f"{100 * f['intercepted_fraction']:.0f} %"
        lines.append(f"| {variant} | {f['intercepted']} of {f['runs']} ({frac}) | {f['detected']} | "
                     f"{_pair(f['min_dist_median_m'], f['min_dist_max_m'], '.1f')} | "
                     f"{_pair(f['cluster_in_view_mean'], f['cluster_in_view_min'], '.3f')} |")
    return "\n".join(lines) + "\n"


def breakaway_report(out: Path, summary: dict[str, Any], columns: RunColumns | None = None) -> list[Path]:
    """Write ``breakaway.json`` and ``breakaway.md`` into ``out``; ``[]`` when the runs have no break-away metrics.

    Everything it reports is in the summary; ``columns``, the runs the other reports read, is not needed.
    """
    out = Path(out)
    table = {variant: _figures(entry["metrics"], entry["ok"]) for variant, entry in summary["variants"].items()
             if entry["metrics"].get(_INTERCEPTED, {}).get("n")}
    if not table:
        return []
    write_json(out / "breakaway.json", table)
    (out / "breakaway.md").write_text(_markdown(table))
    return [out / "breakaway.md", out / "breakaway.json"]
