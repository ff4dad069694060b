"""``chase compare NAME --controllers A,B``: two controllers on the same scenario, side by side.

Each name is either a backend of the scenario's min-max trackers (``opti``,
``sampling``: every UAV's ``controller.backend`` is set to it) or a
controller type of :data:`chase.scenarios.config.registry.CONTROLLERS` (every UAV's
controller table is replaced by that type with its defaults). Each is run
``--runs`` times (seeds ``seed, seed + 1, ...``) and the closed-loop metrics
(the engine's and the chapter extensions') are averaged per controller.

When both names are tracker backends, one more run of ``A`` (its first seed)
solves every control update a second time with ``B`` on the same observation
(a shadow solver that does not fly): per step and UAV the two worst-case costs
``max_theta J`` at each backend's own control (the same exact function), the
gap ``J_B - J_A`` and both solve times. Written to ``DIR/steps.csv`` and
summarised in ``DIR/compare.json`` (with the averaged metrics) and
``DIR/compare.png``; the folder appears only when complete.
"""
from __future__ import annotations

import csv
import dataclasses
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from chase.ocp.nlp.solution import Solution
from chase.scenarios.analysis.extensions import run_metrics
from chase.scenarios.analysis.output import check_out, json_ready, staged_folder
from chase.scenarios.analysis.plots import UAV_COLOURS, palette_colour, save_figure
from chase.scenarios.config import registry
from chase.scenarios.config.build import build_loop
from chase.scenarios.config.scenario import Scenario, read_table, resolve_path, scenario_from_table
from chase.scenarios.pursuers.cooperative import CooperativePursuer
from chase.scenarios.pursuers.minmax import MinMaxPursuer, build_tracker
from chase.scenarios.pursuers.params import BACKENDS
from chase.scenarios.sim.engine import ClosedLoop, ClosedLoopResult, ProgressCallback
from chase.solvers.observation import Observation

BACKEND_CONTROLLERS = frozenset({"minmax", "cooperative"})
"""Controller types whose ``backend`` key picks the tracker backend (``opti`` or ``sampling``)."""
STEP_FIELDS = ("t", "uav", "cost_a", "cost_b", "gap", "rel_gap", "solve_time_a", "solve_time_b",
               "success_a", "success_b", "violation_a", "violation_b")


@dataclass(frozen=True)
class StepRecord:
    """One control update of one UAV solved by both backends (costs m^2, times s)."""

    t: float
    uav: int
    cost_a: float
    cost_b: float
    solve_time_a: float
    solve_time_b: float
    success_a: bool
    success_b: bool
    violation_a: float
    violation_b: float

    @property
    def gap(self) -> float:
        """``J_B - J_A``, m^2: positive when ``B`` found a worse (higher) worst case."""
        return self.cost_b - self.cost_a

    @property
    def rel_gap(self) -> float:
        """``(J_B - J_A) / |J_A|``."""
        return self.gap / abs(self.cost_a) if self.cost_a else math.nan

    def row(self) -> dict[str, Any]:
        """The CSV row."""
        return {k: getattr(self, k) for k in STEP_FIELDS}


class ShadowedPursuer:
    """A min-max pursuer that also solves each update with a second backend, without flying its answer."""

    def __init__(self, primary: MinMaxPursuer, backend: str, uav: int, records: list[StepRecord]) -> None:
        self.primary = primary
        self.plan_dt = primary.plan_dt
        self.uav = uav
        self.records = records
        self.shadow = build_tracker(primary.params, primary.model.params, backend)

    def solve(self, obs: Observation, time_limit: float | None = None) -> Solution:
        """The primary's solution; the shadow's is recorded beside it."""
        sol = self.primary.solve(obs, time_limit)
        inputs = self.primary.tracker_inputs(obs)
        if inputs is not None:
            other = self.shadow.solve(*inputs[1])
            self.records.append(StepRecord(
                obs.t, self.uav, float(sol.cost), float(other.cost),
                float(sol.extra.get("tracker_solve_time", sol.solve_time)), float(other.solve_time),
                bool(sol.success), bool(other.success), float(sol.extra.get("violation", math.nan)),
                float(other.extra.get("violation", math.nan))))
        return sol


class ShadowedCooperative:
    """A cooperative pursuer whose every update is solved again by a second backend on the same parameters.

    Both costs are the closed-form worst case of the same ``J_comb`` (dimensionless, thesis 6.3).
    """

    def __init__(self, primary: CooperativePursuer, backend: str, uav: int, records: list[StepRecord]) -> None:
        self.primary, self.backend, self.uav, self.records = primary, backend, uav, records
        self.plan_dt = primary.plan_dt

    def solve(self, obs: Observation, time_limit: float | None = None) -> Solution:
        """The primary's solution; the shadow's is recorded beside it."""
        sol = self.primary.solve(obs, time_limit)
        other = self.primary.resolve(self.backend)
        if other is not None:
            self.records.append(StepRecord(
                obs.t, self.uav, float(sol.cost), float(other.cost), float(sol.solve_time), float(other.solve_time),
                bool(sol.success), bool(other.success), float(sol.extra.get("violation", math.nan)),
                float(other.extra.get("violation", math.nan))))
        return sol


def controller_overrides(name: str, scenario: Scenario) -> list[str]:
    """The ``--set`` items that make every UAV of ``scenario`` use controller ``name``."""
    if name in BACKENDS:
        others = sorted({u.controller.type for u in scenario.uav} - BACKEND_CONTROLLERS)
        if others:
            raise ValueError(f"--controllers {name}: a tracker backend, but the scenario's UAVs also use {others}")
        return [f"uav.controller.backend={name}"]
    if name in registry.CONTROLLERS:
        return [f'uav.controller={{type = "{name}"}}']
    known = ", ".join([*BACKENDS, *sorted(registry.CONTROLLERS)])
    raise ValueError(f"--controllers: unknown controller {name!r} (known: {known})")


def _table(source: str) -> dict[str, Any]:
    return read_table(resolve_path(source))


def _mean_metrics(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Per key: the mean of the numbers over runs (NaN-aware), or the first run's string."""
    out: dict[str, Any] = {}
    for key in runs[0]:
        values = [r.get(key) for r in runs]
        numbers = [float(v) for v in values if isinstance(v, (int, float)) and not isinstance(v, bool)]
        if len(numbers) == len(values):
            finite = [v for v in numbers if math.isfinite(v)]
            out[key] = float(np.mean(finite)) if finite else math.nan
        else:
            out[key] = values[0]
    return out


def step_summary(records: list[StepRecord]) -> dict[str, float]:
    """Statistics of the per-step comparison (empty without records)."""
    if not records:
        return {}
    gap = np.array([r.gap for r in records])
    rel = np.array([r.rel_gap for r in records])
    ta, tb = np.array([r.solve_time_a for r in records]), np.array([r.solve_time_b for r in records])
    both = np.array([r.success_a and r.success_b for r in records])
    return {
        "steps": len(records), "both_successful": int(both.sum()),
        "gap_mean": float(gap.mean()), "gap_median": float(np.median(gap)), "gap_max": float(gap.max()),
        "gap_min": float(gap.min()), "rel_gap_mean": float(np.nanmean(rel)), "rel_gap_max": float(np.nanmax(rel)),
        "rel_gap_min": float(np.nanmin(rel)), "frac_b_lower": float(np.mean(rel < -1e-9)),
        "frac_b_higher": float(np.mean(rel > 1e-9)),
        "solve_time_a_median": float(np.median(ta)), "solve_time_a_p90": float(np.percentile(ta, 90)),
        "solve_time_b_median": float(np.median(tb)), "solve_time_b_p90": float(np.percentile(tb, 90)),
    }


@dataclass(frozen=True)
class Comparison:
    """The outcome of :func:`compare`.

    Attributes
    ----------
    names : tuple of str
        ``(A, B)``.
    metrics : dict
        Per name, the closed-loop metrics averaged over the runs.
    runs : int
    records : list of StepRecord
        The per-step comparison (empty unless both names are tracker backends).
    summary : dict
        :func:`step_summary` of ``records``.
    """

    names: tuple[str, str]
    metrics: dict[str, dict[str, Any]]
    runs: int
    records: list[StepRecord]
    summary: dict[str, float]


class _Flown:
    """The closed loops of a comparison, run in turn, with one ``progress`` over all of them (s)."""

    def __init__(self, progress: ProgressCallback | None, total: float) -> None:
        self.progress, self.total, self.done = progress, total, 0.0

    def run(self, loop: ClosedLoop) -> ClosedLoopResult:
        if self.progress is None:
            return loop.run()
        done, progress, total = self.done, self.progress, self.total
        result = loop.run(lambda t, _: progress(done + t, total))
        self.done += loop.n_steps * loop.dt_sim  # a run that stopped early skips the rest of its share
        return result


def compare(source: str, names: tuple[str, str], *, runs: int = 1, seed: int | None = None, quick: bool = False,
            overrides: tuple[str, ...] = (), progress: ProgressCallback | None = None) -> Comparison:
    """Run the scenario ``source`` with controllers ``A`` and ``B`` (see the module docstring).

    ``progress(t, total)``, when given, is called after every plant step of every closed loop with the
    simulated time flown so far over all of them and their total (s): one bar for the whole comparison.

    Raises
    ------
    ValueError
        A bad scenario, controller name or override (one line).
    SimulationError
        A run that cannot continue.
    """
    if runs < 1:
        raise ValueError(f"--runs: must be >= 1, got {runs}")
    if names[0] == names[1]:
        raise ValueError(f"--controllers: the two controllers must differ, got {names[0]!r} twice")
    table = _table(source)
    base = scenario_from_table(table, list(overrides), seed=seed, quick=quick)
    scenarios = {n: scenario_from_table(table, [*overrides, *controller_overrides(n, base)], seed=seed, quick=quick)
                 for n in names}
    shadowed = all(n in BACKENDS for n in names)
    flown = _Flown(progress, runs * sum(scenarios[n].duration for n in names)
                   + (scenarios[names[0]].duration if shadowed else 0.0))
    metrics = {}
    for name in names:
        per_run = []
        for r in range(runs):
            scenario = dataclasses.replace(scenarios[name], seed=scenarios[name].seed + r)
            result = flown.run(build_loop(scenario))
            per_run.append(run_metrics(scenario, result))
        metrics[name] = _mean_metrics(per_run)
    records: list[StepRecord] = []
    if shadowed:
        # A run of its own: the shadow's solves would otherwise count in A's solve-time metrics.
        loop = build_loop(scenarios[names[0]])
        for i, pursuer in enumerate(loop.pursuers):
            primary = pursuer.driver.controller
            if isinstance(primary, CooperativePursuer):
                pursuer.driver.controller = ShadowedCooperative(primary, names[1], i, records)
            elif isinstance(primary, MinMaxPursuer):
                pursuer.driver.controller = ShadowedPursuer(primary, names[1], i, records)
            else:  # a safety or adaptive layer: the shadow would not see the tracker's own problem
                raise ValueError(f"--controllers: a shadow solve needs the bare tracker, UAV {i}'s is wrapped in "
                                 f"{type(primary).__name__}")
        flown.run(loop)
    return Comparison(names, metrics, runs, records, step_summary(records))


def plot_steps(comparison: Comparison, path: Path, title: str) -> Path:
    """The per-step relative gap (one line per UAV) and both backends' solve times (one colour per backend)."""
    a, b = comparison.names
    fig = Figure(figsize=(8.5, 6.0), layout="constrained")
    ax_gap, ax_time = fig.subplots(2, 1, sharex=True)
    markers = ("o", "s", "^", "D", "v", "P")
    for i in sorted({r.uav for r in comparison.records}):
        rows = [r for r in comparison.records if r.uav == i]
        t = np.array([r.t for r in rows])
        ax_gap.plot(t, [100 * r.rel_gap for r in rows], color=palette_colour(UAV_COLOURS, i), lw=1.0, label=f"uav{i}")
        for name, colour, times in ((a, "#1f4e9c", [r.solve_time_a for r in rows]),
                                    (b, "#e67e22", [r.solve_time_b for r in rows])):
            ax_time.scatter(t, 1e3 * np.array(times), s=4, color=colour, marker=markers[i % len(markers)],
                            alpha=0.6, lw=0, label=f"uav{i} {name}")
    ax_gap.axhline(0.0, color="k", lw=0.8)
    ax_gap.set_ylabel(f"worst-case gap ({b} - {a}) / {a} [%]")
    ax_time.set_ylabel("solve time [ms]")
    ax_time.set_yscale("log")
    ax_time.set_xlabel("time [s]")
    for ax in (ax_gap, ax_time):
        ax.grid(alpha=0.3)
    ax_gap.legend(fontsize=8, frameon=False, ncols=2)
    ax_time.legend(fontsize=8, frameon=False, ncols=2, markerscale=3)
    fig.suptitle(f"{title}: {a} flies, {b} solves the same states")
    return save_figure(fig, path)


def check_compare_out(out: Path) -> None:
    """Refuse an output folder that chase may not write: not empty and not a previous comparison (``ValueError``)."""
    check_out(out, "comparison")


def write_comparison(out: Path, comparison: Comparison, title: str) -> None:
    """Write ``compare.json``, ``steps.csv`` and ``compare.png`` into ``out``, which appears only when complete."""
    with staged_folder(Path(out), "comparison") as tmp:
        doc = {"scenario": title, "controllers": list(comparison.names), "runs": comparison.runs,
               "metrics": {n: json_ready(m) for n, m in comparison.metrics.items()},
               "steps": json_ready(comparison.summary)}
        (tmp / "compare.json").write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n")
        with (tmp / "steps.csv").open("w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=STEP_FIELDS)
            writer.writeheader()
            writer.writerows(r.row() for r in comparison.records)
        if comparison.records:
            plot_steps(comparison, tmp / "compare.png", title)


TABLE_KEYS = ("dist_mean", "dist_min", "dist_final", "time_in_range", "control_effort", "path_length",
              "solve_time_median", "solve_time_p90", "solver_failures", "fallbacks")
CHAPTER_KEYS = ("horiz_dist_mean", "horiz_dist_mean_after_300", "t_first_horiz_300", "bank_max", "turn_rate_max",
                "t_enter_band", "band_kept", "image_size_err_final",
                "min_sep_uav_uav", "min_sep_uav_target", "frac_tracked", "update_time_median", "update_time_p90")


def comparison_table(comparison: Comparison) -> str:
    """The side-by-side text table: the headline metrics, then the chapter metrics (per UAV)."""
    a, b = comparison.names
    ma, mb = comparison.metrics[a], comparison.metrics[b]
    keys = [k for k in TABLE_KEYS if k in ma] + [k for k in ma if k.split(".")[-1] in CHAPTER_KEYS]
    width = max([24, *(len(k) for k in keys)])

    def text(v: Any) -> str:
        return f"{v:.4g}" if isinstance(v, float) else str(v)

    lines = [f"{'metric':<{width}} {a:>12} {b:>12}", f"{'-' * width} {'-' * 12} {'-' * 12}"]
    lines += [f"{k:<{width}} {text(ma[k]):>12} {text(mb.get(k, '')):>12}" for k in keys]
    return "\n".join(lines)
