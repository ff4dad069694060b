"""Table 7.1's comparison: controllers on the chapter 7 mission over one paired Monte Carlo campaign.

``run_comparison("ch7-compare", ["nmpc", "gradient"], out, runs=100)`` runs the
scenario's ``[campaign]`` (its randomised starts) with one variant per
controller instead of the file's variants, so run ``i`` of every controller
shares its seed and initial conditions (:mod:`chase.scenarios.campaigns.runner`). It writes,
besides the campaign's files (``runs.sqlite``, ``runs.csv``, ``summary.json``,
``timing.json`` and the histograms of Fig. 7.7, ``hist_<metric>.png``):

- ``comparison.md``: Table 7.1's analogue, our mean +- sample standard
  deviation beside the thesis' numbers, the better controller per metric, and
  a verdict that says plainly which did better on each metric;
- ``comparison.json``: the same as data, with per controller the runs, the
  missions completed and the runs stopped at the duration cap (``missions``)
  and each metric's mean over the NMPC's (``ratio_to_nmpc.<controller>.<metric>``),
  and both again over the runs whose mission every compared controller
  completed (``completed.stats``, ``completed.ratio_to_nmpc``: Table 7.1's times
  and paths are those of missions that neutralised all three);
- ``fig7_7_s_utot.png`` (Fig. 7.7): the UAV path length, one histogram per
  controller (the campaign's ``hist_s_utot.png`` overlays them);
- ``compare_trajectories.png`` and ``compare_axes.png`` (Fig. 7.6): each controller
  flown once on the scenario's nominal start, its track, distance and ``|u|``, then
  its position and acceleration per axis.

"Better" follows the thesis' reading (7.7): shorter paths ``s_utot``,
``s_qtot``, a larger ``eps_f``, a smaller ``d_rel``, a shorter ``t_tot`` and a
larger ``p_met``; for the extra rows more missions completed, fewer runs
stopped at the duration cap, fewer solver failures and faster solves. A difference counts only when the paired
difference over the shared runs is more than two standard errors from zero;
otherwise the verdict says neither did clearly better.

Controller names: ``nmpc``, ``gradient`` (receding horizon, the fair
comparison), ``gradient_open_loop`` (one plan per engagement) and ``sampling``
(random shooting); each is a set of ``--set`` overrides of ``[uav.controller]``,
so the scenario's controller table must use only the keys the three pursuers
share (:class:`chase.scenarios.pursuers.horizon.HorizonParams`).
"""
from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from chase.scenarios.analysis.metrics import label_unit, unit
from chase.scenarios.analysis.plots import TARGET_COLOURS, UAV_COLOURS, palette_colour, save_figure
from chase.scenarios.campaigns.runner import run_campaign
from chase.scenarios.campaigns.store import RunRecord, RunStore
from chase.scenarios.campaigns.task import check_variants, override_text, read_scenario_file, run_engine
from chase.scenarios.config.build import run_scenario
from chase.scenarios.config.campaign import CampaignSpec, Override
from chase.scenarios.config.overrides import parse_override
from chase.scenarios.config.scenario import scenario_from_table
from chase.scenarios.sim.engine import ClosedLoopResult

CONTROLLERS: Mapping[str, tuple[Override, ...]] = {
    "nmpc": (("uav.controller.type", "nmpc"),),
    "gradient": (("uav.controller.type", "gradient"),),
    "gradient_open_loop": (("uav.controller.type", "gradient"), ("uav.controller.mode", "open_loop")),
    "sampling": (("uav.controller.type", "random_shooting"),),
}
"""Controller name -> overrides of the scenario that select it."""

THESIS = {
    "nmpc": {"s_utot": 957.2, "s_qtot": 947.6, "eps_f": 0.65, "d_rel": 33.3, "t_tot": 101.0, "p_met": 0.49},
    "optimal": {"s_utot": 800.2, "s_qtot": 700.5, "eps_f": 0.80, "d_rel": 28.7, "t_tot": 85.0, "p_met": 0.65},
}
"""Table 7.1 (its d_utot, d_qtot are our s_utot, s_qtot); internally inconsistent, see mission_metrics."""

THESIS_ROW = {"nmpc": "nmpc", "gradient": "optimal", "gradient_open_loop": "optimal"}
"""Which thesis row each controller is set beside."""

TABLE_METRICS = (("s_utot", "lower"), ("s_qtot", "lower"), ("eps_f", "higher"), ("d_rel", "lower"),
                 ("t_tot", "lower"), ("p_met", "higher"))
"""The columns of Table 7.1 and which direction is better."""

EXTRA_METRICS = (("mission_complete", "higher"), ("duration_capped", "lower"),
                 ("targets_reached_facility", "lower"), ("target0.t_neutralised", "lower"),
                 ("target1.t_neutralised", "lower"), ("target2.t_neutralised", "lower"),
                 ("solver_failures", "lower"), ("fallbacks", "lower"),
                 ("solve_time_median", "lower"), ("solve_time_p90", "lower"), ("solve_time_max", "lower"),
                 ("solve_time_total", "lower"))
"""Further rows: the outcome (a completed mission, a run stopped at its duration cap), the neutralisation
times, the solver statistics (``solve_time_total``: a run's CPU time in all its solves, the thesis' "computation
time")."""

def controller_variants(names: Sequence[str]) -> tuple[tuple[str, tuple[Override, ...]], ...]:
    """The campaign variants of the named controllers (``ValueError`` naming an unknown or repeated one)."""
    if len(names) < 2:
        raise ValueError(f"--controllers: name at least two controllers, got {','.join(names) or 'none'}")
    for name in names:
        if name not in CONTROLLERS:
            raise ValueError(f"--controllers: unknown controller {name!r} (known: {', '.join(CONTROLLERS)})")
    if len(set(names)) != len(names):
        raise ValueError(f"--controllers: each controller once, got {','.join(names)}")
    return tuple((name, CONTROLLERS[name]) for name in names)


def _values(records: Sequence[RunRecord], variant: str, metric: str) -> dict[int, float]:
    out = {}
    for r in records:
        value = r.metrics.get(metric)
        if r.variant == variant and r.status == "ok" and isinstance(value, (int, float)) and math.isfinite(value):
            out[r.index] = float(value)
    return out


def _stats(values: Iterable[float]) -> dict[str, float | int | None]:
    x = np.asarray(list(values), dtype=float)
    return {"n": int(x.size), "mean": float(x.mean()) if x.size else None,
            "std": float(x.std(ddof=1)) if x.size > 1 else None}


MIN_PAIRS = 10
"""Paired runs below which no verdict is given: two standard errors of fewer pairs decide nothing."""


def paired_verdict(records: Sequence[RunRecord], a: str, b: str, metric: str, better: str) -> dict[str, Any]:
    """Which of controllers ``a``, ``b`` did better on ``metric`` over the runs both completed.

    Returns ``winner`` (``a``, ``b`` or ``None`` when the paired difference
    ``b - a`` is within two standard errors of zero, or there are fewer than :data:`MIN_PAIRS` pairs),
    the pair count ``n``, the mean difference and its standard error.
    """
    va, vb = _values(records, a, metric), _values(records, b, metric)
    common = sorted(va.keys() & vb.keys())
    d = np.array([vb[i] - va[i] for i in common])
    out: dict[str, Any] = {"metric": metric, "better": better, "n": len(common), "winner": None,
                           "mean_difference": float(d.mean()) if d.size else None, "standard_error": None}
    if d.size < 2:
        return out
    se = float(d.std(ddof=1) / math.sqrt(d.size))
    out["standard_error"] = se
    if d.size < MIN_PAIRS:
        return out
    mean = float(d.mean())
    if abs(mean) > 2.0 * se and mean != 0.0:
        b_higher = mean > 0
        out["winner"] = b if b_higher == (better == "higher") else a
    return out


MS = frozenset({"solve_time_median", "solve_time_p90", "solve_time_max", "solve_time_total"})
"""Metrics stored in s and shown in ms."""


def _number(x: float | None) -> str:
    if x is None:
        return "-"
    return f"{x:.0f}" if abs(x) >= 1e4 else f"{x:.4g}"


def _shown(metric: str, x: float | None) -> float | None:
    """``x`` in the unit the table shows ``metric`` in (solve times in ms)."""
    return None if x is None else 1e3 * x if metric in MS else x


def _cell(stats: Mapping[str, Any], metric: str = "") -> str:
    if not stats["n"]:
        return "-"
    spread = f" ± {_number(_shown(metric, stats['std']))}" if stats["std"] is not None else ""
    return f"{_number(_shown(metric, stats['mean']))}{spread}"


def _label(metric: str) -> str:
    u = "ms" if metric in MS else label_unit(metric)
    return f"{metric} [{u}]" if u else metric


def _sentence(v: Mapping[str, Any], means: Mapping[str, float | None], a: str, b: str) -> str:
    metric = v["metric"]
    u = f" {label_unit(metric)}" if label_unit(metric) else ""
    what = f"{'higher' if v['better'] == 'higher' else 'lower'} is better"
    shown = ", ".join(f"{c} {_number(means[c])}{u if means[c] is not None else ''}" for c in (a, b))
    if v["n"] < MIN_PAIRS:
        return f"- {metric} ({what}): no verdict on {v['n']} paired runs (it takes {MIN_PAIRS}); {shown}."
    diff = f"paired difference {b} - {a} = {_number(v['mean_difference'])} ± {_number(v['standard_error'])}{u} " \
           f"over {v['n']} runs"
    if v["winner"] is None:
        return f"- {metric} ({what}): neither did clearly better ({shown}; {diff}, within two standard errors)."
    return f"- {metric} ({what}): **{v['winner']} did better** ({shown}; {diff})."


@dataclasses.dataclass(frozen=True)
class Comparison:
    """What :func:`compare_records` found.

    Attributes
    ----------
    controllers : tuple of str
    stats : dict
        ``metric -> controller -> {n, mean, std}``.
    verdicts : list of dict
        :func:`paired_verdict` of every metric and controller pair.
    text : str
        ``comparison.md``.
    missions : dict
        ``controller -> {runs, completed, capped}`` (:func:`mission_counts`).
    completed_stats : dict
        As ``stats``, over the runs whose mission every compared controller completed (every target
        neutralised; run ``i`` of each shares its start).
    """

    controllers: tuple[str, ...]
    stats: dict[str, dict[str, dict[str, Any]]]
    verdicts: list[dict[str, Any]]
    text: str
    missions: dict[str, dict[str, int]] = dataclasses.field(default_factory=dict)
    completed_stats: dict[str, dict[str, dict[str, Any]]] = dataclasses.field(default_factory=dict)

    def ratio_to_nmpc(self, completed: bool = False) -> dict[str, dict[str, float]]:
        """``controller -> metric -> mean / nmpc's mean`` (a ratio below 1: a smaller mean than the NMPC's).

        Over every run, or with ``completed`` over the runs whose mission every controller completed
        (``completed_stats``).
        Only for the controllers other than ``nmpc`` when ``nmpc`` is compared, and the metrics whose two
        means are finite with the NMPC's non-zero.
        """
        return _ratios(self.completed_stats if completed else self.stats, self.controllers)

    def as_json(self) -> dict[str, Any]:
        """``comparison.json``: the statistics, verdicts, mission counts, ratios to the NMPC and the thesis."""
        return {"controllers": list(self.controllers), "stats": self.stats, "verdicts": self.verdicts,
                "missions": self.missions, "ratio_to_nmpc": self.ratio_to_nmpc(),
                "completed": {"stats": self.completed_stats, "ratio_to_nmpc": self.ratio_to_nmpc(completed=True)},
                "thesis": THESIS, "thesis_row": {c: THESIS_ROW.get(c) for c in self.controllers}}


def _ratios(stats: Mapping[str, Mapping[str, Mapping[str, Any]]],
            controllers: Sequence[str]) -> dict[str, dict[str, float]]:
    if "nmpc" not in controllers:
        return {}
    out: dict[str, dict[str, float]] = {}
    for c in controllers:
        if c != "nmpc":
            out[c] = {}
            for metric, by in stats.items():
                ref, mine = by["nmpc"]["mean"], by[c]["mean"]
                if ref is not None and mine is not None and ref != 0.0:
                    out[c][metric] = mine / ref
    return out


def mission_counts(records: Sequence[RunRecord], controllers: Sequence[str]) -> dict[str, dict[str, int]]:
    """Per controller: ``runs`` that ran (status ok), ``completed`` missions (every target neutralised,
    ``mission_complete`` 1) and runs ``capped`` (stopped at the scenario's duration, ``duration_capped`` 1)."""
    out = {}
    for c in controllers:
        mine = [r for r in records if r.variant == c and r.status == "ok"]
        out[c] = {"runs": len(mine), "completed": sum(r.metrics.get("mission_complete") == 1.0 for r in mine),
                  "capped": sum(r.metrics.get("duration_capped") == 1.0 for r in mine)}
    return out


def compare_records(records: Sequence[RunRecord], controllers: Sequence[str], *, scenario: str,
                    runs: int) -> Comparison:
    """Table 7.1's analogue and the verdicts from a campaign's runs (one variant per controller)."""
    controllers = tuple(controllers)
    metrics = TABLE_METRICS + EXTRA_METRICS
    stats = {m: {c: _stats(_values(records, c, m).values()) for c in controllers} for m, _ in metrics}
    pairs = [(a, b) for i, a in enumerate(controllers) for b in controllers[i + 1:]]
    verdicts = [paired_verdict(records, a, b, m, better) | {"a": a, "b": b} for m, better in metrics
                for a, b in pairs]
    missions = mission_counts(records, controllers)
    # The runs (shared starts) whose mission every compared controller completed: a paired comparison of
    # completed missions, not one of each controller's easiest starts.
    finished = [{r.index for r in records if r.variant == c and r.status == "ok"
                 and r.metrics.get("mission_complete") == 1.0} for c in controllers]
    common = set.intersection(*finished) if finished else set()
    done = [r for r in records if r.index in common]
    completed_stats = {m: {c: _stats(_values(done, c, m).values()) for c in controllers} for m, _ in metrics}
    head = ["metric", *[f"{c} (ours)" for c in controllers]]
    thesis_rows = sorted({THESIS_ROW[c] for c in controllers if c in THESIS_ROW}, key=list(THESIS).index)
    head += [f"{row} (thesis)" for row in thesis_rows] + ["better (ours)", "better (thesis)"]
    lines = [f"# {scenario}: {' vs '.join(controllers)} over {runs} paired runs",
             "", "Runs completed: " + ", ".join(f"{c} {missions[c]['runs']}" for c in controllers) + ". "
             "Missions completed (every target neutralised): "
             + ", ".join(f"{c} {missions[c]['completed']} of {missions[c]['runs']}" for c in controllers) + "; "
             "stopped at the duration cap: " + ", ".join(f"{c} {missions[c]['capped']}" for c in controllers) + ".",
             "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for metric, better in metrics:
        row = [_label(metric), *[_cell(stats[metric][c], metric) for c in controllers]]
        row += [_number(THESIS[t].get(metric)) if metric in THESIS[t] else "" for t in thesis_rows]
        mine = [v for v in verdicts if v["metric"] == metric]
        winners = {v["winner"] for v in mine if v["winner"] is not None}
        if mine and all(int(v["n"]) < MIN_PAIRS for v in mine):
            row.append(f"no verdict (under {MIN_PAIRS} pairs)")
        else:
            row.append(", ".join(sorted(winners)) if winners else "no clear difference")
        if metric in THESIS["nmpc"]:
            t_better = max(THESIS, key=lambda t: THESIS[t][metric] * (1 if better == "higher" else -1))
            row.append(t_better)
        else:
            row.append("")
        lines.append("| " + " | ".join(row) + " |")
    lines += ["", "Mean ± sample standard deviation over the runs where the metric is defined. The thesis' "
              "table is not internally consistent (its eps_f is not s_qtot / s_utot, and p_met follows from "
              "none of its columns); compare directions, not values. Solve times are CPU milliseconds per solve (the "
              f"median, 90th percentile and largest of each run, averaged over the runs; solve_time_total: a run's "
              f"CPU time in all its solves). No verdict on fewer than "
              f"{MIN_PAIRS} paired runs.",
              "", "Over the runs whose mission every controller completed (Table 7.1's paths and times are those "
              f"of missions that neutralised all three; {len(common)} runs): " + "; ".join(
                  f"{m} " + ", ".join(f"{c} {_cell(completed_stats[m][c], m)} (n = {completed_stats[m][c]['n']})"
                                      for c in controllers) for m, _ in TABLE_METRICS) + ".",
              "", "## Verdict", ""]
    table_names = {m for m, _ in TABLE_METRICS}
    for a, b in pairs:
        mine = [v for v in verdicts if v["a"] == a and v["b"] == b and v["metric"] in table_names]
        wins = {c: [v["metric"] for v in mine if v["winner"] == c] for c in (a, b)}
        ties = [v["metric"] for v in mine if v["winner"] is None]
        parts = [f"{c} did better on {len(w)} ({', '.join(w)})" if w else f"{c} did better on none" for c, w in
                 wins.items()]
        tied = f"neither on {len(ties)} ({', '.join(ties)})" if ties else "neither on none"
        lines.append(f"Overall, {a} vs {b} on Table 7.1's {len(mine)} metrics: {'; '.join(parts)}; {tied}.")
    lines.append("")
    for v in verdicts:
        means = {c: stats[v["metric"]][c]["mean"] for c in (v["a"], v["b"])}
        lines.append(_sentence(v, means, v["a"], v["b"]))
    return Comparison(controllers, stats, verdicts, "\n".join(lines) + "\n", missions, completed_stats)


def plot_compare_trajectories(results: Mapping[str, ClosedLoopResult], path: Path, title: str) -> Path:
    """Fig. 7.6: each controller's UAV track on the nominal start, its distance to the tracked target, ``|u|``."""
    fig = Figure(figsize=(12.0, 5.0), layout="constrained")
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    ax_d = fig.add_subplot(2, 2, 2)
    ax_u = fig.add_subplot(2, 2, 4, sharex=ax_d)
    for i, (name, r) in enumerate(results.items()):
        colour = palette_colour(UAV_COLOURS, i)
        style = ("-", "--", ":", "-.")[i % 4]  # the controllers may fly the same path: keep each visible
        ax3.plot(*r.uav_pos[:, 0].T, color=colour, lw=1.6, ls=style, label=f"UAV, {name}")
        for j, target in enumerate(r.target_names):
            inside = r.target_active[:, j]
            ax3.plot(*r.target_pos[inside, j].T, color=palette_colour(TARGET_COLOURS, j), lw=0.9,
                     ls="-" if i == 0 else "--", label=f"{target}, {name}" if i == 0 or j == 0 else None)
        tracked = r.extensions["mission"].tracked
        rows = np.arange(len(r.t))
        d = np.where(tracked >= 0, np.linalg.norm(r.uav_pos[:, 0] - r.target_pos[rows, np.maximum(tracked, 0)],
                                                   axis=1), np.nan)
        ax_d.plot(r.t, d, color=colour, lw=1.3, ls=style, label=name)
        ax_u.plot(r.t, np.linalg.norm(r.uav_acc[:, 0], axis=1), color=colour, lw=1.0, ls=style,
                  drawstyle="steps-post", label=name)
    ax3.set_xlabel("East [m]")
    ax3.set_ylabel("North [m]")
    ax3.set_zlabel("Up [m]")
    ax3.legend(fontsize=7, frameon=False, loc="upper left")
    ax_d.set_ylabel("distance to tracked [m]")
    ax_u.set_ylabel("|u| [m/s$^2$]")
    ax_u.set_xlabel("time [s]")
    for ax in (ax_d, ax_u):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, frameon=False)
    fig.suptitle(title)
    return save_figure(fig, path)


def plot_compare_axes(results: Mapping[str, ClosedLoopResult], path: Path, title: str) -> Path:
    """Fig. 7.6's histories: per axis, each controller's UAV position and applied acceleration on the nominal start."""
    fig = Figure(figsize=(11.0, 7.5), layout="constrained")
    axes = fig.subplots(3, 2, sharex=True)
    for i, (name, r) in enumerate(results.items()):
        colour, style = palette_colour(UAV_COLOURS, i), ("-", "--", ":", "-.")[i % 4]
        for a, axis in enumerate("xyz"):
            axes[a, 0].plot(r.t, r.uav_pos[:, 0, a], color=colour, lw=1.3, ls=style, label=name)
            axes[a, 1].plot(r.t, r.uav_acc[:, 0, a], color=colour, lw=1.0, ls=style, drawstyle="steps-post",
                            label=name)
            axes[a, 0].set_ylabel(f"{axis} [m]")
            axes[a, 1].set_ylabel(f"$u_{axis}$ [m/s$^2$]")
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8, frameon=False)
    axes[2, 0].set_xlabel("time [s]")
    axes[2, 1].set_xlabel("time [s]")
    axes[0, 0].set_title("UAV position", fontsize=9)
    axes[0, 1].set_title("applied acceleration", fontsize=9)
    fig.suptitle(f"{title}: position and control histories per axis (Fig. 7.6)")
    return save_figure(fig, path)


def plot_histogram_panels(records: Sequence[RunRecord], controllers: Sequence[str], metric: str,
                          path: Path, title: str) -> Path:
    """Fig. 7.7: one histogram of ``metric`` per controller, side by side on shared bins."""
    values = {c: list(_values(records, c, metric).values()) for c in controllers}
    every = np.concatenate([np.asarray(v, dtype=float) for v in values.values()] + [np.zeros(0)])
    lo, hi = (float(every.min()), float(every.max())) if every.size else (0.0, 1.0)
    edges = np.linspace(lo, hi if hi > lo else lo + 1.0, 16)
    fig = Figure(figsize=(4.5 * len(controllers), 3.8), layout="constrained")
    axes = fig.subplots(1, len(controllers), sharex=True, sharey=True, squeeze=False)[0]
    for i, (ax, c) in enumerate(zip(axes, controllers)):
        x = values[c]
        ax.hist(x, bins=edges, color=palette_colour(UAV_COLOURS, i), alpha=0.8)
        if x:
            ax.axvline(float(np.mean(x)), color="k", ls="--", lw=1.0)
        ax.set_title(f"({chr(97 + i)}) {c}: mean {_number(float(np.mean(x))) if x else '-'} (n = {len(x)})")
        ax.set_xlabel(_label(metric))
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("runs")
    fig.suptitle(title)
    return save_figure(fig, path)


def nominal_runs(source: str, variants: Sequence[tuple[str, tuple[Override, ...]]], *,
                 quick: bool) -> dict[str, ClosedLoopResult]:
    """Each variant flown once on the scenario's own start and seed (no randomisation)."""
    table, _ = read_scenario_file(source)
    return {name: run_scenario(scenario_from_table(table, [override_text(k, v) for k, v in overrides], quick=quick))
            for name, overrides in variants}


def is_mission_scenario(source: str) -> bool:
    """Whether the scenario file ``source`` has a ``[mission]``; ``False`` if unreadable (the caller says why)."""
    try:
        table, _ = read_scenario_file(source)
    except (ValueError, OSError):
        return False
    return "mission" in table


def run_comparison(source: str, controllers: Sequence[str], out: Path, *, runs: int | None = None,
                   seed: int | None = None, executor: str = "local", workers: int = 1, scheduler: str | None = None,
                   resume: bool = False, quick: bool = False, progress: bool = False,
                   overrides: Sequence[str] = ()) -> Comparison:
    """Run the paired campaign of ``controllers`` on scenario ``source`` and write the comparison.

    Parameters
    ----------
    source : str
        A scenario name or file with a ``[campaign]`` table (its ``randomise`` is used, its variants replaced).
    controllers : sequence of str
        Names from :data:`CONTROLLERS`, at least two.
    out : Path
        The campaign folder (see the module docstring for what it holds).
    runs, seed, executor, workers, scheduler, resume, quick, progress
        As for :func:`chase.scenarios.campaigns.runner.run_campaign`.
    overrides : sequence of str
        ``--set`` items applied to every run of every controller, after the controller's own.

    Raises
    ------
    ValueError
        An unknown controller, a scenario without a mission, or a variant the scenario rejects.
    """
    extra = tuple((key, value) for key, _, value in map(parse_override, overrides))
    variants = tuple((name, own + extra) for name, own in controller_variants(list(controllers)))
    table, campaign = read_scenario_file(source)
    if "mission" not in table:
        raise ValueError(f"{source}: has no [mission]; the chapter 7 comparison needs one")
    spec = CampaignSpec.from_table(campaign)
    histograms = tuple(dict.fromkeys((*spec.histograms, *(m for m, _ in TABLE_METRICS))))
    spec = dataclasses.replace(spec, variants=variants, histograms=histograms)
    seed = spec.seed if seed is None else seed
    check_variants(source, spec, seed, quick)
    out = Path(out)
    run_campaign(source, spec, run_engine, out, runs=runs, seed=seed, executor=executor, workers=workers,
                 scheduler=scheduler, resume=resume, quick=quick, progress=progress, unit=unit)
    with RunStore(out / "runs.sqlite") as store:
        records = [r for r in store.records() if r.index < (spec.runs if runs is None else runs)]
    comparison = compare_records(records, [name for name, _ in variants], scenario=Path(source).stem,
                                 runs=spec.runs if runs is None else runs)
    plot_histogram_panels(records, comparison.controllers, "s_utot", out / "fig7_7_s_utot.png",
                          f"{Path(source).stem}: UAV path length per controller (Fig. 7.7)")
    (out / "comparison.md").write_text(comparison.text)
    (out / "comparison.json").write_text(json.dumps(comparison.as_json(), indent=2, allow_nan=False) + "\n")
    nominal = nominal_runs(source, variants, quick=quick)
    plot_compare_trajectories(nominal, out / "compare_trajectories.png", f"{Path(source).stem}: nominal start")
    plot_compare_axes(nominal, out / "compare_axes.png", f"{Path(source).stem}: nominal start")
    return comparison
