"""Table 5.1 and Figs. 5.3-5.5 from a finished ``ch5-adaptive`` campaign (thesis 5.6-5.7).

``chase mc`` calls :func:`table_5_1_report` after every campaign; it acts
when the campaign's variants are named as ``ch5-adaptive``'s: ``original``
and at least one adaptive layer (``heuristic``, ``pd``), each optionally
with a ``_gust`` twin flown in the 5 s gust. It writes into the campaign
folder:

- ``table_5_1.md`` and ``table_5_1.json``: per variant the mean and sample
  standard deviation of the thesis' energy (``thesis_energy_mean``, J/kg per
  sample), score (``thesis_score``) and area (``dist_area``, m s) beside
  Table 5.1's numbers, and per adaptive layer its paired difference from the
  original flown in the same conditions (same runs, same seeds) with one of
  three verdicts against the thesis' direction (the adaptive algorithm has the
  lower energy, the higher score and the *larger* area, 175 vs 150 m s):
  *agrees* (significant and in the thesis' direction), *disagrees*
  (significant and against it) or *not significant* (whatever the sign).
  Significance is a two-sided paired t-test at the 5 % level
  (:data:`ALPHA`) on the per-run differences: the runs of two variants share
  their seeds and starts, so the pairs remove the start-to-start spread
  (:func:`paired`). Each comparison also holds ``p_thesis``, the one-sided
  p-value of the thesis' direction (:func:`p_thesis`), the number a claim
  judges: below ``ALPHA / 2`` exactly when the verdict is *agrees*, below
  0.5 exactly when the mean difference has the thesis' sign;
- ``fig_5_3_energy.png``, ``fig_5_4_score.png``: histograms of the energy and
  the score, one panel per controller (no wind), as the thesis' original vs
  adaptive panels;
- ``fig_5_5_area.png``: histograms of the area without (a) and with (b) the
  gust, the controllers overlaid.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from chase.scenarios.analysis.plots import save_figure
from chase.scenarios.campaigns.columns import RunColumns
from chase.scenarios.campaigns.summary import paired_differences, write_json

BASE = "original"
LAYERS = ("heuristic", "pd")
GUST = "_gust"
METRICS = (("thesis_energy_mean", "energy", "J/kg"), ("thesis_score", "score", ""), ("dist_area", "area", "m s"))
"""(metric, Table 5.1 column, unit)."""
THESIS = {"original": {"energy": 10.5, "score": 0.78, "area": 150.0},
          "adaptive": {"energy": 8.9, "score": 0.92, "area": 175.0}}
"""Table 5.1 (units not stated in the thesis)."""
ALPHA = 0.05
"""Two-sided level of the paired t-test that decides whether a difference is significant."""
VERDICTS = ("agrees", "disagrees", "not significant")


def _mean_std(x: Sequence[float] | np.ndarray) -> dict[str, float | int | None]:
    a = np.asarray(x, dtype=float)
    return {"n": int(a.size), "mean": float(a.mean()) if a.size else None,
            "std": float(a.std(ddof=1)) if a.size > 1 else None}


def paired_t(d: np.ndarray) -> tuple[float, float]:
    """The paired t statistic and its two-sided p-value for the per-run differences ``d`` (n >= 2).

    ``t = mean(d) / (std(d, ddof=1) / sqrt(n))`` on ``n - 1`` degrees of
    freedom (``scipy.stats.ttest_rel``'s test). Differences that are all
    equal give ``t = +-inf, p = 0`` when non-zero and ``t = 0, p = 1`` when
    zero, where ``ttest_rel`` returns NaN.
    """
    from scipy import stats  # the report's only SciPy use; reading a campaign needs none

    n, mean, sd = d.size, float(d.mean()), float(d.std(ddof=1))
    if sd == 0.0:
        return (math.copysign(math.inf, mean), 0.0) if mean != 0.0 else (0.0, 1.0)
    t = mean / (sd / math.sqrt(n))
    return t, float(2.0 * stats.t.sf(abs(t), n - 1))


def p_thesis(t: float, n: int, thesis_sign: float) -> float:
    """The one-sided p-value of the thesis' direction: ``P(T >= sign t)`` on ``n - 1`` degrees of freedom.

    Small when the paired difference lies significantly in the thesis' direction, near 1 when it
    lies against it, 0.5 at ``t = 0``; with the two-sided ``p`` of :func:`paired_t` it is ``p / 2``
    when the sign agrees and ``1 - p / 2`` when it does not.
    """
    from scipy import stats

    return float(stats.t.sf(math.copysign(1.0, thesis_sign) * t, n - 1))


def verdict(mean_diff: float | None, p: float | None, thesis_sign: float, alpha: float = ALPHA) -> str:
    """One of :data:`VERDICTS` for a paired mean difference ``adaptive - original`` and its p-value.

    *agrees* when ``p < alpha`` and the difference has the thesis' sign,
    *disagrees* when ``p < alpha`` and it has the other sign, *not
    significant* otherwise (also without a test: fewer than two pairs).
    """
    if mean_diff is None or p is None or not p < alpha or mean_diff == 0.0:
        return "not significant"
    return "agrees" if np.sign(mean_diff) == np.sign(thesis_sign) else "disagrees"


def paired(columns: RunColumns, variant: str, reference: str, metric: str, thesis_sign: float) -> dict[str, Any]:
    """``variant - reference`` over the runs both finished: mean, standard error, paired t-test, verdict.

    ``thesis_sign`` is the sign of Table 5.1's ``adaptive - original`` for
    the metric (-1 for the energy, +1 for the score and the area). With fewer
    than two pairs there is no test (``t``, ``p`` and, with none, ``mean_diff``
    are ``None``) and the verdict is *not significant*.
    """
    d = paired_differences(columns, variant, reference, metric)
    out: dict[str, Any] = {"n": int(d.size), "mean_diff": None, "se": None, "t": None, "p": None, "p_thesis": None}
    if d.size:
        out["mean_diff"] = float(d.mean())
        out["se"] = float(d.std(ddof=1) / math.sqrt(d.size)) if d.size > 1 else math.inf
    if d.size > 1:
        out["t"], out["p"] = paired_t(d)
        out["p_thesis"] = p_thesis(out["t"], d.size, thesis_sign)
    out["verdict"] = verdict(out["mean_diff"], out["p"], thesis_sign)
    return out


def applies(variants: Sequence[str]) -> bool:
    """Whether the variants are ``ch5-adaptive``'s (``original`` and an adaptive layer)."""
    return BASE in variants and any(layer in variants for layer in LAYERS)


def table_5_1(columns: RunColumns, variants: Sequence[str]) -> dict[str, Any]:
    """Table 5.1's analogue and the paired verdicts as data (see the module docstring)."""
    rows = {v: {column: {**_mean_std(columns.values(v, metric)), "metric": metric, "unit": unit}
                for metric, column, unit in METRICS} for v in variants}
    comparisons: dict[str, Any] = {}
    for v in variants:
        layer = v.removesuffix(GUST)
        reference = BASE + v[len(layer):]
        if layer not in LAYERS or reference not in variants:
            continue
        comparisons[v] = {"reference": reference}
        for metric, column, _ in METRICS:
            thesis_sign = float(np.sign(THESIS["adaptive"][column] - THESIS["original"][column]))
            comparisons[v][column] = paired(columns, v, reference, metric, thesis_sign)
    return {"thesis": THESIS, "rows": rows, "comparisons": comparisons}


def _cell(stats: dict[str, Any]) -> str:
    if stats["mean"] is None:
        return "-"
    spread = f" ± {stats['std']:.3g}" if stats["std"] is not None else ""
    return f"{stats['mean']:.4g}{spread}"


def table_markdown(table: dict[str, Any], runs: int) -> str:
    """``table_5_1.md``: the thesis' rows, ours, then one verdict line per adaptive layer and metric."""
    columns = [column for _, column, _ in METRICS]
    units = {column: unit for _, column, unit in METRICS}
    head = " | ".join(f"{c} [{units[c]}]" if units[c] else c for c in columns)
    lines = [f"# Table 5.1 analogue: {runs} paired Monte Carlo runs per variant", "",
             f"| algorithm | {head} | n |", "|---|" + "---|" * (len(columns) + 1)]
    for name, row in table["thesis"].items():
        lines.append(f"| thesis: {name} | " + " | ".join(f"{row[c]:g}" for c in columns) + " | 100 |")
    for variant, row in table["rows"].items():
        n = max(row[c]["n"] for c in columns)
        lines.append(f"| ours: {variant} | " + " | ".join(_cell(row[c]) for c in columns) + f" | {n} |")
    lines += ["", "Mean ± sample standard deviation over the runs. Energy: thesis (5.30)-(5.34) as read in "
              "`chase.scenarios.analysis.ch5.indices`, per sample; score: (5.35) averaged per step; area: the "
              "integral of the "
              "UAV-target distance (5.9). The thesis states no units.", "",
              "Paired differences (adaptive - original in the same conditions, same runs and seeds), mean ± "
              f"standard error, with a two-sided paired t-test at the {ALPHA:g} level: *agrees* (significant, in "
              "the thesis' direction: lower energy, higher score, larger area), *disagrees* (significant, against "
              "it) or *not significant* (whatever the sign).", ""]
    for variant, comparison in table["comparisons"].items():
        for column in columns:
            e = comparison[column]
            diff = "-" if e["mean_diff"] is None else f"{e['mean_diff']:+.4g} ± {e['se']:.2g}"
            test = "" if e["p"] is None else f", p = {e['p']:.2g}"
            lines.append(f"- {variant} vs {comparison['reference']}, {column}: {diff} (n = {e['n']}{test}): "
                         f"{e['verdict']}")
    return "\n".join(lines) + "\n"


def _histograms(path: Path, columns: RunColumns, panels: Sequence[tuple[str, Sequence[str]]],
                metric: str, label: str, title: str) -> Path:
    """One panel per ``(panel title, variants)``, shared bins, each variant's mean dashed."""
    every = np.concatenate([columns.values(v, metric) for _, vs in panels for v in vs] + [np.zeros(0)])
    edges = np.linspace(every.min(), every.max(), 16) if every.size and np.ptp(every) > 0 else 10
    fig = Figure(figsize=(4.2 * len(panels), 3.6), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(panels), sharey=True))
    for ax, (heading, variants) in zip(axes, panels):
        for k, variant in enumerate(variants):
            x = columns.values(variant, metric)
            if not x.size:
                continue
            colour = f"C{k}"
            ax.hist(x, bins=edges, histtype="stepfilled", alpha=0.25, color=colour)
            ax.hist(x, bins=edges, histtype="step", lw=1.5, color=colour,
                    label=f"{variant}: mean {np.mean(x):.4g} (n = {len(x)})")
            ax.axvline(float(np.mean(x)), color=colour, ls="--", lw=1.0)
        ax.set_title(heading)
        ax.set_xlabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, frameon=False)
    axes[0].set_ylabel("runs")
    axes[0].yaxis.set_major_locator(MaxNLocator(integer=True))
    fig.suptitle(title)
    return save_figure(fig, path)


def write_figures(out: Path, columns: RunColumns, variants: Sequence[str]) -> list[Path]:
    """Figs. 5.3-5.5 (see the module docstring) of the variants present."""
    calm = [v for v in (BASE, *LAYERS) if v in variants]
    gusty = [v + GUST for v in calm if v + GUST in variants]
    paths = [
        _histograms(out / "fig_5_3_energy.png", columns, [(v, [v]) for v in calm], "thesis_energy_mean",
                    "energy (5.30-5.34) per sample [J/kg]", "Fig. 5.3 analogue: energy, original vs adaptive"),
        _histograms(out / "fig_5_4_score.png", columns, [(v, [v]) for v in calm], "thesis_score",
                    "score (5.35)", "Fig. 5.4 analogue: score, original vs adaptive"),
    ]
    area_panels = [("(a) no wind", calm)] + ([("(b) 5 s gust", gusty)] if gusty else [])
    paths.append(_histograms(out / "fig_5_5_area.png", columns, area_panels, "dist_area",
                             "area under the relative distance [m s]", "Fig. 5.5 analogue: area without and with wind"))
    return paths


def table_5_1_report(out: Path, summary: dict[str, Any], columns: RunColumns) -> list[Path]:
    """Write the files of the module docstring into the campaign folder ``out``; ``[]`` when it does not apply.

    ``columns`` are the campaign's runs as its summary read them (the rows are not read again).
    """
    out = Path(out)
    variants = list(summary["variants"])
    if not applies(variants):
        return []
    table = table_5_1(columns, variants)
    write_json(out / "table_5_1.json", table)
    (out / "table_5_1.md").write_text(table_markdown(table, summary["runs"]))
    return [out / "table_5_1.md", out / "table_5_1.json", *write_figures(out, columns, variants)]
