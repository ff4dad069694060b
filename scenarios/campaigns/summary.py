"""A finished campaign's files: ``runs.csv``, ``summary.json``, ``timing.json``, ``hist_<metric>.png``.

Everything is computed from the stored runs sorted by (variant, run index), never in completion
order, so ``summary.json`` is identical whatever the executor and the worker count. Wall-clock
quantities (the run's wall time, solver times) cannot be, so they are kept apart in
``timing.json``. Each file is written to a temporary name and renamed, so a reader never sees
a half-written one.
"""
from __future__ import annotations

import csv
import io
import json
import logging
import math
import os
import re
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, TypeGuard

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from chase.scenarios.campaigns.store import RunRecord, dumps

log = logging.getLogger(__name__)

MAX_DEFAULT_HISTOGRAMS = 6
_TIMING = re.compile(r"(^|\.)(solve_time|cpu_time|wall_time)")


def is_timing(metric: str) -> bool:
    """Whether a metric measures wall-clock or CPU time (so it differs between identical runs)."""
    return _TIMING.search(metric) is not None


def _atomic_write(path: Path, write: Any) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    write(tmp)
    os.replace(tmp, path)


def _numeric(value: Any) -> TypeGuard[float]:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def metric_names(records: Sequence[RunRecord]) -> list[str]:
    """Metric names in first-seen order over the sorted successful runs."""
    names: dict[str, None] = {}
    for record in records:
        names.update(dict.fromkeys(record.metrics))
    return list(names)


def _values(records: Sequence[RunRecord], variant: str, metric: str) -> dict[int, float]:
    """Run index -> finite value of one numeric metric for one variant's successful runs."""
    out = {}
    for r in records:
        value = r.metrics.get(metric)
        if r.variant == variant and r.status == "ok" and _numeric(value) and math.isfinite(value):
            out[r.index] = float(value)
    return out


def _stats(values: Sequence[float]) -> dict[str, float | int | None]:
    x = np.asarray(values, dtype=float)
    if x.size == 0:
        return {"n": 0, "mean": None, "std": None, "min": None, "median": None, "max": None}
    return {
        "n": int(x.size),
        "mean": float(np.mean(x)),
        "std": float(np.std(x, ddof=1)) if x.size > 1 else None,  # sample std over runs
        "min": float(np.min(x)),
        "median": float(np.median(x)),
        "max": float(np.max(x)),
    }


def _metric_summary(records: Sequence[RunRecord], variant: str, metric: str) -> dict[str, Any]:
    raw = [r.metrics.get(metric) for r in records if r.variant == variant and r.status == "ok"]
    present = [v for v in raw if v is not None]
    words = [v for v in present if isinstance(v, str)]
    if present and len(words) == len(present):
        counts: dict[str, int] = {}
        for v in words:
            counts[v] = counts.get(v, 0) + 1
        return {"n": len(present), "counts": dict(sorted(counts.items()))}
    return _stats(list(_values(records, variant, metric).values()))


def summarise(records: Sequence[RunRecord], *, variants: Sequence[str], identity: dict[str, Any],
              runs: int) -> dict[str, Any]:
    """Per variant and metric: n, mean, std (sample), min, median, max; ok and failed counts.

    String metrics are summarised by the count of each value. With several variants, ``paired``
    gives, per metric, the statistics of ``variant - first variant`` over the run indices where
    both succeeded: the paired comparison that shared seeds make possible.
    """
    names = [m for m in metric_names(records) if not is_timing(m)]
    summary: dict[str, Any] = {**identity, "runs": runs, "variants": {}}
    for variant in variants:
        mine = [r for r in records if r.variant == variant]
        summary["variants"][variant] = {
            "ok": sum(r.status == "ok" for r in mine),
            "failed": sum(r.status == "failed" for r in mine),
            "metrics": {m: _metric_summary(records, variant, m) for m in names},
        }
    if len(variants) > 1:
        base = variants[0]
        summary["paired"] = {}
        for variant in variants[1:]:
            diffs = {}
            for m in names:
                a, b = _values(records, base, m), _values(records, variant, m)
                common = sorted(a.keys() & b.keys())
                if common:
                    diffs[m] = _stats([b[i] - a[i] for i in common])
            summary["paired"][f"{variant} - {base}"] = diffs
    return summary


def summarise_timing(records: Sequence[RunRecord], *, variants: Sequence[str]) -> dict[str, Any]:
    """Per variant: statistics of each run's wall time (s) and of every timing metric."""
    names = [m for m in metric_names(records) if is_timing(m)]
    out: dict[str, Any] = {}
    for variant in variants:
        walls = [r.wall_time for r in records if r.variant == variant and r.status == "ok"]
        out[variant] = {"wall_time": _stats(walls),
                        **{m: _stats(list(_values(records, variant, m).values())) for m in names}}
    return out


def write_json(path: Path, data: dict[str, Any]) -> None:
    text = json.dumps(json.loads(dumps(data)), indent=2) + "\n"
    _atomic_write(path, lambda tmp: tmp.write_text(text))


def write_csv(path: Path, records: Sequence[RunRecord]) -> None:
    """One row per run: identification, status, error, wall time, overrides (JSON), then every metric."""
    names = metric_names(records)
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["variant", "run_index", "seed", "status", "error", "wall_time", "overrides", *names])
    for r in records:
        overrides = dumps({k: v for k, v in r.overrides})
        writer.writerow([r.variant, r.index, r.seed, r.status, r.error or "", f"{r.wall_time:.6g}", overrides,
                         *("" if r.metrics.get(m) is None else r.metrics[m] for m in names)])
    _atomic_write(path, lambda tmp: tmp.write_text(buf.getvalue()))


def default_histograms(records: Sequence[RunRecord], preferred: Sequence[str]) -> list[str]:
    """The numeric metrics to plot: ``preferred`` ones that exist, else the first few numeric ones."""
    names = [m for m in metric_names(records)
             if not is_timing(m) and any(_numeric(r.metrics.get(m)) for r in records)]
    chosen = [m for m in preferred if m in names]
    return chosen or names[:MAX_DEFAULT_HISTOGRAMS]


def _file_name(metric: str) -> str:
    return "hist_" + re.sub(r"[^A-Za-z0-9_.-]+", "_", metric) + ".png"


def format_number(x: float) -> str:
    """A whole number for everyday magnitudes (no exponent), else four significant digits."""
    return f"{x:.0f}" if 1e3 <= abs(x) < 1e7 else f"{x:.4g}"


def plot_histogram(path: Path, records: Sequence[RunRecord], *, metric: str, variants: Sequence[str],
                   title: str, unit: str = "") -> bool:
    """Histogram of one metric with the variants overlaid on shared bins, mean marked per variant.

    Returns whether there was anything to plot (a finite value of ``metric`` in some run).
    """
    per_variant = {v: list(_values(records, v, metric).values()) for v in variants}
    every = np.concatenate([np.asarray(x, dtype=float) for x in per_variant.values()] + [np.zeros(0)])
    if every.size == 0:
        return False
    lo, hi = float(every.min()), float(every.max())
    # The bin edges as a list, the type Axes.hist declares.
    if hi - lo <= 1e-12 * max(1.0, abs(hi)):
        half = 0.5 if lo == 0 else 0.01 * abs(lo)  # one narrow bin around the common value
        edges = [lo - half, lo + half]
    else:
        per = max(len(x) for x in per_variant.values())
        edges = np.linspace(lo, hi, int(np.clip(round(2 * per ** (1 / 3)), 5, 30)) + 1).tolist()  # Rice rule
    fig = Figure(figsize=(6.4, 4.0), layout="constrained")
    ax = fig.add_subplot()
    colours = [f"C{i % 10}" for i in range(len(variants))]
    for variant, colour in zip(variants, colours):
        x = per_variant[variant]
        if not x:
            continue
        mean = float(np.mean(x))
        spread = f" \u00b1 {format_number(float(np.std(x, ddof=1)))}" if len(x) > 1 else ""
        ax.hist(x, bins=edges, histtype="stepfilled", color=colour, alpha=0.22)
        ax.hist(x, bins=edges, histtype="step", color=colour, linewidth=1.6,
                label=f"{variant}: {format_number(mean)}{spread} (n = {len(x)})")
        ax.axvline(mean, color=colour, linestyle="--", linewidth=1.2)
    ax.set_xlabel(f"{metric} [{unit}]" if unit else metric)
    ax.set_ylabel("runs")
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_title(title)
    ax.grid(True, alpha=0.3, linewidth=0.6)
    ax.set_axisbelow(True)
    ax.legend(frameon=False, fontsize="small")
    ax.spines[["top", "right"]].set_visible(False)
    _atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=200, format="png"))
    return True


def write_report(out: Path, records: Sequence[RunRecord], *, variants: Sequence[str], identity: dict[str, Any],
                 runs: int, histograms: Sequence[str], preferred: Sequence[str] = (),
                 unit: Callable[[str], str | None] = lambda metric: None) -> dict[str, Any]:
    """Write ``runs.csv``, ``summary.json``, ``timing.json`` and the histograms into ``out``.

    Returns the summary. ``histograms`` empty: :func:`default_histograms` with ``preferred``.
    ``unit(metric)`` is a metric's SI unit (``"1"``: dimensionless; ``None``: not known), for the
    ``units`` map of ``summary.json`` (every metric it summarises) and the histograms' axes.
    """
    order = {v: i for i, v in enumerate(variants)}
    records = sorted((r for r in records if r.variant in order and r.index < runs),
                     key=lambda r: (order[r.variant], r.index))
    write_csv(out / "runs.csv", records)
    summary = summarise(records, variants=variants, identity=identity, runs=runs)
    summary["units"] = {m: unit(m) for m in metric_names(records) if not is_timing(m)}
    write_json(out / "summary.json", summary)
    write_json(out / "timing.json", summarise_timing(records, variants=variants))
    for metric in histograms or default_histograms(records, preferred):
        u = unit(metric)
        drawn = plot_histogram(out / _file_name(metric), records, metric=metric, variants=variants,
                               title=f"{Path(identity['scenario']).stem}: {metric} over {runs} runs",
                               unit="" if u in (None, "1") else u)
        if not drawn:
            log.warning("histogram of %r skipped: no run has a finite value of it", metric)
    return summary
