"""``chase bench --scaling``: how the solvers' costs grow with the size of their problems (``benchmarks/README.md``).

Four sweeps, each problem built once per size and then solved many times in a closed loop:

- ``nmpc``: the canonical NMPC loop (:func:`chase.scenarios.cli.bench_problems.canonical_loop`) of
  every backend at horizons ``N`` = 10, 20, 40, 80 (0.1 s stages): per-step wall and CPU time,
  failed solves, the closed-loop cost and the largest control difference from IPOPT's loop at
  the same ``N``;
- ``cooperative``: ``ch6-coop-single`` flown by 2, 3, 5 and 8 UAVs (:func:`team_of`): CPU time of
  one control update (every UAV's solve and the safety filter), and per UAV;
- ``altitude``: the multi-target altitude problem of ``ch6-swarm``'s first UAV (6.20-6.29) with 3,
  7, 15 and 30 target slots, flown above a drifting cluster of that many targets
  (:func:`altitude_loop`): per-solve wall and CPU time;
- ``campaign``: the store, summary and chapter reports of ``demo-pursuit --quick`` campaigns of
  100, 1,000 and 10,000 runs, each in a fresh child process (:func:`campaign_cost`): wall and CPU
  time of each phase and the process's peak resident memory. The runs are :data:`FULL`'s
  ``real_runs`` real closed loops; a larger campaign's store repeats their rows under new run
  indices (the summary and the reports read rows, not closed loops, so their cost depends on
  the number of rows, not on where they came from).

:func:`run_scaling` returns what ``bench.json`` holds under ``scaling`` (every sweep's points, the
units of their fields and the acceptance checks of :func:`scaling_checks`); :func:`draw_scaling`
draws the curves.
"""
from __future__ import annotations

import copy
import dataclasses
import itertools
import logging
import math
import multiprocessing
import resource
import tempfile
import time
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.axis import Axis
from matplotlib.figure import Figure
from matplotlib.ticker import FormatStrFormatter, LogLocator, NullFormatter

from chase.ocp.altitude.multi_target import MultiTargetAltitude
from chase.ocp.horizon.nmpc import NMPCParams
from chase.scenarios.analysis.metrics import unit
from chase.scenarios.campaigns.columns import RunColumns
from chase.scenarios.campaigns.reports import campaign_reports
from chase.scenarios.campaigns.runner import execute_task, plan_tasks
from chase.scenarios.campaigns.store import RunRecord, RunStore
from chase.scenarios.campaigns.summary import write_report
from chase.scenarios.campaigns.task import MAIN_METRICS, run_engine
from chase.scenarios.cli.bench_problems import (
    NMPC_BACKENDS,
    fly,
    nmpc_loop,
    scenario_table,
    timing_stats,
    update_costs,
)
from chase.scenarios.config.campaign import CampaignSpec
from chase.scenarios.config.scenario import load_scenario

log = logging.getLogger(__name__)

# Riccati-type QP solvers: their cost per iteration is linear in N, which the acceptance asks of one backend
STRUCTURED_BACKENDS = ("fatrop", "sqpmethod:hpipm")
TEAM_SCENARIO = "ch6-coop-single"
ALTITUDE_SCENARIO = "ch6-swarm"
CAMPAIGN_SCENARIO = "demo-pursuit"
# demo-pursuit has no [campaign] table; the car's start and velocity vary so that the runs' rows differ
# (speeds up to 11.4 m/s, below its 12.5 m/s limit)
CAMPAIGN_TABLE = {"randomise": {"target.pos": {"low": [600.0, 200.0, 0.0], "high": [1000.0, 600.0, 0.0]},
                                "target.vel": {"low": [-7.0, 5.0, 0.0], "high": [-5.0, 9.0, 0.0]}}}
_TEAM_SPACING = 30.0  # m between start slots, the file's own spacing (x = 20, 50, 80)
_MIB = 1024.0  # ru_maxrss is in KiB on Linux


@dataclass(frozen=True)
class ScalingSizes:
    """The sizes of the four sweeps and the lengths of their loops.

    Attributes
    ----------
    horizons : tuple of int
        NMPC horizons ``N`` (stages).
    nmpc_steps : int
        Closed-loop steps per backend and horizon.
    team_sizes : tuple of int
        UAVs in the cooperative team.
    team_duration : float or None
        Length of each team's flight, s; ``None``: the scenario's.
    target_counts : tuple of int
        Targets of the multi-target altitude problem.
    altitude_steps : int
        Solves per target count.
    campaign_runs : tuple of int
        Runs per campaign.
    real_runs : int
        Real closed loops behind the campaigns' rows.
    """

    horizons: tuple[int, ...] = (10, 20, 40, 80)
    nmpc_steps: int = 300
    team_sizes: tuple[int, ...] = (2, 3, 5, 8)
    team_duration: float | None = None
    target_counts: tuple[int, ...] = (3, 7, 15, 30)
    altitude_steps: int = 300
    campaign_runs: tuple[int, ...] = (100, 1_000, 10_000)
    real_runs: int = 100


FULL = ScalingSizes()
# the tests' form: every sweep at its two smallest sizes (at least two points for a growth ratio)
QUICK = ScalingSizes(horizons=(10, 20), nmpc_steps=10, team_sizes=(2, 3), team_duration=1.0, target_counts=(3, 7),
                     altitude_steps=20, campaign_runs=(10, 30), real_runs=1)

_TIMING_UNITS = {"steps": "1", "median_ms": "ms", "p90_ms": "ms", "max_ms": "ms", "cpu_median_ms": "ms",
                 "cpu_mean_ms": "ms"}


# -- NMPC horizon ----------------------------------------------------------------------------------
def sweep_nmpc(horizons: Sequence[int], steps: int) -> dict[str, Any]:
    """Every NMPC backend's canonical closed loop at each horizon (see the module docstring)."""
    points = []
    for n in horizons:
        reference = None
        for backend in NMPC_BACKENDS:  # IPOPT first: the reference of the others at the same N
            row, U = nmpc_loop(backend, NMPCParams(N=n, backend=backend), steps)
            reference = U if reference is None else reference
            point = {"backend": backend, "N": n, **timing_stats(row.times, row.cpu_times), "failures": row.failures,
                     "cost": row.cost, "max_du": float(np.abs(U - reference).max())}
            log.info("nmpc %s N=%d: CPU median %.3f ms", backend, n, point["cpu_median_ms"])
            points.append(point)
    return {"what": "canonical NMPC closed loop, per step (the solve call including Python)", "size": "N",
            "series": "backend", "steps": steps, "points": points,
            "units": {"N": "1 (stages of 0.1 s)", "backend": "-", **_TIMING_UNITS, "failures": "1",
                      "cost": "1 (the weighted closed-loop cost of bench's rows)",
                      "max_du": "m/s^2 (largest control difference from IPOPT's loop at the same N)"}}


# -- cooperative team size -------------------------------------------------------------------------
def team_of(table: Mapping[str, Any], n: int) -> dict[str, Any]:
    """A team scenario's table flown by ``n`` UAVs.

    Each UAV is the file's first (airframe, start velocity, controller), in a slot on the file's
    start line, slots :data:`_TEAM_SPACING` apart about the file's middle UAV; the cameras cycle
    through the file's focal lengths.
    """
    out = copy.deepcopy(dict(table))
    first, middle = out["uav"][0], out["uav"][len(out["uav"]) // 2]["pos"]
    out["uav"] = []
    for i in range(n):
        uav = copy.deepcopy(first)
        uav["name"] = f"uav{i + 1}"
        uav["pos"] = [middle[0] + _TEAM_SPACING * (i - (n - 1) / 2), middle[1], middle[2]]
        out["uav"].append(uav)
    cameras = out.get("team", {}).get("focal_lengths")
    if cameras is not None:
        out["team"]["focal_lengths"] = [c for c, _ in zip(itertools.cycle(cameras), range(n))]
    return out


def _min_separation(pos: np.ndarray) -> float:
    """Smallest distance between two UAVs over a run, m (``pos``: ``(T, n, 3)``)."""
    i, j = np.triu_indices(pos.shape[1], k=1)
    return float(np.linalg.norm(pos[:, i] - pos[:, j], axis=-1).min())


def sweep_cooperative(team_sizes: Sequence[int], duration: float | None) -> dict[str, Any]:
    """:data:`TEAM_SCENARIO` flown at its seed by each team size: CPU time per control update and per UAV."""
    table = scenario_table(TEAM_SCENARIO)
    if duration is not None:
        table["duration"] = duration
    seed, points = int(table["seed"]), []
    for n in team_sizes:
        result = fly(team_of(table, n), seed, quick=False)
        costs = update_costs(result)
        failures = int(np.sum(~result.success[result.control_update]))
        point = {"uavs": n, "updates": int(costs.size), "cpu_median_ms": float(1e3 * np.median(costs)),
                 "cpu_mean_ms": float(1e3 * np.mean(costs)), "per_uav_cpu_median_ms": float(1e3 * np.median(costs) / n),
                 "per_uav_cpu_mean_ms": float(1e3 * np.mean(costs) / n), "failures": failures,
                 "min_separation_m": _min_separation(result.uav_pos), "termination": result.termination}
        log.info("cooperative %d UAVs: CPU mean %.2f ms per update", n, point["cpu_mean_ms"])
        points.append(point)
    return {"what": f"{TEAM_SCENARIO} at seed {seed}, {table['duration']:g} s: one control update (every UAV's "
                    "solve and the safety filter), CPU time", "size": "uavs", "points": points,
            "units": {"uavs": "1", "updates": "1", "cpu_median_ms": "ms", "cpu_mean_ms": "ms",
                      "per_uav_cpu_median_ms": "ms", "per_uav_cpu_mean_ms": "ms",
                      "failures": "1 (UAV solves without a usable result)", "min_separation_m": "m",
                      "termination": "-"}}


# -- multi-target altitude -------------------------------------------------------------------------
def altitude_loop(n_targets: int, steps: int, seed: int = 0) -> dict[str, Any]:
    """The multi-target altitude problem of :data:`ALTITUDE_SCENARIO`'s first UAV with ``n_targets`` slots, solved
    ``steps`` times above a cluster of as many targets.

    The problem is the scenario's (its ``[team.altitude]``, the UAV's camera and vertical box) and
    is built once. The targets start uniformly in a 60 m square 0-5 m up and drift at 1.1 m/s
    plus up to 1 m/s each; the UAV circles the cluster centre at 20 m and climbs from 20 m with the
    solved ``a_z``, held over the scenario's control interval, into the band the cooperative
    pursuer aims at (the offsets narrowed by the margin).
    """
    scenario = load_scenario(ALTITUDE_SCENARIO)
    team = scenario.team
    if team is None or team.altitude is None:
        raise ValueError(f"{ALTITUDE_SCENARIO}: needs [team.altitude], the multi-target altitude problem")
    band, uav, lenses = team.altitude, scenario.uav[0], team.cameras(len(scenario.uav))
    problem = MultiTargetAltitude(band.params(n_targets, lenses[0], uav.params.uz, lenses))
    rng = np.random.default_rng(seed)
    q = np.column_stack([rng.uniform(-30.0, 30.0, (n_targets, 2)), rng.uniform(0.0, 5.0, n_targets)])
    v = np.column_stack([rng.uniform(-1.0, 1.0, (n_targets, 2)) + [1.0, 0.5], np.zeros(n_targets)])
    dt, z, v_z = scenario.dt_ctrl, 20.0, 0.0
    times, cpu, failures, in_band = [], [], 0, []
    for k in range(steps):
        centre = q.mean(axis=0)
        lo, hi = centre[2] + band.h_min_offset + band.margin, centre[2] + band.h_max_offset - band.margin
        pos = np.array([centre[0] + 20.0 * math.cos(0.2 * k * dt), centre[1] + 20.0 * math.sin(0.2 * k * dt), z])
        start, start_cpu = time.perf_counter(), time.thread_time()
        sol = problem.solve(pos, [0.0, 0.0, v_z], q, h_min=lo, h_max=hi, centre=centre)
        times.append(time.perf_counter() - start)
        cpu.append(time.thread_time() - start_cpu)
        failures += not sol.success
        in_band.append(lo - 1e-6 <= sol.extra["h"] <= hi + 1e-6)
        a_z = float(sol.u[0])
        z, v_z = z + v_z * dt + 0.5 * a_z * dt**2, v_z + a_z * dt
        q = q + v * dt
    return {"targets": n_targets, **timing_stats(times, cpu), "failures": failures,
            "frac_in_band_second_half": float(np.mean(in_band[steps // 2:])), "final_altitude_m": z}


def sweep_altitude(target_counts: Sequence[int], steps: int) -> dict[str, Any]:
    """:func:`altitude_loop` at each target count."""
    points = []
    for n in target_counts:
        points.append(altitude_loop(n, steps))
        log.info("altitude %d targets: CPU median %.3f ms", n, points[-1]["cpu_median_ms"])
    return {"what": f"multi-target altitude problem of {ALTITUDE_SCENARIO}'s first UAV (6.20-6.29, IPOPT), "
                    "per solve, warm started", "size": "targets", "points": points,
            "units": {"targets": "1", **_TIMING_UNITS, "failures": "1",
                      "frac_in_band_second_half": "1 (end-of-look-ahead altitude in the aimed band)",
                      "final_altitude_m": "m"}}


# -- campaign throughput ---------------------------------------------------------------------------
def _rss_mib() -> float:
    """This process's peak resident memory so far, MiB."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / _MIB


def campaign_cost(real: Sequence[RunRecord], runs: int, folder: Path, spec: CampaignSpec,
                  identity: dict[str, Any]) -> dict[str, Any]:
    """Store ``runs`` runs of every variant of ``spec`` into ``folder/runs.sqlite`` as a campaign does, then write
    its summary and reports.

    Run ``i`` of a variant is its ``i % k``-th run in ``real`` (``k`` real runs of each variant) under run
    index ``i``. Meant for a fresh process, whose peak resident memory it reports (at its start,
    after the store, after everything). Times are wall and this process's CPU time, s: ``store``
    (one committed transaction per run, as :func:`chase.scenarios.campaigns.runner.run_campaign`
    stores them), ``summary`` (reading the rows back into columns,
    :class:`chase.scenarios.campaigns.columns.RunColumns`, and
    :func:`chase.scenarios.campaigns.summary.write_report`: ``runs.csv``, ``summary.json``,
    ``timing.json``, histograms) and ``report`` (:func:`chase.scenarios.campaigns.reports.campaign_reports` on
    the same columns).
    """
    rss_start = _rss_mib()
    variants = spec.variant_names()
    own = {v: [r for r in real if r.variant == v] for v in variants}
    records = [dataclasses.replace(own[v][i % len(own[v])], index=i) for i in range(runs) for v in variants]
    clocks = [(time.perf_counter(), time.process_time())]
    with RunStore(folder / "runs.sqlite") as store:
        store.set_identity(identity)
        for record in records:
            store.add(record)
        clocks.append((time.perf_counter(), time.process_time()))
        rss_store = _rss_mib()
        columns = RunColumns.from_store(store, variants, runs)
    summary = write_report(folder, columns, identity=identity, runs=runs, histograms=spec.histograms,
                           preferred=MAIN_METRICS, unit=unit)
    clocks.append((time.perf_counter(), time.process_time()))
    reports = campaign_reports(folder, summary, columns)
    clocks.append((time.perf_counter(), time.process_time()))
    wall, cpu = np.diff(np.array(clocks), axis=0).T
    ok = sum(v["ok"] for v in summary["variants"].values())
    return {"runs": runs, "variants": len(variants), "rows": len(records), "real_runs": min(map(len, own.values())),
            "ok": ok, "files": len(list(folder.iterdir())), "reports": len(reports), "store_s": wall[0],
            "summary_s": wall[1], "report_s": wall[2], "summary_report_s": wall[1] + wall[2], "store_cpu_s": cpu[0],
            "summary_cpu_s": cpu[1], "report_cpu_s": cpu[2], "summary_report_cpu_s": cpu[1] + cpu[2],
            "rss_start_mib": rss_start, "rss_after_store_mib": rss_store, "rss_peak_mib": _rss_mib()}


def campaign_points(source: str, spec: CampaignSpec, campaign_runs: Sequence[int], real_runs: int
                    ) -> tuple[list[dict[str, Any]], list[RunRecord], float]:
    """``real_runs`` real runs of every variant of scenario ``source`` (quick), then :func:`campaign_cost` of each
    campaign size in a child process of its own (spawned, so its memory is that campaign's alone).

    Returns the points, the real runs and their wall time (s).
    """
    tasks = plan_tasks(run_engine, source, spec, runs=real_runs, seed=spec.seed, quick=True)
    start = time.perf_counter()
    real = [execute_task(task) for task in tasks]
    real_wall = time.perf_counter() - start
    identity = {"scenario": source, "seed": spec.seed, "quick": True, **spec.describe(),
                "bench": f"runs beyond the first {real_runs} repeat those real runs under new run indices"}
    points = []
    for runs in campaign_runs:
        with tempfile.TemporaryDirectory(prefix="chase-scaling-") as folder, \
                ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
            point = pool.submit(campaign_cost, real, runs, Path(folder), spec, identity).result()
        point["replicated"] = runs > real_runs
        log.info("campaign %s, %d runs: summary and report %.2f s, peak %.0f MiB", source, runs,
                 point["summary_report_s"], point["rss_peak_mib"])
        points.append(point)
    return points, real, real_wall


def sweep_campaign(campaign_runs: Sequence[int], real_runs: int) -> dict[str, Any]:
    """:func:`campaign_points` of :data:`CAMPAIGN_SCENARIO` with :data:`CAMPAIGN_TABLE`."""
    points, real, real_wall = campaign_points(CAMPAIGN_SCENARIO, CampaignSpec.from_table(CAMPAIGN_TABLE),
                                              campaign_runs, real_runs)
    failed = sum(r.status != "ok" for r in real)
    return {"what": f"{CAMPAIGN_SCENARIO} --quick campaign (one variant; the target's start and velocity "
                    f"randomised): store, summary and reports, each size in a fresh process; {real_runs} real runs "
                    f"({real_wall:.1f} s, {failed} failed), larger campaigns repeat their rows under new run indices",
            "size": "runs", "real_runs": real_runs, "real_runs_wall_s": real_wall, "points": points,
            "units": {"runs": "1 (per variant)", "variants": "1", "rows": "1", "real_runs": "1 (per variant)",
                      "ok": "1", "files": "1", "reports": "1 (files of the chapter reports)",
                      **{k: "s" for k in ("store_s", "summary_s", "report_s", "summary_report_s", "store_cpu_s",
                                          "summary_cpu_s", "report_cpu_s", "summary_report_cpu_s")},
                      "rss_start_mib": "MiB (peak resident memory of the child at its start, after its imports)",
                      "rss_after_store_mib": "MiB", "rss_peak_mib": "MiB", "replicated": "-"}}


# -- the sweeps together ---------------------------------------------------------------------------
def _by(points: Sequence[Mapping[str, Any]], size: str, value: str, series: str | None = None
        ) -> dict[str, dict[int, float]]:
    """``{series: {size: value}}`` of a sweep's points (one series ``""`` without ``series``)."""
    out: dict[str, dict[int, float]] = {}
    for p in points:
        out.setdefault(p[series] if series else "", {})[p[size]] = p[value]
    return out


def _ratio(curve: Mapping[int, float], lo: int, hi: int) -> float | None:
    return curve[hi] / curve[lo] if lo in curve and hi in curve and curve[lo] else None


def scaling_checks(result: Mapping[str, Any]) -> dict[str, Any]:
    """The acceptance lines of issue #20 item 4 on the sweeps (``None`` where a sweep lacks the sizes).

    CPU times throughout (the machine is shared; wall times move with its load):

    - ``nmpc_ratio_20_80``: per backend, the CPU median at ``N = 80`` over ``N = 20``; met
      (``nmpc_linear_ok``) when one of :data:`STRUCTURED_BACKENDS` is at most 4.5 (4x the horizon);
    - ``coop_per_uav_growth``: per team size ``n``, the CPU mean per UAV over the smallest team's,
      against ``n / n_0``; met (``coop_linear_ok``) when it is at most that at every size;
    - ``altitude_growth``: per target count, the CPU median over the smallest count's;
    - ``campaign_*``: the largest campaign's summary and report, wall time (s) and peak memory
      (MiB); met (``campaign_ok``) at 10,000 runs within 30 s and 1 GiB.
    """
    nmpc = _by(result["nmpc"]["points"], "N", "cpu_median_ms", "backend")
    ratios = {b: _ratio(curve, 20, 80) for b, curve in nmpc.items()}
    structured = {b: r for b, r in ratios.items() if b in STRUCTURED_BACKENDS and r is not None}
    best = min(structured, key=lambda b: structured[b]) if structured else None
    per_uav = _by(result["cooperative"]["points"], "uavs", "per_uav_cpu_mean_ms")[""]
    n0 = min(per_uav)
    growth = {n: per_uav[n] / per_uav[n0] for n in sorted(per_uav)}
    alt = _by(result["altitude"]["points"], "targets", "cpu_median_ms")[""]
    campaign = max(result["campaign"]["points"], key=lambda p: p["runs"])
    at_size = campaign["runs"] == 10_000
    return {"nmpc_ratio_20_80": ratios, "nmpc_structured_best": best,
            "nmpc_structured_ratio": structured.get(best) if best else None,
            "nmpc_linear_ok": structured[best] <= 4.5 if best else None,
            "coop_per_uav_growth": growth, "coop_size_growth": {n: n / n0 for n in growth},
            "coop_linear_ok": all(g <= n / n0 + 1e-12 for n, g in growth.items()),
            "altitude_growth": {n: alt[n] / alt[min(alt)] for n in sorted(alt)},
            "campaign_runs": campaign["runs"], "campaign_summary_report_s": campaign["summary_report_s"],
            "campaign_summary_report_cpu_s": campaign["summary_report_cpu_s"],
            "campaign_rss_peak_mib": campaign["rss_peak_mib"],
            "campaign_ok": (campaign["summary_report_s"] <= 30.0 and campaign["rss_peak_mib"] <= 1024.0)
            if at_size else None}


def run_scaling(sizes: ScalingSizes = FULL) -> dict[str, Any]:
    """The four sweeps at ``sizes`` and their checks: ``bench.json``'s ``scaling``."""
    result: dict[str, Any] = {"sizes": dataclasses.asdict(sizes),
                              "nmpc": sweep_nmpc(sizes.horizons, sizes.nmpc_steps),
                              "cooperative": sweep_cooperative(sizes.team_sizes, sizes.team_duration),
                              "altitude": sweep_altitude(sizes.target_counts, sizes.altitude_steps),
                              "campaign": sweep_campaign(sizes.campaign_runs, sizes.real_runs)}
    result["checks"] = scaling_checks(result)
    return result


# -- figures and text ------------------------------------------------------------------------------
def _panel(ax: Axes, curves: Mapping[str, Mapping[int, float]], *, xlabel: str, ylabel: str,
           reference: bool = True, limit: float | None = None, logy: bool = True) -> None:
    """Curves of a value against a size on log axes, with a line of linear growth from the first curve's
    smallest size and, with ``limit``, the acceptance limit as a horizontal line."""
    for label, curve in curves.items():
        x = sorted(curve)
        ax.plot(x, [curve[k] for k in x], marker="o", label=label)
    sizes = sorted({k for c in curves.values() for k in c})
    if reference:
        label, first = next(iter(curves.items()))
        x0 = min(first)
        xs = np.array(sizes, dtype=float)
        ax.plot(xs, first[x0] * xs / x0, color="0.5", linestyle="--", linewidth=1.0,
                label=f"linear growth from {label}")
    if limit is not None:
        ax.axhline(limit, color="C3", linestyle=":", linewidth=1.2, label="acceptance limit")
    ax.set_xscale("log")
    ax.set_xticks(sizes)
    axes: list[Axis] = [ax.xaxis]
    if logy:
        ax.set_yscale("log")
        # plain numbers at 1, 2, 3, 5, 7 per decade: a curve spanning less than a decade still gets labels
        ax.yaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 3.0, 5.0, 7.0)))
        axes.append(ax.yaxis)
    for axis in axes:
        axis.set_major_formatter(FormatStrFormatter("%g"))
        axis.set_minor_formatter(NullFormatter())
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, which="both", alpha=0.3, linewidth=0.6)
    ax.legend(frameon=False, fontsize="small")


def draw_scaling(result: Mapping[str, Any], folder: Path) -> list[Path]:
    """``scaling_nmpc.png``, ``scaling_cooperative.png``, ``scaling_altitude.png`` and ``scaling_campaign.png``
    in ``folder``; returns their paths."""
    figures: list[tuple[str, str, list[dict[str, Any]]]] = [
        ("nmpc", "Canonical NMPC: CPU time per step against the horizon",
         [{"curves": _by(result["nmpc"]["points"], "N", "cpu_median_ms", "backend"),
           "xlabel": "horizon N (stages)", "ylabel": "CPU median per step (ms)"}]),
        ("cooperative", f"{TEAM_SCENARIO}: one control update against team size",
         [{"curves": {"per update": _by(result["cooperative"]["points"], "uavs", "cpu_mean_ms")[""]},
           "xlabel": "UAVs", "ylabel": "CPU mean per update (ms)"},
          {"curves": {"per UAV": _by(result["cooperative"]["points"], "uavs", "per_uav_cpu_mean_ms")[""]},
           "xlabel": "UAVs", "ylabel": "CPU mean per update and UAV (ms)"}]),
        ("altitude", "Multi-target altitude problem: CPU time per solve against targets",
         [{"curves": {"IPOPT": _by(result["altitude"]["points"], "targets", "cpu_median_ms")[""]},
           "xlabel": "targets", "ylabel": "CPU median per solve (ms)"}]),
        ("campaign", f"{CAMPAIGN_SCENARIO} campaign: store, summary and report against runs",
         [{"curves": {"summary + report": _by(result["campaign"]["points"], "runs", "summary_report_s")[""],
                      "store": _by(result["campaign"]["points"], "runs", "store_s")[""]},
           "xlabel": "runs", "ylabel": "wall time (s)", "limit": 30.0},
          {"curves": {"peak": _by(result["campaign"]["points"], "runs", "rss_peak_mib")[""],
                      "after imports": _by(result["campaign"]["points"], "runs", "rss_start_mib")[""]},
           "xlabel": "runs", "ylabel": "resident memory (MiB)", "reference": False, "limit": 1024.0,
           "logy": False}]),
    ]
    paths = []
    for name, title, panels in figures:
        fig = Figure(figsize=(6.4 * len(panels), 4.4), layout="constrained")
        for ax, panel in zip(fig.subplots(1, len(panels), squeeze=False)[0], panels):
            _panel(ax, **panel)
        fig.suptitle(title)
        path = folder / f"scaling_{name}.png"
        fig.savefig(path, dpi=150, format="png")
        paths.append(path)
    return paths


def format_scaling(result: Mapping[str, Any]) -> str:
    """The sweeps as aligned text tables, one per sweep, then the checks."""
    lines = []
    for sweep in ("nmpc", "cooperative", "altitude", "campaign"):
        points = result[sweep]["points"]
        keys = [k for k in points[0] if k not in ("p90_ms", "max_ms", "termination")]
        lines += [f"{sweep}: {result[sweep]['what']}", "  ".join(f"{k:>14}" for k in keys)]
        lines += ["  ".join(f"{_cell(p[k]):>14}" for k in keys) for p in points]
        lines.append("")
    lines.append("checks: " + ", ".join(f"{k} = {v}" for k, v in result["checks"].items() if k.endswith("ok")))
    return "\n".join(lines)


def _cell(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)

