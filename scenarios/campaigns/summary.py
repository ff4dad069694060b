"""A finished campaign's files: ``runs.csv``, ``summary.json``, ``timing.json``, ``hist_<metric>.png``.

Everything is computed from the stored runs sorted by (variant, run index), never in completion
order, so ``summary.json`` is identical whatever the executor and the worker count. Wall-clock
quantities (the run's wall time, solver times) cannot be, so they are kept apart in
``timing.json``. Each file is written to a temporary name and renamed, so a reader never sees
a half-written one.
"""
from __future__ import annotations

import csv
import json
import logging
import os
import re
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from chase.scenarios.campaigns.columns import ABSENT, CHUNK, FLOAT, INT, STR, RunColumns
from chase.scenarios.campaigns.store import dumps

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


def _stats(values: Sequence[float] | np.ndarray) -> dict[str, float | int | None]:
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


def _metric_summary(columns: RunColumns, variant: str, metric: str) -> dict[str, Any]:
    """The counts of each value of a metric whose ok runs all give strings, else the statistics of its numbers."""
    runs = columns.variants[variant]
    column = runs.metrics.get(metric)
    if column is not None:
        kinds = column.kinds[runs.ok]
        present = int(np.count_nonzero(kinds != ABSENT))
        if present and present == np.count_nonzero(kinds == STR):
            words = [column.exact[i] for i in np.flatnonzero(runs.ok & (column.kinds == STR)).tolist()]
            counts: dict[str, int] = {}
            for v in words:
                counts[v] = counts.get(v, 0) + 1
            return {"n": present, "counts": dict(sorted(counts.items()))}
    return _stats(columns.values(variant, metric))


def paired_differences(columns: RunColumns, variant: str, reference: str, metric: str) -> np.ndarray:
    """``variant - reference`` of a metric over the run indices where both have a finite number, by index."""
    a_index, a = columns.numbers(reference, metric)
    b_index, b = columns.numbers(variant, metric)
    _, in_a, in_b = np.intersect1d(a_index, b_index, assume_unique=True, return_indices=True)
    return b[in_b] - a[in_a]


def summarise(columns: RunColumns, *, identity: dict[str, Any], runs: int) -> dict[str, Any]:
    """Per variant and metric: n, mean, std (sample), min, median, max; ok and failed counts.

    String metrics are summarised by the count of each value. With several variants, ``paired``
    gives, per metric, the statistics of ``variant - first variant`` over the run indices where
    both succeeded: the paired comparison that shared seeds make possible.
    """
    variants = list(columns.variants)
    names = [m for m in columns.names if not is_timing(m)]
    summary: dict[str, Any] = {**identity, "runs": runs, "variants": {}}
    for variant, mine in columns.variants.items():
        summary["variants"][variant] = {
            "ok": int(np.count_nonzero(mine.ok)),
            "failed": mine.size - int(np.count_nonzero(mine.ok)),
            "metrics": {m: _metric_summary(columns, variant, m) for m in names},
        }
    if len(variants) > 1:
        base = variants[0]
        summary["paired"] = {}
        for variant in variants[1:]:
            diffs = {}
            for m in names:
                d = paired_differences(columns, variant, base, m)
                if d.size:
                    diffs[m] = _stats(d)
            summary["paired"][f"{variant} - {base}"] = diffs
    return summary


def summarise_timing(columns: RunColumns) -> dict[str, Any]:
    """Per variant: statistics of each run's wall time (s) and of every timing metric."""
    names = [m for m in columns.names if is_timing(m)]
    return {variant: {"wall_time": _stats(runs.wall_time[runs.ok]),
                      **{m: _stats(columns.values(variant, m)) for m in names}}
            for variant, runs in columns.variants.items()}


def write_json(path: Path, data: dict[str, Any]) -> None:
    text = json.dumps(json.loads(dumps(data)), indent=2) + "\n"
    _atomic_write(path, lambda tmp: tmp.write_text(text))


def write_csv(path: Path, columns: RunColumns) -> None:
    """One row per run: identification, status, error, wall time, overrides (JSON), then every metric.

    Written :data:`~chase.scenarios.campaigns.columns.CHUNK` rows at a time straight to the file, so
    the text of a 60,000-row campaign is never held whole.
    """
    def write(tmp: Path) -> None:
        with tmp.open("w") as fh:
            writer = csv.writer(fh, lineterminator="\n")
            writer.writerow(["variant", "run_index", "seed", "status", "error", "wall_time", "overrides",
                             *columns.names])
            for variant, runs in columns.variants.items():
                for start in range(0, runs.size, CHUNK):
                    stop = min(start + CHUNK, runs.size)
                    n = stop - start
                    blank = [""] * n
                    cells = [[variant] * n, runs.index[start:stop].tolist(), runs.seed[start:stop].tolist(),
                             ["ok" if ok else "failed" for ok in runs.ok[start:stop].tolist()],
                             [runs.errors.get(i, "") for i in range(start, stop)],
                             [f"{w:.6g}" for w in runs.wall_time[start:stop].tolist()],
                             runs.overrides[start:stop],
                             *(blank if runs.metrics.get(m) is None else runs.metrics[m].cells(start, stop)
                               for m in columns.names)]
                    writer.writerows(zip(*cells))

    _atomic_write(path, write)


def default_histograms(columns: RunColumns, preferred: Sequence[str]) -> list[str]:
    """The numeric metrics to plot: ``preferred`` ones that exist, else the first few numeric ones."""
    def numeric(metric: str) -> bool:
        return any(np.any((c.kinds == INT) | (c.kinds == FLOAT))
                   for runs in columns.variants.values() if (c := runs.metrics.get(metric)) is not None)

    names = [m for m in columns.names if not is_timing(m) and numeric(m)]
    chosen = [m for m in preferred if m in names]
    return chosen or names[:MAX_DEFAULT_HISTOGRAMS]


def _file_name(metric: str) -> str:
    return "hist_" + re.sub(r"[^A-Za-z0-9_.-]+", "_", metric) + ".png"


def format_number(x: float) -> str:
    """A whole number for everyday magnitudes (no exponent), else four significant digits."""
    return f"{x:.0f}" if 1e3 <= abs(x) < 1e7 else f"{x:.4g}"


def plot_histogram(path: Path, columns: RunColumns, *, metric: str, title: str, unit: str = "") -> bool:
    """Histogram of one metric with the variants overlaid on shared bins, mean marked per variant.

    Returns whether there was anything to plot (a finite value of ``metric`` in some run).
    """
    variants = list(columns.variants)
    per_variant = {v: columns.values(v, metric) for v in variants}
    every = np.concatenate([*per_variant.values(), np.zeros(0)])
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
        if not x.size:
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


def write_report(out: Path, columns: RunColumns, *, identity: dict[str, Any], runs: int,
                 histograms: Sequence[str], preferred: Sequence[str] = (),
                 unit: Callable[[str], str | None] = lambda metric: None) -> dict[str, Any]:
    """Write ``runs.csv``, ``summary.json``, ``timing.json`` and the histograms into ``out``.

    ``columns`` holds the campaign's runs ``0 .. runs - 1`` of each variant, in the campaign's
    order (:meth:`~chase.scenarios.campaigns.columns.RunColumns.from_store`). Returns the summary.
    ``histograms`` empty: :func:`default_histograms` with ``preferred``. ``unit(metric)`` is a
    metric's SI unit (``"1"``: dimensionless; ``None``: not known), for the ``units`` map of
    ``summary.json`` (every metric it summarises) and the histograms' axes.
    """
    write_csv(out / "runs.csv", columns)
    summary = summarise(columns, identity=identity, runs=runs)
    summary["units"] = {m: unit(m) for m in columns.names if not is_timing(m)}
    write_json(out / "summary.json", summary)
    write_json(out / "timing.json", summarise_timing(columns))
    for metric in histograms or default_histograms(columns, preferred):
        u = unit(metric)
        drawn = plot_histogram(out / _file_name(metric), columns, metric=metric,
                               title=f"{Path(identity['scenario']).stem}: {metric} over {runs} runs",
                               unit="" if u in (None, "1") else u)
        if not drawn:
            log.warning("histogram of %r skipped: no run has a finite value of it", metric)
    return summary
